"""``dressing-console bench evaluate``: closed-loop episodes per second, in this process and in workers.

The realistic cost of an evaluation episode: the shipped policy through the oracle segmenter, sim
depth and masked depth, with the camera rendered every tick (128 px, like ``evaluate``). The same
``--episodes`` specs (a 25 cm foot at 30/40/50 deg, known and unknown backgrounds) run once with one
worker (this process) and once with ``--workers`` spawned worker processes; each rate is wall-clock
episodes per second of the whole ``run_specs`` call, worker start-up and controller loading included,
so ``speedup`` is what a user of ``evaluate --workers N`` gets. Both runs give the same episodes.
Wall-clock rates need an otherwise idle machine; ``cpu_s_per_episode_*`` (CPU seconds of this process
and its finished workers per episode) says what the parallel run costs in CPU whatever the load, and
``cpu_speedup_bound`` = workers x cpu_s_per_episode_1 / cpu_s_per_episode_N is the most an idle
machine with that many cores could give (workers start once each, so more episodes amortize them).
"""

from __future__ import annotations

import os
import resource
import time


def _specs(n: int) -> list:
    from console.sim.evaluate import EpisodeSpec
    from console.sim.scene import SceneCondition

    conds = [SceneCondition(foot_length_cm=25.0, foot_angle_deg=a, background=b)
             for b in ("known", "unknown_2") for a in (30.0, 40.0, 50.0)]
    return [EpisodeSpec(conds[k % len(conds)], k) for k in range(n)]


def _cpu_s() -> float:
    """CPU seconds of this process and of its waited-for children (the pool's workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run(args) -> dict:
    from console.errors import UserError
    from console.evaluate import EvaluationSetup, run_specs

    workers = int(getattr(args, "workers", 2) or 2)
    episodes = int(getattr(args, "episodes", 8) or 8)
    if workers < 2:
        raise UserError(f"bench evaluate --workers must be at least 2, got {workers}")
    if episodes < 1:
        raise UserError(f"bench evaluate --episodes must be at least 1, got {episodes}")
    setup = EvaluationSetup(getattr(args, "policy", None) or "shipped", "oracle")
    specs = _specs(episodes)
    load = os.getloadavg()[0]
    rates, cpu, outcomes = {}, {}, {}
    for n in (1, workers):
        t0, c0 = time.monotonic(), _cpu_s()
        results = run_specs(setup, specs, n, show_progress=False)  # the pool's workers have exited here
        rates[n] = len(specs) / (time.monotonic() - t0)
        cpu[n] = (_cpu_s() - c0) / len(specs)
        outcomes[n] = [(r.judge.dress_success, r.judge.insert_success, r.judge.failure, r.ticks_to_dress)
                       for r in results]
    return {"episodes_per_s_1": round(rates[1], 4), f"episodes_per_s_{workers}": round(rates[workers], 4),
            "speedup": round(rates[workers] / rates[1], 3), "cpu_s_per_episode_1": round(cpu[1], 2),
            f"cpu_s_per_episode_{workers}": round(cpu[workers], 2),
            "cpu_speedup_bound": round(workers * cpu[1] / cpu[workers], 3), "episodes": len(specs), "ticks": setup.ticks,
            "policy": setup.policy, "segmenter": setup.segmenter, "same_outcomes": outcomes[1] == outcomes[workers],
            "load_avg_before": round(load, 2), "load_avg_after": round(os.getloadavg()[0], 2)}
