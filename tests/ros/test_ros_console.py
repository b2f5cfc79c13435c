"""The console on the ROS robot backend against a stand-in robot on loopback, with each transport.

Jogs are posted as the UI posts them (the browser path has its own test in tests/e2e); ticks are
counted, never timed.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from console.control import intents as I
from console.control.outcome import SafetyRule
from console.control.snapshot import Mode
from console.robot.ros.profile import PROFILE_DIR
from tests.integration.conftest import jog
from tests.ros.conftest import wait_ticks

TRANSPORTS = ["dds", "rosbridge"]
ARM = [f"left_arm/joint_{i}" for i in range(1, 8)]


def _arm(q: dict) -> np.ndarray:
    return np.array([q[n] for n in ARM])


def tolerant_profile(folder) -> str:
    """torobo with 40 stale ticks: the tests that are not about staleness must not trip on a loaded machine."""
    path = folder / "tolerant.toml"
    path.write_text((PROFILE_DIR / "torobo.toml").read_text()
                    .replace("joint_state_stale_ticks = 3", "joint_state_stale_ticks = 40")
                    .replace("camera_stale_ticks = 20", "camera_stale_ticks = 80"))
    return str(path)


def _jog_for(loop, ticks: int, d=(0.0, 0.0, 0.004)) -> None:
    end = loop.tick + ticks
    while loop.tick < end:
        jog(loop, d)
        wait_ticks(loop, 1)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_jog_moves_the_robot_and_stop_holds_within_one_tick(ros_peer, ros_console, transport):
    peer = ros_peer(transport)
    app = ros_console(peer, robot_profile=tolerant_profile(peer.status_path.parent))
    assert app.camera_size == (192, 144), "the console's image keeps the robot camera's 4:3 aspect"
    before = _arm(peer.status()["q"])
    _jog_for(app.loop, 20)
    assert app.loop.bus.latest().mode == Mode.TELEOP
    wait_ticks(app.loop, 4)
    moved = _arm(peer.status()["q"])
    assert np.abs(moved - before).max() > 0.01, "the jog moved the robot's arm joints"
    snap = app.loop.bus.latest()
    assert np.abs(_arm(dict(zip(app.model.joint_names, snap.q, strict=True))) - moved).max() < 0.05, \
        "the console shows the angles the robot reports"

    jog(app.loop, (0.0, 0.0, 0.004))
    app.loop.post(I.Stop(None, "test stop"))
    deadline = time.monotonic() + 10
    while not (stops := [r for r in list(app.loop.tick_log) if r.event == "Stop"]):
        assert time.monotonic() < deadline
        time.sleep(0.005)
    k = stops[0].tick
    wait_ticks(app.loop, 3)
    after = [r for r in list(app.loop.tick_log) if r.tick >= k and r.event is None]
    assert after and all(r.held for r in after), "every tick from the one after the STOP holds"
    assert app.loop.bus.latest().mode == Mode.HOLD
    held = _arm(peer.status()["target"])
    sent = peer.commands()
    wait_ticks(app.loop, 6)
    assert peer.commands() > sent, "holding still streams the hold target"
    assert np.array_equal(_arm(peer.status()["target"]), held), "after the STOP the target never changes"


def _teleoperating(app) -> None:
    """Jog until the robot is teleoperated with no fault latched (a loaded machine may starve the peer
    for 3 ticks before the test's own fault: acknowledge such a trip and jog again)."""
    for _ in range(5):
        _jog_for(app.loop, 5)
        if app.loop.fault is None and app.loop.bus.latest().mode == Mode.TELEOP:
            return
        app.loop.post(I.ClearFault(None))
        wait_ticks(app.loop, 1)
    pytest.fail(f"never teleoperating: {app.loop.fault}")


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_killing_the_robot_faults_and_holds_within_three_ticks(ros_peer, ros_console, transport):
    peer = ros_peer(transport)
    app = ros_console(peer)
    _teleoperating(app)
    before = len(app.robot.faults)
    peer.kill()
    deadline = time.monotonic() + 20
    while (fault := app.loop.fault) is None:
        jog(app.loop, (0.0, 0.0, 0.004))  # the operator keeps jogging
        assert time.monotonic() < deadline, "killing the robot raised no fault"
        time.sleep(0.01)
    assert fault.rule == SafetyRule.ROBOT_LINK
    tick, stale_ticks, why = app.robot.faults[before]
    assert stale_ticks <= 3, f"faulted {stale_ticks} ticks after the last joint state ({why})"
    if transport == "dds":  # no connection to lose: staleness itself, counted in ticks
        assert re.search(r"no joint state on /torobo/joint_states for 3 ticks", str(fault)), fault
    else:
        assert "connection to the robot" in str(fault) and "lost" in str(fault)
    wait_ticks(app.loop, 1)
    assert app.loop.bus.latest().mode == Mode.HOLD
    sent = app.robot.published
    for _ in range(5):
        jog(app.loop, (0.0, 0.0, 0.004))
        wait_ticks(app.loop, 1)
    assert app.robot.published == sent, "nothing is sent to a robot whose state is stale"
    assert app.loop.bus.latest().mode == Mode.HOLD
    assert app.loop.fault is not None, "the fault stays latched"


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_read_only_never_publishes(ros_peer, ros_console, transport, tmp_path):
    peer = ros_peer(transport)
    app = ros_console(peer, read_only=True, robot_profile=tolerant_profile(peer.status_path.parent))
    app.loop.post(I.StartRecording(None, I.DemoContext(operator="test"), auto_stop_ticks=0))
    _jog_for(app.loop, 15)
    app.loop.post(I.Stop(None, "test stop"))
    app.loop.post(I.StopRecording(None))
    wait_ticks(app.loop, 10)
    status = peer.status()
    assert sum(status["commands"].values()) == 0, "a read-only console sent commands"
    assert sum(status["publishers"].values()) == 0, "a read-only console advertised a command topic"
    assert app.robot.published == 0
    snap = app.loop.bus.latest()
    shown = dict(zip(app.model.joint_names, snap.q, strict=True))
    assert np.abs(_arm(shown) - _arm(status["q"])).max() < 1e-3, "it shows what the robot reports"
    assert snap.tactile.tolist() == [1.5, 2.5], "thumb forces through the profile's index map"
    app.loop.recorder.wait()
    from console.data.episodes import list_episodes, open_episode

    done = list_episodes(app.data_root / "demos").complete
    assert len(done) == 1, "the read-only console records"
    with open_episode(done[0]) as ep:
        assert ep.num_frames >= 10
        frame = ep.frame(ep.num_frames - 1)
    assert frame.rgb.shape == (144, 192, 3) and frame.rgb.any(), "the robot's camera is recorded"
    assert frame.tactile.tolist() == [1.5, 2.5]


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_reconnection_never_resumes_motion(ros_peer, ros_console, transport, robot_model):
    peer = ros_peer(transport)
    app = ros_console(peer, robot_profile=tolerant_profile(peer.status_path.parent))
    _jog_for(app.loop, 15)
    wait_ticks(app.loop, 4)
    moved = peer.status()["q"]
    peer.kill()
    deadline = time.monotonic() + 20
    while app.loop.fault is None:
        assert time.monotonic() < deadline, "losing the robot raised no fault"
        time.sleep(0.01)
    # The robot comes back elsewhere (someone moved it meanwhile): at the original dressing_home pose.
    back = ros_peer(transport, like=peer)
    home = back.status()["q"]
    assert np.abs(_arm(home) - _arm(moved)).max() > 0.01
    deadline = time.monotonic() + 30
    while app.robot.fault is not None:  # data flows again (rosbridge: roslibpy reconnects by itself)
        assert time.monotonic() < deadline, f"the console never saw the robot again: {app.robot.fault}"
        time.sleep(0.02)
    wait_ticks(app.loop, 6)
    assert app.loop.fault is not None and app.loop.fault.rule == SafetyRule.ROBOT_LINK, "the fault stays latched"
    assert app.loop.bus.latest().mode == Mode.HOLD
    status = back.status()
    if sum(status["commands"].values()):  # it holds the new robot where it is, never where the old one was
        assert np.abs(_arm(status["target"]) - _arm(home)).max() < 1e-6
    assert np.abs(_arm(status["q"]) - _arm(home)).max() < 1e-6, "the robot did not move"
    app.loop.post(I.ClearFault(None))
    wait_ticks(app.loop, 4)
    assert app.loop.bus.latest().mode == Mode.HOLD and app.loop.fault is None
    assert np.abs(_arm(back.status()["q"]) - _arm(home)).max() < 1e-6, "acknowledging does not move it either"


def test_a_camera_that_stops_faults_and_holds(ros_peer, ros_console):
    peer = ros_peer("dds", camera_steps=1000)  # 10 s of images, then none while joint states go on
    profile = peer.status_path.parent / "camera.toml"  # joint-state staleness out of the way, the camera's at 20
    profile.write_text((PROFILE_DIR / "torobo.toml").read_text()
                       .replace("joint_state_stale_ticks = 3", "joint_state_stale_ticks = 40"))
    app = ros_console(peer, robot_profile=str(profile))
    _teleoperating(app)
    before = len(app.robot.faults)
    deadline = time.monotonic() + 30
    while app.loop.fault is None or app.loop.fault.rule != SafetyRule.ROBOT_LINK:
        jog(app.loop, (0.0, 0.0, 0.002))
        if app.loop.fault is not None and app.loop.fault.rule != SafetyRule.ROBOT_LINK:
            app.loop.post(I.ClearFault(None))  # e.g. the arm reached a limit while jogging
        assert time.monotonic() < deadline, "a camera that stopped raised no fault"
        time.sleep(0.02)
    assert any("no image on /torobo/head/see3cam_right/camera/color/image_raw/compressed for 20 ticks" in why
               for _, _, why in app.robot.faults[before:]), app.robot.faults
    wait_ticks(app.loop, 1)
    assert app.loop.bus.latest().mode == Mode.HOLD


def test_perception_runs_on_the_robot_camera(ros_peer, ros_console, request):
    from benchmarks.stream import ViewerClient
    from console.perception.prompts import PromptSet

    peer = ros_peer("rosbridge")
    app = ros_console(peer, robot_profile=tolerant_profile(peer.status_path.parent))
    viewer = ViewerClient(app.port)  # the console perceives only while someone looks
    request.addfinalizer(viewer.close)
    deadline = time.monotonic() + 30
    while (snap := app.loop.bus.latest()) is None or snap.perception.rgb is None:
        assert time.monotonic() < deadline, "no camera frame reached perception"
        time.sleep(0.05)
    assert snap.perception.rgb.shape == (144, 192, 3)
    x = (60 + (peer.status()["steps"] // 10) % 100) * 0.6  # the peer's red disc, in the console's pixels
    prompts = PromptSet((144, 192)).add("sock", int(x), 72).add("foot", 144, 78)
    assert app.set_prompts(None, None, prompts)
    deadline = time.monotonic() + 30
    while True:
        p = app.loop.bus.latest().perception
        if p.masks is not None and p.masks[0].any() and p.masks[1].any():
            break
        assert time.monotonic() < deadline, p.error
        time.sleep(0.05)
    assert p.depth.shape == (144, 192) and p.error is None
    K = app.camera_intrinsics(192, 144)  # the robot's CameraInfo (fx 250 at 320 px), not the model's pinhole
    assert np.allclose(K, [[150.0, 0, 96.0], [0, 150.0, 72.0], [0, 0, 1]])
