"""``dressing-console evaluate``: closed-loop success rates in the simulator.

``--policy expert`` runs the scripted expert; anything else is a checkpoint run the way the console
runs it: the sim camera -> perception (oracle masks by default, or the builtin segmenter seeded by
automatic clicks) -> sim depth -> masked depth -> policy -> velocity-limited arm targets. Wiring
lives here, above policy, perception and sim, which never import each other upward.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from console.errors import UserError
from console.perception.depth import make_depth
from console.perception.evaluation import auto_prompt
from console.perception.oracle import oracle_masks
from console.perception.pipeline import PerceptionPipeline
from console.perception.segmenter import make_segmenter
from console.policy.runner import PolicyObservation
from console.robot.state import Phase, SceneTruth

DT = 0.05
WORKER_STEP_TIMEOUT_S = 120.0  # evaluation is not real time: a CPU ACT chunk takes about a second


class PolicyController:
    """A checkpoint as a sim controller (``reset`` / ``act``), through the console's perception path."""

    needs_images = True

    def __init__(self, runner, model, segmenter: str = "oracle"):
        self.runner = runner
        self.model = model
        self.segmenter = segmenter
        self.max_step = model.velocity_limit * DT
        self.idx = model.arm_indices

    def reset(self, condition, seed: int) -> None:
        self.runner.reset()
        self.pipeline = PerceptionPipeline(make_segmenter(self.segmenter), make_depth("sim"))
        self.q_target = None
        self.prompted = False

    def act(self, obs) -> np.ndarray:
        truth = SceneTruth(obs.object_ids, Phase.APPROACH, 0.0, None, False, False, obs.depth_m)
        if not self.prompted and self.pipeline.segmenter.needs_prompts:
            prompts, _ = auto_prompt(make_segmenter(self.segmenter), obs.rgb, oracle_masks(obs.object_ids))
            self.pipeline.set_prompts(prompts)
        self.prompted = True
        p = self.pipeline.step(obs.rgb, truth)
        if p.error:
            raise UserError(f"perception failed during evaluation: {p.error}")
        out = self.runner.step(PolicyObservation(p.masked_depth, p.masks, obs.rgb, obs.q[self.idx],
                                                 obs.tau[self.idx], obs.tactile))
        base = obs.q.copy() if self.q_target is None else self.q_target
        target = base.copy()
        target[self.idx] = out.q_arm_next
        self.q_target = base + np.clip(target - base, -self.max_step, self.max_step)
        return self.q_target


def policy_factory(name: str, segmenter: str, model):
    """A zero-argument controller factory for ``console.sim.evaluate.evaluate``."""
    if name == "expert":
        from console.sim.expert import expert_controller_factory

        return expert_controller_factory(model)
    if name.startswith(("lerobot:", "console:")):  # a worker process; the lockstep sim waits for its answer
        from console.baselines.client import worker_policy

        runner = worker_policy(name, step_timeout_s=WORKER_STEP_TIMEOUT_S)
    else:
        from console.app import load_runner

        runner = load_runner(name)
    return lambda: PolicyController(runner, model, segmenter)


def run_cli(args) -> int:
    from console.robot.model import RobotModel
    from console.sim.evaluate import conditions_grid, evaluate

    if args.trials < 1:
        raise UserError(f"--trials must be at least 1, got {args.trials}")
    conditions = conditions_grid(args.foot_lengths, args.angles, args.backgrounds)
    if not conditions:
        raise UserError("no conditions: give at least one foot length, angle and background")
    model = RobotModel.load()
    factory = policy_factory(args.policy, args.segmenter, model)
    total = len(conditions) * args.trials
    start = time.monotonic()

    def progress(done: int, total_: int, episode) -> None:
        j = episode.judge
        outcome = "dressed" if j.dress_success else (j.failure or "not dressed")
        c = episode.condition
        print(f"[{done}/{total_}] {c.foot_length_cm:g} cm {c.foot_angle_deg:g} deg {c.background} "
              f"seed {episode.seed}: {outcome}  ({time.monotonic() - start:.0f} s)", file=sys.stderr, flush=True)

    result = evaluate(factory, conditions, trials=args.trials, seed=args.seed, progress=progress, model=model,
                      image_width=128)
    out = result.to_json()
    out["policy"] = args.policy
    out["segmenter"] = args.segmenter if args.policy != "expert" else None
    out["seconds"] = round(time.monotonic() - start, 1)
    if args.json:
        print(json.dumps(out), flush=True)
    else:
        print(f"{args.policy}: dress {out['dress_success_rate']:.0%}, insert {out['insert_success_rate']:.0%} "
              f"over {total} trials; failures {out['failure_modes']}")
        for row in out["by_condition"]:
            print(f"  {row}")
    return 0
