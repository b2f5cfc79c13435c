"""The browser gamepad bridge in a real Chromium: a (mocked) pad's pushed stick moves the hand.

The page gets a fake ``navigator.getGamepads`` (headless Chromium has no pads); webassets/gamepad.js,
injected by the server, polls it and reports through viser's websocket. This pins the two private viser
pieces the bridge relies on (RunJavascriptMessage, window.__viserMutable.sendMessage).
"""

from __future__ import annotations

import pytest

from console.robot.gamepad import CIRCLE
from tests.e2e.conftest import target_still, wait_for

pytestmark = pytest.mark.e2e

FAKE_PAD = """
window.__pad = {axes: [0, 0, 0, 0], buttons: new Array(17).fill(0)};
Object.defineProperty(Navigator.prototype, "getGamepads", {configurable: true, value: function () {
  const p = window.__pad;
  return [{id: "Test pad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
           timestamp: performance.now(), axes: p.axes.slice(),
           buttons: p.buttons.map(v => ({pressed: v > 0.5, touched: v > 0, value: v}))}, null, null, null];
}});
"""


def _bridge(app, client_id):

    console = wait_for(lambda: app.ui.clients.get(client_id), timeout=10)
    # The lead wires one bridge per client into ClientConsole; build it here until then.
    return console.gamepad



def test_pushed_stick_moves_the_hand_and_circle_stops(console_factory, open_page):
    app = console_factory()
    page = open_page(app)
    page.evaluate(FAKE_PAD)  # the script calls navigator.getGamepads() on every poll, so now is early enough
    bridge = _bridge(app, page.client_id)
    wait_for(lambda: bridge.last_report is not None and bridge.last_report.pad_id, timeout=20,
             message=lambda: f"no report from the page; log: {page.console_log[-5:]}")
    assert bridge.last_report.secure, "127.0.0.1 is a secure context"
    assert "Test pad" in bridge.status.content

    start = app.loop.bus.latest().thumb_tips.copy()
    page.evaluate("window.__pad.axes[1] = -1")  # left stick fully up: both hands forward (+x)
    wait_for(lambda: app.loop.bus.latest().thumb_tips[0, 0] - start[0, 0] > 0.02, timeout=15,
             message=lambda: f"moved {app.loop.bus.latest().thumb_tips - start}, {app.loop.bus.latest().message}")
    snap = app.loop.bus.latest()
    assert snap.mode.value == "TELEOP"
    assert snap.thumb_tips[1, 0] - start[1, 0] > 0.02, "parallel pattern: both hands move forward"

    page.evaluate(f"window.__pad.buttons[{CIRCLE}] = 1")  # STOP with the stick still pushed
    wait_for(lambda: app.loop.bus.latest().mode.value == "HOLD", timeout=20)
    assert wait_for(lambda: target_still(app), timeout=20), "the pushed stick moves nothing after Circle"
    page.evaluate(f"window.__pad.axes[1] = 0; window.__pad.buttons[{CIRCLE}] = 0")
    assert wait_for(lambda: target_still(app), timeout=20)
