"""``dressing-console bench evaluate``: closed-loop episodes per second, in this process and in workers.

The realistic cost of an evaluation episode: the shipped policy through the oracle segmenter, sim
depth and masked depth, with the camera rendered every tick (128 px, like ``evaluate``). The same
``--episodes`` specs (a 25 cm foot at 30/40/50 deg, known and unknown backgrounds) run once with one
worker (this process) and once with ``--workers`` spawned worker processes; each rate is wall-clock
episodes per second of the whole ``run_specs`` call, worker start-up and controller loading included,
so ``speedup`` is what a user of ``evaluate --workers N`` gets. Both runs give the same episodes.
"""

from __future__ import annotations

import os
import time


def _specs(n: int) -> list:
    from console.sim.evaluate import EpisodeSpec
    from console.sim.scene import SceneCondition

    conds = [SceneCondition(foot_length_cm=25.0, foot_angle_deg=a, background=b)
             for b in ("known", "unknown_2") for a in (30.0, 40.0, 50.0)]
    return [EpisodeSpec(conds[k % len(conds)], k) for k in range(n)]


def run(args) -> dict:
    from console.errors import UserError
    from console.evaluate import EvaluationSetup, run_specs

    workers = int(getattr(args, "workers", 2) or 2)
    episodes = int(getattr(args, "episodes", 4) or 4)
    if workers < 2:
        raise UserError(f"bench evaluate --workers must be at least 2, got {workers}")
    if episodes < 1:
        raise UserError(f"bench evaluate --episodes must be at least 1, got {episodes}")
    setup = EvaluationSetup(getattr(args, "policy", None) or "shipped", "oracle")
    specs = _specs(episodes)
    load = os.getloadavg()[0]
    rates, outcomes = {}, {}
    for n in (1, workers):
        t0 = time.monotonic()
        results = run_specs(setup, specs, n, show_progress=False)
        rates[n] = len(specs) / (time.monotonic() - t0)
        outcomes[n] = [(r.judge.dress_success, r.judge.insert_success, r.judge.failure, r.ticks_to_dress)
                       for r in results]
    return {"episodes_per_s_1": round(rates[1], 4), f"episodes_per_s_{workers}": round(rates[workers], 4),
            "speedup": round(rates[workers] / rates[1], 3), "episodes": len(specs), "ticks": setup.ticks,
            "policy": setup.policy, "segmenter": setup.segmenter, "same_outcomes": outcomes[1] == outcomes[workers],
            "load_avg_before": round(load, 2), "load_avg_after": round(os.getloadavg()[0], 2)}
