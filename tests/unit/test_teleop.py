"""Teleop mapping: parallel and alternating patterns, single hands, velocity limits, the Home ramp."""

from __future__ import annotations

import numpy as np
import pytest

from console.robot.teleop import JogCommand, Pattern, TeleopMapper, move_toward


@pytest.fixture(scope="module")
def mapper(robot_model):
    return TeleopMapper(robot_model)


def run_ticks(mapper, q, jog, pattern, ticks):
    """The robot tracks each target exactly (an ideal position controller)."""
    for _ in range(ticks):
        q_next, _ = mapper.targets(q, jog, pattern)
        assert np.all(np.abs(q_next - q) <= mapper.model.velocity_limit * mapper.dt + 1e-12)
        assert np.all(q_next >= mapper.model.lower) and np.all(q_next <= mapper.model.upper)
        q = q_next
    return q


D = np.array([0.004, 0.002, -0.003])  # m per tick


def test_parallel_moves_both_thumbs_by_d(robot_model, mapper):
    q0 = robot_model.pose("dressing_home")
    tips0 = robot_model.thumb_tips(q0)
    q = run_ticks(mapper, q0, JogCommand("both", D), Pattern.PARALLEL, 5)
    moved = robot_model.thumb_tips(q) - tips0
    assert moved == pytest.approx(np.stack([5 * D, 5 * D]), abs=1e-3)


def test_alternating_moves_them_in_opposite_directions(robot_model, mapper):
    q0 = robot_model.pose("dressing_home")
    tips0 = robot_model.thumb_tips(q0)
    q = run_ticks(mapper, q0, JogCommand("both", D), Pattern.ALTERNATING, 5)
    moved = robot_model.thumb_tips(q) - tips0
    assert moved == pytest.approx(np.stack([5 * D, -5 * D]), abs=1e-3)


@pytest.mark.parametrize("hand, moving", [("left", 0), ("right", 1)])
def test_one_hand_moves_alone(robot_model, mapper, hand, moving):
    q0 = robot_model.pose("dressing_home")
    tips0 = robot_model.thumb_tips(q0)
    q = run_ticks(mapper, q0, JogCommand(hand, D), Pattern.ALTERNATING, 3)
    moved = robot_model.thumb_tips(q) - tips0
    assert moved[moving] == pytest.approx(3 * D, abs=1e-3)
    assert moved[1 - moving] == pytest.approx(np.zeros(3), abs=1e-12)


def test_thumb_targets_and_a_big_jog_stays_within_velocity(robot_model, mapper):
    q0 = robot_model.pose("dressing_home")
    jog = JogCommand("both", [0.2, 0.0, 0.0])  # far more than one tick allows
    q1, tgt = mapper.targets(q0, jog, Pattern.PARALLEL)
    assert tgt == pytest.approx(robot_model.thumb_tips(q0) + [0.2, 0.0, 0.0])
    assert np.all(np.abs(q1 - q0) <= robot_model.velocity_limit * mapper.dt + 1e-12)
    assert np.all(robot_model.thumb_tips(q1)[:, 0] > robot_model.thumb_tips(q0)[:, 0] + 0.01)


def test_jog_command_validation():
    with pytest.raises(ValueError):
        JogCommand("up", [0, 0, 0])
    with pytest.raises(ValueError):
        JogCommand("left", [0, 0])
    with pytest.raises(ValueError):
        JogCommand("left", [0, np.nan, 0])
    assert Pattern.PARALLEL.toggled() is Pattern.ALTERNATING and Pattern("parallel") is Pattern.PARALLEL


def test_move_toward_ramps_under_velocity_and_arrives(robot_model, mapper):
    m = robot_model
    q = m.pose("zero")
    goal = m.pose("dressing_home")
    cap = 0.5 * m.velocity_limit * 0.05
    ticks = 0
    while ticks < 400:
        ticks += 1
        q_next = move_toward(m, q, goal)
        step = q_next - q
        assert np.all(np.abs(step) <= cap + 1e-12)
        # a straight line in joint space: the step is parallel to the remaining way
        rest = goal - q
        assert np.allclose(step * np.linalg.norm(rest), rest * np.linalg.norm(step), atol=1e-9)
        q = q_next
        if np.array_equal(q, goal):
            break
    assert np.array_equal(q, goal)
    # the slowest joint sets the pace: torso/joint_2 turns 100 deg at 0.5 x 90 deg/s -> 2.22 s = 45 ticks
    assert ticks == 45
    assert np.array_equal(mapper.move_toward(goal, goal), goal)
