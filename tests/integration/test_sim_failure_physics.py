"""The sim's failures against the paper's human trials: one sock for every foot, so a controller that
does not adapt to the foot it sees (the 19 cm / 40 deg expert demo replayed open loop) dresses the
19 cm foot but fails the paper's 23-26.5 cm feet, mostly by heel catch (the arms go on before the
larger heel has let the rim past), while the expert, which reads the foot, dresses them."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from console.sim.evaluate import EpisodeSpec, run_spec
from console.sim.expert import ExpertController, ScriptedExpert
from console.sim.judge import EPISODE_TICKS
from console.sim.scene import FootModel, SceneCondition
from console.sim.variation import NOMINAL, draw_variation
from console.sim.world import DressingWorld

DEMO = SceneCondition(foot_length_cm=19.0, foot_angle_deg=40.0)
LARGE_FEET_CM = (23.0, 24.0, 25.0, 26.0, 26.5)  # the paper's participants
SEEDS = (1, 2, 3)


class DemoReplay:
    """The demo's joint targets tick by tick, whatever the trial: it sees nothing (non-adaptive)."""

    needs_images = False

    def __init__(self, targets: np.ndarray) -> None:
        self.targets = targets
        self._tick = 0

    def reset(self, condition, seed) -> None:
        self._tick = 0

    def act(self, observation) -> np.ndarray:
        q = self.targets[min(self._tick, len(self.targets) - 1)]
        self._tick += 1
        return q.copy()


@pytest.fixture(scope="module")
def world(robot_model):
    return DressingWorld(robot_model)


def expert_demo(robot_model, world, opening: str = "foot") -> np.ndarray:
    """The expert's joint targets on the nominal 19 cm, 40 deg trial (it dresses it)."""
    step = world.reset(DEMO, 0, variation=NOMINAL)
    expert = ScriptedExpert(robot_model, DEMO, 0, variation=NOMINAL, opening=opening)
    targets = []
    for _ in range(EPISODE_TICKS):
        targets.append(expert.act(step))
        step = world.step(targets[-1])
    assert step.sock.failure is None and step.sock.phase.name == "DONE"
    return np.array(targets)


@pytest.fixture(scope="module")
def demo_targets(robot_model, world):
    return expert_demo(robot_model, world)


def large_feet_specs():
    return [EpisodeSpec(SceneCondition(foot_length_cm=L, foot_angle_deg=40.0), seed)
            for L in LARGE_FEET_CM for seed in SEEDS]


def test_a_larger_foot_needs_a_wider_and_longer_path(robot_model):
    experts = [ScriptedExpert(robot_model, SceneCondition(foot_length_cm=L), 0, variation=NOMINAL)
               for L in (19.0, *LARGE_FEET_CM)]
    needs, widths = [e.foot.max_required_width for e in experts], [e.full_width for e in experts]
    heels = [e.foot.s_heel for e in experts]
    assert np.all(np.diff(needs) > 0) and np.all(np.diff(widths) >= 0)
    assert np.all(np.diff(heels) > 0) and heels[-1] - heels[0] > 0.06
    # the 19 cm demo's opening is too narrow for every larger heel of the nominal shape
    assert all(widths[0] < e.foot.max_required_width for e in experts[1:])


def test_the_replayed_demo_fails_larger_feet_mostly_by_heel_catch(robot_model, world, demo_targets):
    replay = DemoReplay(demo_targets)
    results = [(spec, run_spec(world, replay, spec).judge) for spec in large_feet_specs()]
    dressed = sum(r.dress_success for _, r in results)
    failures = Counter(r.failure for _, r in results if r.failure)
    assert dressed <= 0.2 * len(results), failures
    assert failures.most_common(1)[0][0] == "heel_catch" and failures["heel_catch"] >= len(results) / 2, failures
    for spec, r in results:  # caught before the heel had passed: the toe went in, the heel did not
        if r.failure == "heel_catch":
            heel = FootModel.of(spec.condition, draw_variation(spec.condition, spec.seed)).s_heel
            assert r.insert_success and r.final_progress_m < heel


def test_the_expert_dresses_the_same_larger_feet(robot_model, world):
    expert = ExpertController(robot_model)
    results = [run_spec(world, expert, spec).judge for spec in large_feet_specs()]
    failures = [r.failure for r in results if not r.dress_success]
    assert len(failures) <= 0.05 * len(results), failures


def test_the_replayed_demo_still_dresses_the_19_cm_foot(robot_model, world, demo_targets):
    replay = DemoReplay(demo_targets)
    results = [run_spec(world, replay, EpisodeSpec(DEMO, seed)).judge for seed in range(1, 7)]
    assert sum(r.dress_success for r in results) >= 4, [r.failure for r in results]
    # what it misses there is a foot placed off its line (the trial's placement), never the sock
    assert {r.failure for r in results} <= {None, "misaligned_approach"}, [r.failure for r in results]


def test_a_demo_opened_to_the_socks_width_is_no_longer_held_by_the_larger_heels(robot_model, world):
    """The other opening (demos --opening sock): the 19 cm demo already opens as wide as the 24 cm foot needs.
    Replayed, no larger heel holds it; what it still misses is the foot it cannot see (placed off its line, a
    longer path to the ankle), so about half of these trials: docs/sim.md "The demos' opening"."""
    replay = DemoReplay(expert_demo(robot_model, world, opening="sock"))
    specs = [EpisodeSpec(SceneCondition(foot_length_cm=L, foot_angle_deg=40.0), seed)
             for L in LARGE_FEET_CM for seed in range(1, 7)]
    results = [run_spec(world, replay, spec).judge for spec in specs]
    dressed = sum(r.dress_success for r in results)
    failures = Counter(r.failure for r in results if r.failure)
    assert 0.3 * len(specs) <= dressed <= 0.8 * len(specs), (dressed, failures)  # measured 16 of 30
    assert failures["heel_catch"] <= 1, failures
