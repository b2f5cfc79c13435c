"""The scripted expert on varied trials: it reads the trial's truth and still dresses (>= 95 %) over a
sample of issue 3's grid, each condition with its own seeds, and over trials of the paper cohort."""

from __future__ import annotations

import itertools

from console.sim.cohort import make_cohort
from console.sim.evaluate import run_episode
from console.sim.expert import ExpertController
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld


def test_the_expert_dresses_varied_trials(robot_model):
    grid = [(SceneCondition(foot_length_cm=L, foot_angle_deg=a), 1000 + 7 * k)
            for k, (L, a) in enumerate(itertools.product((19.0, 23.0, 24.0, 25.0, 26.0, 26.5), (30.0, 50.0)))]
    cohort = make_cohort("paper", 2).trials(per_background=1, seed=2)[:8]  # 4 people, 1 known + 1 unknown
    episodes = grid + [(t.condition, t.seed) for t in cohort]
    assert len(episodes) == 20 and len({seed for _, seed in episodes}) == 20
    world, expert = DressingWorld(robot_model), ExpertController(robot_model)
    results = [run_episode(world, expert, cond, seed) for cond, seed in episodes]
    failures = [(c.foot_length_cm, c.foot_angle_deg, seed, r.failure, r.final_phase.name)
                for (c, seed), r in zip(episodes, results, strict=True) if not r.dress_success]
    assert len(failures) <= 1, failures  # >= 19 of 20 (95 %)
    maxima = {round(r.max_tactile_n[2], 2) for r in results}
    assert len(maxima) > 15  # twenty different trials, not one repeated
