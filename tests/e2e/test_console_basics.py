"""The foundation in a real browser: the page loads, the robot is drawn, holding a jog button moves the
hand, and an observer's jog is refused server-side."""

from __future__ import annotations

import numpy as np
import pytest
from playwright.sync_api import expect

from tests.e2e.conftest import target_still, wait_canvas, wait_for

pytestmark = pytest.mark.e2e


def test_page_loads_robot_visible_and_jog_moves_the_hand(console_factory, open_page):
    app = console_factory()
    page = open_page(app)
    # Robot visible: the 3D canvas shows light robot surfaces against the dark background (the browser
    # builds the meshes the server sent at its own pace, so look until they show).
    wait_canvas(page)
    wait_for(lambda: light_fraction(page) > 0.01, timeout=60,
             message=lambda: f"no light robot pixels in the 3D view ({light_fraction(page):.4f})")
    assert app.loop.bus.latest().mode.value == "HOLD"

    page.get_by_role("tab", name="Teleop").click()
    start = app.loop.bus.latest().thumb_tips.copy()
    button = page.get_by_role("button", name="+X  (I)")
    button.hover()
    page.mouse.down()
    try:
        wait_for(lambda: app.loop.bus.latest().thumb_tips[0, 0] - start[0, 0] > 0.02, timeout=15,
                 message=lambda: f"moved {app.loop.bus.latest().thumb_tips - start}, {app.loop.bus.latest().message}")
    finally:
        page.mouse.up()
    snap = app.loop.bus.latest()
    assert snap.mode.value == "TELEOP"
    moved = snap.thumb_tips - start
    assert moved[1, 0] > 0.02, "parallel pattern: both hands move forward"
    # The deadman stops the motion once the button is released: the target stops changing.
    settled = wait_for(lambda: target_still(app), timeout=5)
    assert settled


def light_fraction(page) -> float:
    import cv2

    shot = page.locator("canvas").first.screenshot(timeout=60_000)
    return float((cv2.imdecode(np.frombuffer(shot, np.uint8), cv2.IMREAD_GRAYSCALE) > 150).mean())


def test_observer_cannot_jog(console_factory, open_page):
    app = console_factory()
    controller = open_page(app)
    observer = open_page(app)
    assert app.roles.controller == controller.client_id
    teleop = app.ui.clients[observer.client_id].teleop
    wait_for(lambda: all(b.disabled for b in teleop.buttons), timeout=30,
             message=lambda: "the server never disabled the observer's jog buttons")
    observer.get_by_role("tab", name="Teleop").click()
    button = observer.get_by_role("button", name="+X  (I)")
    expect(button).to_be_disabled(timeout=30_000)  # actuation widgets are disabled for observers
    before = app.loop.bus.latest().q_target.copy()
    # Hotkeys still reach the server from an observer: the loop must refuse them.
    observer.mouse.click(450, 700)  # focus the page (not a text field) so hotkeys fire
    for _ in range(5):  # a loaded browser may drop key presses: press again until the server refused one
        for _ in range(8):
            observer.keyboard.press("I")
        try:
            wait_for(lambda: refusals(app) > 0, timeout=5)
            break
        except AssertionError:
            continue
    assert refusals(app) > 0, "the server never saw the observer's jog hotkey"
    observer.get_by_text("you are observing").first.wait_for(timeout=30_000)
    after = app.loop.bus.wait_newer(app.loop.bus.latest().tick + 4, timeout=10.0)
    assert np.abs(after.q_target - before).max() < 1e-9, "an observer's jog moved the robot"
    assert after.mode.value == "HOLD"


def refusals(app) -> int:
    return sum("you are observing" in line for line in list(app.ui.ctx.log))
