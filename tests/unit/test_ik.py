"""DualArmIK: accuracy on reachable footrest targets, limits, velocity box, which joints move."""

from __future__ import annotations

import numpy as np
import pytest

from console.errors import UserError
from console.robot.ik import DualArmIK
from console.robot.state import THUMB_TIP_FRAMES


@pytest.fixture(scope="module")
def ik(robot_model):
    return DualArmIK(robot_model)


def reachable_targets(m, count: int, seed: int) -> list[np.ndarray]:
    """Thumb-tip pairs from FK of random arm configurations near dressing_home, in the footrest region
    (x 0.35..0.75 m, z 0.40..0.75 m). Each arm is sampled on its own (the arms are independent chains)."""
    rng = np.random.default_rng(seed)
    home = m.pose("dressing_home")
    tips: list[list[np.ndarray]] = [[], []]
    for side in (0, 1):
        ai = m.arm_indices[7 * side:7 * side + 7]
        while len(tips[side]) < count:
            q = home.copy()
            q[ai] = np.clip(home[ai] + rng.normal(0.0, 0.6, 7), m.lower[ai], m.upper[ai])
            t = m.thumb_tips(q)[side]
            if 0.35 < t[0] < 0.75 and 0.40 < t[2] < 0.75:
                tips[side].append(t)
    return [np.stack(pair) for pair in zip(*tips, strict=True)]


def test_200_reachable_targets_within_1mm_and_limits(robot_model, ik):
    m = robot_model
    home = m.pose("dressing_home")
    non_arm = np.setdiff1d(np.arange(m.n), m.arm_indices)
    for t in reachable_targets(m, 200, seed=0):
        r = ik.solve(home, dict(zip(THUMB_TIP_FRAMES, t, strict=True)), max_iters=200)
        assert r.max_error_m < 1e-3
        assert np.all(r.q >= m.lower) and np.all(r.q <= m.upper)
        assert np.array_equal(r.q[non_arm], home[non_arm])  # only arm joints move
        assert m.thumb_tips(r.q) == pytest.approx(t, abs=1e-3)  # the reported error is the real one


def test_notes_reachability_table(robot_model, ik):
    """notes/airec.md: left palm targets on the 45 cm footrest are reached; x 0.75 is past the edge."""
    home = robot_model.pose("dressing_home")
    for p in [(0.45, 0.1, 0.55), (0.55, 0.1, 0.55), (0.65, 0.1, 0.55), (0.55, 0.1, 0.45), (0.45, 0.1, 0.40)]:
        assert ik.solve(home, {"left_hand/palm_link": np.array(p)}, max_iters=300).max_error_m < 1e-3
    far = ik.solve(home, {"left_hand/palm_link": np.array([0.75, 0.1, 0.55])}, max_iters=300)
    assert 0.005 < far.max_error_m < 0.03 and not far.converged


def test_one_arm_target_moves_only_that_arm(robot_model, ik):
    m = robot_model
    home = m.pose("dressing_home")
    target = m.thumb_tips(home)[1] + [0.05, 0.0, -0.05]
    r = ik.solve(home, {THUMB_TIP_FRAMES[1]: target})
    assert r.converged
    moved = np.flatnonzero(r.q != home)
    assert set(moved) <= {m.index(f"right_arm/joint_{i}") for i in range(1, 8)} and moved.size > 0


def test_velocity_box_per_tick(robot_model, ik):
    m = robot_model
    home = m.pose("dressing_home")
    far = m.thumb_tips(home) + [[0.3, 0.0, -0.2], [0.3, 0.0, -0.2]]
    dt = 0.05
    r = ik.solve(home, dict(zip(THUMB_TIP_FRAMES, far, strict=True)), dt=dt)
    assert np.all(np.abs(r.q - home) <= m.velocity_limit * dt + 1e-12)
    assert not r.converged and r.iterations < 100  # stops when the box is exhausted, not at max_iters
    # progress was made toward the targets
    before = np.linalg.norm(m.thumb_tips(home) - far, axis=1)
    after = np.linalg.norm(m.thumb_tips(r.q) - far, axis=1)
    assert np.all(after < before - 0.01)


def test_limits_hold_for_unreachable_targets_and_outside_seed(robot_model, ik):
    m = robot_model
    home = m.pose("dressing_home")
    r = ik.solve(home, {THUMB_TIP_FRAMES[0]: np.array([2.0, 1.0, 0.0])}, max_iters=100)
    assert np.all(r.q >= m.lower) and np.all(r.q <= m.upper)
    assert r.max_error_m > 0.5
    # a seed slightly beyond a limit (measured overshoot) comes back inside
    seed = home.copy()
    i = m.index("left_arm/joint_4")
    seed[i] = m.upper[i] + 0.01
    r = ik.solve(seed, {THUMB_TIP_FRAMES[0]: m.thumb_tips(home)[0]})
    assert m.lower[i] <= r.q[i] <= m.upper[i]
    # and with a velocity box: it moves back toward the limit by at most one tick
    seed[i] = m.upper[i] + 1.0
    r = ik.solve(seed, {THUMB_TIP_FRAMES[0]: m.thumb_tips(home)[0]}, dt=0.05)
    assert r.q[i] == pytest.approx(seed[i] - m.velocity_limit[i] * 0.05)


def test_null_space_bias_keeps_the_task(robot_model):
    m = robot_model
    home = m.pose("dressing_home")
    t = reachable_targets(m, 1, seed=3)[0]
    no_bias = DualArmIK(m, null_gain=0.0).solve(home, dict(zip(THUMB_TIP_FRAMES, t, strict=True)), max_iters=200)
    bias = DualArmIK(m, null_gain=0.05).solve(home, dict(zip(THUMB_TIP_FRAMES, t, strict=True)), max_iters=200)
    assert no_bias.converged and bias.converged
    ai = m.arm_indices
    assert np.linalg.norm(bias.q[ai] - home[ai]) <= np.linalg.norm(no_bias.q[ai] - home[ai]) + 1e-6


def test_bad_target_frame(robot_model, ik):
    with pytest.raises(UserError, match="not moved by any arm"):
        ik.solve(robot_model.pose("zero"), {"head/see3cam_right_optical": np.zeros(3)})
    with pytest.raises(UserError, match="unknown frame"):
        ik.solve(robot_model.pose("zero"), {"no/such_frame": np.zeros(3)})
