"""Each mode on its own: a real robot model and teleop mapper, a fake clock, hand-made tick inputs."""

from __future__ import annotations

import numpy as np
import pytest

from console.control import intents as I
from console.control.modes import Autonomy, Hold, Homing, Teleop, TickInput
from console.control.modes.autonomy import AutonomyLimits
from console.control.outcome import EndReason, RunEnd, SafetyRule, Tripped
from console.control.snapshot import Mode
from console.perception.pipeline import PerceptionResult
from console.perception.worker import PerceivedFrame
from console.policy.runner import PolicyOutput
from console.robot.ik import DualArmIK
from console.robot.state import RobotState
from console.robot.teleop import JogCommand, Pattern, TeleopMapper

DT = 0.05


class FakeClock:
    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


@pytest.fixture(scope="module")
def mapper(robot_model):
    return TeleopMapper(robot_model, DualArmIK(robot_model))


def tick_input(model, q, t=100.0, seen=None, seen_ok_t=-np.inf):
    state = RobotState(t, q.copy(), np.zeros(model.n), np.zeros(model.n), np.zeros(2))
    return TickInput(state, q.copy(), seen, seen_ok_t, t)


def perceived(index=0, t=100.0, error=None, size=(8, 8)):
    n = 2
    result = PerceptionResult(index, np.ones((n, *size), bool), np.ones(n, np.float32), np.ones(n, bool),
                              np.full(size, 0.5, np.float32), np.full((n, *size), 0.5, np.float32), True, None,
                              1.0, 0.5, 0.5, error)
    return PerceivedFrame(result, np.zeros((*size, 3), np.uint8), t, t)


def test_hold_and_estop_send_nothing_new(robot_model):
    q = robot_model.pose("dressing_home")
    assert Hold().target(tick_input(robot_model, q)) is None
    estop = Hold(Mode.ESTOP)
    assert estop.kind == Mode.ESTOP and estop.target(tick_input(robot_model, q)) is None


def test_teleop_jog_moves_the_hand_until_its_deadman_expires(robot_model, mapper):
    clock = FakeClock()
    mode = Teleop(mapper, DT, jog_timeout_s=0.15, clock=clock)
    q = robot_model.pose("dressing_home")
    mode.jog(I.Jog(None, JogCommand("left", np.array([0.0, 0.0, 0.004])), Pattern.PARALLEL))
    q1 = mode.target(tick_input(robot_model, q))
    dz = robot_model.thumb_tips(q1)[0, 2] - robot_model.thumb_tips(q)[0, 2]
    assert dz == pytest.approx(0.004, abs=1e-3)
    clock.t += 0.2  # not renewed: the deadman stops the jog
    assert np.array_equal(mode.target(tick_input(robot_model, q1)), q1)


def test_teleop_hand_targets_walk_toward_the_gizmo(robot_model, mapper):
    mode = Teleop(mapper, DT, jog_timeout_s=0.15, clock=FakeClock())
    q = robot_model.pose("dressing_home")
    goal = robot_model.thumb_tips(q)[1] + [0.0, 0.0, 0.03]
    mode.set_hands(I.SetHandTargets(None, right=goal), q)
    assert np.allclose(mode.hand_targets[0], robot_model.thumb_tips(q)[0])  # the other side stays
    for _ in range(40):
        q = mode.target(tick_input(robot_model, q))
    assert np.linalg.norm(robot_model.thumb_tips(q)[1] - goal) < 0.005


def test_homing_ramps_to_the_pose_then_finishes(robot_model, mapper):
    home = robot_model.pose("dressing_home")
    start = home.copy()
    start[robot_model.arm_indices[0]] += 0.2
    mode = Homing(mapper, home, "dressing_home", speed_fraction=0.3, tolerance_rad=0.01, dt=DT)
    q, ticks = start, 0
    while mode.finished is None:
        q_next = mode.target(tick_input(robot_model, q))
        ramp = robot_model.velocity_limit * 0.3 * DT
        assert np.all(np.abs(q_next - q) <= ramp + (0.01 if mode.finished else 1e-9))  # last: snap onto the pose
        q, ticks = q_next, ticks + 1
        assert ticks < 200
    assert np.array_equal(q, home) and mode.finished == "at dressing_home" and ticks > 1


class StepPolicy:
    name = "step-policy"

    def __init__(self, delta):
        self.delta, self.resets = delta, 0

    def reset(self):
        self.resets += 1

    def step(self, obs):
        kp = np.full((2, 4, 3), 0.5, np.float32)
        return PolicyOutput(obs.q_arm + self.delta, kp, kp, 0, 0.1)


def autonomy(robot_model, delta=0.0, ticks=3, stale_s=0.25):
    limits = AutonomyLimits(robot_model.arm_indices, robot_model.velocity_limit * DT, stale_s)
    return Autonomy(StepPolicy(delta), ticks, limits, started_t=100.0)


def test_autonomy_clips_the_policy_step_and_completes_after_its_ticks(robot_model):
    mode = autonomy(robot_model, delta=5.0)
    mode.enter()
    assert mode.policy.resets == 1
    q = robot_model.pose("dressing_home")
    for k in range(3):
        q_next = mode.target(tick_input(robot_model, q, t=100.0 + k * DT, seen=perceived(k, 100.0 + k * DT),
                                        seen_ok_t=100.0 + k * DT))
        idx = robot_model.arm_indices
        assert np.allclose(q_next[idx] - q[idx], robot_model.velocity_limit[idx] * DT)
        q = q_next
    assert mode.finished and mode.keypoints_now.shape == (2, 4, 3)
    mode.exit(None)
    assert mode.ended == RunEnd(EndReason.COMPLETED) and not mode.active


def test_autonomy_trips_on_stale_perception_and_on_a_perception_error(robot_model):
    q = robot_model.pose("dressing_home")
    mode = autonomy(robot_model)
    with pytest.raises(Tripped) as tripped:  # the last good frame is 0.3 s old
        mode.target(tick_input(robot_model, q, t=100.3, seen=perceived(0, 100.0), seen_ok_t=100.0))
    assert tripped.value.trip.rule == SafetyRule.STALE_PERCEPTION
    mode = autonomy(robot_model)
    with pytest.raises(Tripped) as tripped:
        mode.target(tick_input(robot_model, q, t=100.05, seen=perceived(1, 100.05, error="sam2: out of memory"),
                               seen_ok_t=100.0))
    assert tripped.value.trip.rule == SafetyRule.PERCEPTION_ERROR and "out of memory" in tripped.value.trip.detail


def test_an_ended_run_says_why(robot_model):
    mode = autonomy(robot_model)
    mode.exit(RunEnd(EndReason.ABORTED, "STOP pressed"))
    assert mode.ended.interrupted and str(mode.ended) == "aborted: STOP pressed"
