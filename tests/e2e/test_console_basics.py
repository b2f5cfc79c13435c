"""The foundation in a real browser: the page loads, the robot is drawn, holding a jog button moves the
hand, and an observer's jog is refused server-side."""

from __future__ import annotations

import numpy as np
import pytest

from tests.e2e.conftest import target_still, wait_for

pytestmark = pytest.mark.e2e


def test_page_loads_robot_visible_and_jog_moves_the_hand(console_factory, open_page):
    app = console_factory()
    page = open_page(app)
    # Robot visible: the 3D canvas shows light robot surfaces against the dark background.
    shot = page.locator("canvas").first.screenshot()
    import cv2

    img = cv2.imdecode(np.frombuffer(shot, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert (img > 150).mean() > 0.01, "no light robot pixels in the 3D view"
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



def test_observer_cannot_jog(console_factory, open_page):
    app = console_factory()
    controller = open_page(app, smooth=False)
    observer = open_page(app)
    assert app.roles.controller == controller.client_id
    observer.get_by_role("tab", name="Teleop").click()
    button = observer.get_by_role("button", name="+X  (I)")
    assert button.is_disabled(), "actuation widgets are disabled for observers"
    before = app.loop.bus.latest().q_target.copy()
    # Hotkeys still reach the server from an observer: the loop must refuse them.
    observer.mouse.click(450, 700)  # focus the page (not a text field) so hotkeys fire
    for _ in range(8):
        observer.keyboard.press("I")
    observer.get_by_text("you are observing").first.wait_for(timeout=30_000)
    after = app.loop.bus.wait_newer(app.loop.bus.latest().tick + 4, timeout=2.0)
    assert np.abs(after.q_target - before).max() < 1e-9, "an observer's jog moved the robot"
    assert after.mode.value == "HOLD"
