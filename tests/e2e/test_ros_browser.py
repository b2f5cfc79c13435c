"""In a real browser, on the ROS backend (a rosbridge peer, a DDS peer): holding a jog button moves the
robot's joints, STOP holds on the next tick."""

from __future__ import annotations

import numpy as np
import pytest

from console.robot.ros.profile import PROFILE_DIR
from tests.e2e.conftest import wait_for
from tests.ros.conftest import dds_env, ros_console, ros_peer, tiny_dam  # noqa: F401 - the ROS fixtures

pytestmark = pytest.mark.e2e

ARM = [f"{side}_arm/joint_{i}" for side in ("left", "right") for i in range(1, 8)]


@pytest.mark.parametrize("transport", ["rosbridge", "dds"])
def test_browser_jog_moves_the_robot_and_stop_holds(transport, ros_peer, ros_console, open_page, tmp_path):  # noqa: F811
    """Here, not in tests/ros/: one Chromium per session (a second sync Playwright refuses to start)."""
    # A software-rendered page on 2 cores starves the peer and the console's websocket thread for longer
    # than 3 ticks at times: this test is about the jog and the stop, staleness has its own (kill) test.
    profile = tmp_path / "tolerant.toml"
    profile.write_text((PROFILE_DIR / "torobo.toml").read_text()
                       .replace("joint_state_stale_ticks = 3", "joint_state_stale_ticks = 40")
                       .replace("camera_stale_ticks = 20", "camera_stale_ticks = 80"))
    peer = ros_peer(transport, profile=profile)
    app = ros_console(peer, robot_profile=str(profile))
    page = open_page(app)
    start = np.array([peer.status()["q"][n] for n in ARM])
    sent = peer.commands()

    page.get_by_role("tab", name="Teleop").click()
    page.get_by_role("button", name="+X  (I)").hover()
    page.mouse.down()
    try:
        wait_for(lambda: np.abs(np.array([peer.status()["q"][n] for n in ARM]) - start).max() > 0.02, timeout=30,
                 message=lambda: f"robot joints did not move; console: {app.loop.bus.latest().message}")
    finally:
        page.mouse.up()
    assert peer.commands() > sent
    page.get_by_role("button", name="STOP").first.click()
    stop = wait_for(lambda: [r for r in list(app.loop.tick_log) if r.event == "Stop"], timeout=10)[0]
    snap = app.loop.bus.wait_newer(stop.tick + 3, timeout=10.0)
    assert snap.mode.value == "HOLD"
    assert all(r.held for r in list(app.loop.tick_log) if r.tick >= stop.tick and r.event is None)
    held = [peer.status()["target"][n] for n in ARM]
    app.loop.bus.wait_newer(snap.tick + 5, timeout=10.0)
    assert [peer.status()["target"][n] for n in ARM] == held, "the robot's target stays put after STOP"
