"""SimRobot behind the Robot interface: tracking under velocity limits, the camera thread, scene control."""

from __future__ import annotations

import time

import numpy as np
import pytest

from console.robot.state import ObjectId, Phase
from console.sim.robot import SimRobot
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld


def test_tracks_targets_within_velocity_limits_and_holds(robot_model):
    robot = SimRobot(robot_model)
    q0 = robot.read().q
    assert np.allclose(q0, robot_model.pose("dressing_home"))
    target = q0.copy()
    j = robot_model.index("left_arm/joint_1")
    target[j] += 1.0
    sent = robot.command(target)
    q1 = robot.read().q
    step = robot_model.velocity_limit[j] * 0.05
    assert q1[j] - q0[j] == pytest.approx(min(step, 1.0), rel=1e-6)
    far = np.full(robot_model.n, 100.0)
    assert np.all(robot.command(far) <= robot_model.upper) and np.all(sent == target)
    robot.hold()
    held = robot.read().q
    robot.hold()
    assert np.allclose(robot.read().q, held)
    state = robot.read()
    assert state.tau.shape == (robot_model.n,) and np.abs(state.tau).max() > 1.0  # gravity
    assert state.rgb is None and state.truth is None


def test_scene_robot_renders_in_its_thread_and_applies_queued_changes(robot_model):
    world = DressingWorld(robot_model)
    robot = SimRobot(robot_model, world, camera_size=(64, 48))
    try:
        q = robot.read().q
        deadline = time.monotonic() + 10
        state = robot.read()
        while state.rgb is None and time.monotonic() < deadline:
            robot.command(q)
            time.sleep(0.05)
            state = robot.read()
        assert state.rgb.shape == (48, 64, 3)
        assert state.truth.object_ids.shape == (48, 64) and state.truth.depth_m.shape == (48, 64)
        assert (state.truth.object_ids == ObjectId.FOOT).any()
        assert state.truth.phase == Phase.APPROACH and not state.truth.dress_success
        robot.set_condition(SceneCondition(foot_length_cm=25.0, background="unknown_4"))
        assert world.condition.foot_length_cm == 19.0  # queued, not applied from this thread
        robot.read()
        assert world.condition.foot_length_cm == 25.0 and world.condition.background == "unknown_4"
        view = robot.scene_view()
        assert view.condition.foot_length_cm == 25.0 and len(view.foot) >= 4 and view.sock
        assert view.phase == Phase.APPROACH and view.opening_centre.shape == (3,)
        robot.reset_scene(seed=5)
        robot.command(q)
        assert world.seed == 5
    finally:
        robot.close()
