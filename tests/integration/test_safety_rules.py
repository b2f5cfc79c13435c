"""Each safety rule, driven into by the real sim robot, holds the robot on that very tick with its reason.

The loop is stepped synchronously; every rule is exercised through a path an operator or a policy
can take (jogging, a policy proposing targets, a stalled policy, a dead camera), with limits set
so that the path reaches them in a few ticks.
"""

from __future__ import annotations

import numpy as np
import pytest

from console.control import intents as I
from console.control.outcome import EndReason, SafetyRule
from console.control.safety import SafetyConfig
from console.control.snapshot import Mode
from console.robot.teleop import Pattern
from tests.integration.conftest import ScriptedPolicy, jog, prompt_both, wait_for_camera


def run_until_trip(loop, drive, max_ticks=200):
    """Call ``drive(loop)`` before each tick until the safety supervisor trips; return the tripping snapshot."""
    for _ in range(max_ticks):
        before = loop.q_target.copy() if loop.q_target is not None else None
        drive(loop)
        snap = loop.step()
        if snap.safety.fault:
            record = loop.tick_log[-1]
            if not record.held:  # found at the end of a tick (an overrun): the very next tick holds
                loop.step()
                record = loop.tick_log[-1]
            assert record.held, "the robot must hold on the tick that tripped, or the next one at the latest"
            assert snap.mode == Mode.HOLD
            if before is not None:
                # The command sent on the tripping tick keeps the robot where it is, not where it was aimed.
                assert np.abs(snap.q_target - snap.q).max() < 1e-9 or np.allclose(snap.q_target, before)
            return snap
    raise AssertionError(f"no trip within {max_ticks} ticks; last message: {loop.message}")


@pytest.mark.parametrize("rule, config, d, pattern", [
    ("velocity_limit", SafetyConfig(velocity_factor=0.02), (0.0, 0.0, 0.008), Pattern.PARALLEL),
    ("target_jump", SafetyConfig(max_target_jump_rad=0.002), (0.008, 0.0, 0.0), Pattern.PARALLEL),
    ("torque_limit", SafetyConfig(torque_fraction=0.05), (0.004, 0.0, 0.0), Pattern.PARALLEL),
    ("workspace", SafetyConfig(workspace_min=(0.05, -0.5, 0.70)), (0.0, 0.0, -0.008), Pattern.PARALLEL),
    ("hand_distance", SafetyConfig(min_hand_distance_m=0.36), (0.0, -0.008, 0.0), Pattern.ALTERNATING),
])
def test_teleop_into_each_rule_holds_with_its_reason(make_loop, rule, config, d, pattern):
    loop = make_loop(config, render=False)
    loop.step()
    snap = run_until_trip(loop, lambda lp: jog(lp, d, pattern))
    assert snap.safety.fault.rule == SafetyRule(rule), snap.safety.fault
    # Latched: new jogs are refused until the controller acknowledges the fault.
    jog(loop, d, pattern)
    after = loop.step()
    assert after.mode == Mode.HOLD and after.safety.fault
    loop.post(I.ClearFault(None))
    assert loop.step().safety.fault is None


def test_overstretching_the_sock_trips_the_tactile_limit(make_loop):
    """Bring the thumbs into the sock's opening, then pull them apart until the hoop tension is too high."""
    loop = make_loop(SafetyConfig(tactile_limit_n=8.0), render=False)
    loop.step()
    ticks = iter(range(10_000))

    def drive(lp):
        gap = np.linalg.norm(np.subtract(*lp.model.thumb_tips(lp.q_target)))
        closing = next(ticks) < 200 and gap > 0.036  # the opening goes on the thumbs below ~4 cm
        jog(lp, (0.0, -0.004 if closing else 0.004, 0.0), Pattern.ALTERNATING)

    snap = run_until_trip(loop, drive, max_ticks=300)
    assert snap.safety.fault.rule == SafetyRule.TACTILE_LIMIT, snap.safety.fault


def test_policy_pushing_a_joint_past_its_limit_trips(make_loop, robot_model):
    upper = robot_model.upper[robot_model.arm_indices]
    beyond = ScriptedPolicy(lambda tick, q: np.where(np.arange(14) == 3, upper[3] + 0.5, q))
    loop = make_loop(policy=beyond)
    wait_for_camera(loop)
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    snap = run_until_trip(loop, lambda lp: None, max_ticks=400)
    assert snap.safety.fault.rule == SafetyRule.JOINT_POSITION_LIMIT, snap.safety.fault
    assert snap.autonomy.ended.reason == EndReason.FAULT


