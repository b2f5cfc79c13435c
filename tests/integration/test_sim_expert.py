"""The scripted expert in closed loop: it dresses, each perturbation knob provokes its own failure (and a
milder one does not), the tactile calibration, and determinism."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from console.sim.evaluate import conditions_grid, evaluate, run_episode
from console.sim.expert import ExpertController, ExpertKnobs, expert_controller_factory
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld

COND = SceneCondition(foot_length_cm=19.0, foot_angle_deg=40.0)


@pytest.fixture(scope="module")
def world(robot_model):
    return DressingWorld(robot_model)


def episode(robot_model, world, knobs=None, cond=COND, seed=0):
    return run_episode(world, ExpertController(robot_model, knobs), cond, seed)


def test_expert_dresses_and_finishes_within_the_demo_length(robot_model, world):
    r = episode(robot_model, world)
    assert r.insert_success and r.dress_success and r.failure is None
    from console.sim.expert import ScriptedExpert

    assert ScriptedExpert(robot_model, COND, 0).finish_tick <= 215


def test_the_gather_ends_at_one_pre_pose_and_the_approach_bends_toward_each_foot(robot_model):
    from console.sim.expert import ScriptedExpert

    def joints(angle, ticks=60):
        cond = SceneCondition(foot_length_cm=19.0, foot_angle_deg=angle)
        w = DressingWorld(robot_model, cond, 0)
        step, ex, out = w.reset(cond, 0), ScriptedExpert(robot_model, cond, 0), []
        for _ in range(ticks):
            step = w.step(ex.act(step))
            out.append(step.q.copy())
        return np.array(out), int(ex.bounds[1])

    (a, gathered), (b, _) = joints(30.0), joints(50.0)
    # the same up to joint 7's compliance under the sock's slightly different pull (< 1 mrad)
    assert np.abs(a[:gathered] - b[:gathered]).max() < 1e-3
    assert np.abs(a[-1] - b[-1]).max() > 0.2  # by the end of the approach the arms follow each foot


SOCK_SIZE = SceneCondition(foot_length_cm=25.0, foot_angle_deg=40.0)  # a foot the paper's sock is made for


@pytest.mark.parametrize(("knob", "bad", "mild", "failure", "cond"), [
    ("stretch", 0.6, 0.92, "toe_snag", COND),
    ("narrow_after_toe", 0.65, 0.97, "snag_stall", COND),  # narrower than the instep: caught on the sole
    ("narrow_after_toe", 0.85, 0.97, "heel_catch", COND),  # wide enough for the sole, not for the heel
    ("lift_early_m", 0.06, 0.02, "heel_catch", COND),
    ("lateral_m", 0.035, 0.015, "misaligned_approach", COND),
    ("tilt_deg", 30.0, 8.0, "misaligned_approach", COND),
    ("squeeze_m", 0.05, 0.01, "arm_collision", COND),
    # overstretching needs a foot the sock fits: on a 19 cm foot the 24-26 cm sock has room to spare
    ("stretch", 1.25, 1.1, "excessive_force", SOCK_SIZE),
    ("stretch", 1.35, 1.25, "sock_dropped", SOCK_SIZE),
])
def test_each_perturbation_triggers_its_failure(robot_model, world, knob, bad, mild, failure, cond):
    r_bad = episode(robot_model, world, ExpertKnobs(**{knob: bad}), cond)
    assert r_bad.failure == failure and not r_bad.dress_success
    r_mild = episode(robot_model, world, ExpertKnobs(**{knob: mild}), cond)
    assert r_mild.failure != failure
    if failure != "sock_dropped":  # 1.25 is past the force limit, only not past the drop width
        assert r_mild.dress_success


def test_insert_success_without_dress_success_on_heel_catch(robot_model, world):
    r = episode(robot_model, world, ExpertKnobs(lift_early_m=0.06))
    assert r.insert_success and not r.dress_success


def test_tactile_maxima_match_the_paper_for_24_to_26_cm(robot_model):
    conds = conditions_grid([24.0, 25.0, 26.0], [40.0])
    res = evaluate(expert_controller_factory(robot_model), conds, trials=1, model=robot_model)
    maxima = np.array([e.judge.max_tactile_n for e in res.episodes])
    for k, target in enumerate((19.0, 21.0, 22.0)):
        assert np.all(np.abs(maxima[:, k] - target) <= 0.15 * target), (k, maxima[:, k])
    assert np.ptp(maxima, axis=0).max() < 1.5  # stable across foot sizes
    assert np.all(np.diff(maxima, axis=1) > 0)  # toe < toe-heel < heel-ankle


def _episode_hash(model, seed):
    world = DressingWorld(model, COND, seed)
    ctrl = ExpertController(model)
    ctrl.reset(COND, seed)
    step = world.last
    h = hashlib.sha256()
    for tick in range(120):
        step = world.step(ctrl.act(step))
        for a in (step.q, step.tau, step.tactile, step.thumb_forces):
            h.update(np.ascontiguousarray(a).tobytes())
        if tick % 40 == 0:
            r = world.render(64)
            h.update(r.rgb.tobytes() + r.object_ids.tobytes() + r.depth_m.tobytes())
    return h.hexdigest()


def test_same_seed_same_episode_bytes(robot_model):
    a, b = _episode_hash(robot_model, 3), _episode_hash(robot_model, 3)
    assert a == b
    assert _episode_hash(robot_model, 4) != a


@pytest.mark.slow
def test_expert_success_over_the_issue_grid(robot_model):
    conds = conditions_grid([19, 23, 24, 25, 26, 26.5], [30, 40, 50], ["known", "unknown_1", "unknown_3", "unknown_5"])
    res = evaluate(expert_controller_factory(robot_model), conds, trials=2, model=robot_model).to_json()
    assert res["trials"] == 144
    assert res["dress_success_rate"] >= 0.95, res["failure_modes"]
    assert len(res["by_condition"]) == 72
