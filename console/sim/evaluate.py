"""Closed-loop evaluation in the sim: run a controller over a list of episode specs and judge each one.

A controller is any object with ``reset(condition, seed)`` and ``act(observation) -> q_target (n,)``;
an optional ``needs_images = False`` attribute skips rendering (the expert and the judge need no
pixels), which makes a 144-episode grid take seconds instead of minutes.

An evaluation is a list of ``EpisodeSpec`` (condition, seed, optional participant); each spec is run by
``run_spec`` on a world reset from that spec alone, so a spec's result does not depend on which
process runs it or what ran before (the wiring runs specs in worker processes or on Ray).
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from console.robot.state import Phase
from console.sim.judge import EPISODE_TICKS, Judge, JudgeResult
from console.sim.render import image_height
from console.sim.scene import SceneCondition, expand_backgrounds
from console.sim.world import DressingWorld, WorldStep


@dataclass(frozen=True)
class SimObservation:
    """What a controller sees each tick: RobotState-like fields (RobotModel.joint_names order, SI) plus
    the camera (rgb (H, W, 3) uint8, object_ids (H, W) uint8, depth_m (H, W) float32; None when the
    controller needs no images), the tick, and the world step itself for scripted controllers."""

    tick: int
    t: float
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    tactile: np.ndarray
    rgb: np.ndarray | None
    object_ids: np.ndarray | None
    depth_m: np.ndarray | None
    thumbs: np.ndarray
    T_world_foot: np.ndarray
    step: WorldStep


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to run: the condition, its seed and, in a cohort, who and which background group."""

    condition: SceneCondition
    seed: int
    participant_id: str | None = None
    background_group: str | None = None  # "known" | "unknown" (None: from the background's name)


@dataclass(frozen=True)
class EpisodeResult:
    condition: SceneCondition
    seed: int
    judge: JudgeResult
    participant_id: str | None = None
    background_group: str | None = None
    ticks_to_dress: int | None = None  # the first tick the sock reached the ankle (phase DONE)


@dataclass(frozen=True)
class EvaluationResult:
    episodes: tuple[EpisodeResult, ...]

    def to_json(self) -> dict:
        """Flat keys of ARCHITECTURE.md's ``evaluate`` row plus per-phase tactile means (N)."""
        eps = self.episodes
        n = len(eps)

        def rates(items):
            k = max(len(items), 1)
            return (sum(e.judge.dress_success for e in items) / k, sum(e.judge.insert_success for e in items) / k)

        by: dict[tuple, list[EpisodeResult]] = {}
        for e in eps:
            by.setdefault(tuple(e.condition.label().items()), []).append(e)
        by_condition = []
        for key, items in by.items():
            d, i = rates(items)
            by_condition.append(dict(key) | {"trials": len(items), "dress_success_rate": d, "insert_success_rate": i})
        dress, insert = rates(eps)
        failures = Counter(e.judge.failure or "none" for e in eps)
        out = {"trials": n, "dress_success_rate": dress, "insert_success_rate": insert,
               "by_condition": by_condition, "failure_modes": dict(sorted(failures.items()))}
        for k, name in enumerate(("toe", "toe_heel", "heel_ankle")):
            vals = [e.judge.max_tactile_n[k] for e in eps if e.judge.max_tactile_n[k] > 0]
            out[f"max_tactile_{name}_mean_n"] = float(np.mean(vals)) if vals else 0.0
        return out


def conditions_grid(foot_lengths: Iterable[float], angles: Iterable[float],
                    backgrounds: Iterable[str] = ("known",)) -> list[SceneCondition]:
    """Every combination (``unknown`` expands to all unknown backgrounds); UserError on bad values."""
    bgs = expand_backgrounds(list(backgrounds))
    return [SceneCondition(foot_length_cm=float(L), foot_angle_deg=float(a), background=b)
            for L, a, b in itertools.product(foot_lengths, angles, bgs)]


def observe(world: DressingWorld, step: WorldStep, image_width: int | None) -> SimObservation:
    rgb = ids = depth = None
    if image_width:
        r = world.render(image_width, image_height(image_width))
        rgb, ids, depth = r.rgb, r.object_ids, r.depth_m
    return SimObservation(step.tick, step.t, step.q, step.dq, step.tau, step.tactile, rgb, ids, depth,
                          step.thumbs, step.T_world_foot, step)


def specs_grid(conditions: Iterable[SceneCondition], trials: int, seed: int = 0) -> list[EpisodeSpec]:
    """``trials`` seeds per condition (seed, seed + 1, ...), condition by condition."""
    return [EpisodeSpec(cond, seed + k) for cond in conditions for k in range(trials)]


def run_spec(world: DressingWorld, controller, spec: EpisodeSpec, ticks: int = EPISODE_TICKS,
             image_width: int | None = None) -> EpisodeResult:
    """One closed-loop episode of ``ticks`` control ticks from a freshly reset world, judged."""
    step = world.reset(spec.condition, spec.seed)
    controller.reset(spec.condition, spec.seed)
    judge = Judge(ticks)
    dressed_at = None
    for _ in range(ticks):
        step = world.step(controller.act(observe(world, step, image_width)))
        judge.observe(step)
        if dressed_at is None and step.sock.phase == Phase.DONE:
            dressed_at = step.tick
    return EpisodeResult(spec.condition, spec.seed, judge.result(), spec.participant_id, spec.background_group,
                         dressed_at)


def run_episode(world: DressingWorld, controller, condition: SceneCondition, seed: int,
                ticks: int = EPISODE_TICKS, image_width: int | None = None) -> JudgeResult:
    """One closed-loop episode of ``ticks`` control ticks, judged."""
    return run_spec(world, controller, EpisodeSpec(condition, seed), ticks, image_width).judge


def evaluate(controller_factory: Callable[[], object], conditions: list[SceneCondition], trials: int = 2,
             seed: int = 0, ticks: int = EPISODE_TICKS, progress: Callable[[int, int, EpisodeResult], None] | None = None,
             model=None, image_width: int = 64) -> EvaluationResult:
    """Run ``trials`` seeds per condition (seeds seed, seed+1, ...). Images are rendered at
    ``image_width`` only for controllers that need them. ``progress(done, total, episode)`` per episode."""
    if model is None:
        from console.robot.model import RobotModel

        model = RobotModel.load()
    controller = controller_factory()
    width = image_width if getattr(controller, "needs_images", True) else None
    world = DressingWorld(model, conditions[0] if conditions else SceneCondition(), seed)
    specs = specs_grid(conditions, trials, seed)
    out: list[EpisodeResult] = []
    for spec in specs:
        out.append(run_spec(world, controller, spec, ticks, width))
        if progress is not None:
            progress(len(out), len(specs), out[-1])
    return EvaluationResult(tuple(out))