def test_stale_perception_during_autonomy_trips(make_loop):
    loop = make_loop(policy=ScriptedPolicy(lambda tick, q: q), render=False)  # no camera frames at all
    loop.step()
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    snap = run_until_trip(loop, lambda lp: __import__("time").sleep(0.06), max_ticks=20)
    assert snap.safety.fault.rule == SafetyRule.STALE_PERCEPTION


def test_overrunning_policy_trips_the_loop_watchdog(make_loop):
    loop = make_loop(policy=ScriptedPolicy(lambda tick, q: q, delay_s=0.12), overrun_watchdog=True)
    wait_for_camera(loop)
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    snap = run_until_trip(loop, lambda lp: None, max_ticks=10)
    assert snap.safety.fault.rule == SafetyRule.LOOP_OVERRUN


def test_perception_backend_raising_mid_run_stops_safely(make_loop):
    loop = make_loop(policy=ScriptedPolicy(lambda tick, q: q))
    wait_for_camera(loop)
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    for _ in range(3):
        loop.step()
    assert loop.mode.kind == Mode.AUTONOMOUS

    def broken(*args, **kwargs):
        raise RuntimeError("backend crashed")

    loop.perception.pipeline.segmenter.track = broken
    import time

    snap = run_until_trip(loop, lambda lp: time.sleep(0.06), max_ticks=40)
    assert snap.safety.fault.rule == SafetyRule.PERCEPTION_ERROR and "backend crashed" in snap.safety.fault.detail


def test_start_pose_check_ramps_home_first(make_loop):
    loop = make_loop(policy=ScriptedPolicy(lambda tick, q: q))
    wait_for_camera(loop)
    for _ in range(15):
        jog(loop, (0.0, 0.0, 0.008))
        loop.step()
    assert loop.safety.start_pose_error(loop.bus.latest().q, loop.home) is not None
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    modes = []
    for _ in range(200):
        modes.append(loop.step().mode)
        if modes[-1] == Mode.AUTONOMOUS:
            break
    assert Mode.HOMING in modes and modes[-1] == Mode.AUTONOMOUS
    assert loop.safety.start_pose_error(loop.bus.latest().q, loop.home) is None


def test_autonomy_refuses_to_start_without_prompts_or_policy(make_loop):
    loop = make_loop(policy=None, render=False)
    loop.step()
    loop.post(I.StartAutonomous(None))
    snap = loop.step()
    assert snap.mode == Mode.HOLD and "no policy" in snap.message
    loop.policy = ScriptedPolicy(lambda tick, q: q)
    loop.post(I.StartAutonomous(None))
    snap = loop.step()
    assert snap.mode == Mode.HOLD and "sock" in snap.message and "foot" in snap.message


def test_estop_latches_until_the_controller_clears_it(make_loop):
    loop = make_loop(render=False)
    loop.roles.connect(7)
    loop.roles.connect(8)
    loop.step()
    assert loop.post(I.EStop(8)).ok, "anyone may e-stop"
    snap = loop.step()
    assert snap.mode == Mode.ESTOP and snap.safety.estop
    jog(loop, (0.01, 0, 0), client_id=7)
    assert loop.step().mode == Mode.ESTOP, "no motion while latched"
    assert not loop.post(I.ClearEStop(8)).ok, "an observer cannot clear it"
    loop.post(I.ClearEStop(7))
    assert loop.step().mode == Mode.HOLD


def test_a_stop_cancels_motion_queued_before_it(make_loop):
    """A jog still in the queue when STOP arrives must not restart the motion on the next tick."""
    loop = make_loop(render=False)
    loop.step()
    jog(loop, (0.0, 0.0, 0.008))
    loop.post(I.Stop(None, "operator stop"))
    held = loop.bus.latest().q_target.copy()
    snap = loop.step()
    assert snap.mode == Mode.HOLD, "the queued jog restarted teleop after the stop"
    assert np.allclose(snap.q_target, held, atol=1e-9) or np.allclose(snap.q_target, snap.q, atol=1e-9)
    jog(loop, (0.0, 0.0, 0.008))  # a jog asked for after the stop is honoured
    assert loop.step().mode == Mode.TELEOP
