"""``dressing-console evaluate``: closed-loop success rates in the simulator.

``--policy expert`` runs the scripted expert; anything else is a checkpoint run the way the console
runs it: the sim camera -> perception (oracle masks by default, or the builtin segmenter seeded by
automatic clicks) -> sim depth -> masked depth -> policy -> velocity-limited arm targets. Wiring
lives here, above policy, perception and sim, which never import each other upward.

An evaluation is a list of episode specs (a grid of conditions, or a simulated cohort's trials) run by
one function, ``run_episode_spec``: in this process (``--workers 1``), in spawned worker processes
(``--workers N``, each building its controller once and running on one thread), or as Ray remote tasks
(``--ray ADDRESS``). Each spec resets the world from its own condition and seed, so the results are the
same whichever way they ran, and they are returned in spec order.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import socket
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from console.errors import UserError
from console.perception.depth import make_depth
from console.perception.evaluation import click_new_objects
from console.perception.oracle import oracle_masks
from console.perception.pipeline import PerceptionPipeline
from console.perception.segmenter import make_segmenter
from console.policy.runner import PolicyObservation
from console.robot.state import Phase, SceneTruth
from console.sim.judge import EPISODE_TICKS

DT = 0.05
WORKER_STEP_TIMEOUT_S = 120.0  # evaluation is not real time: a CPU ACT chunk takes about a second
RAY_HINT = "--ray needs Ray, the optional extra 'cluster': pip install -e '.[cluster]' in the project folder"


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

    def act(self, obs) -> np.ndarray:
        truth = SceneTruth(obs.object_ids, Phase.APPROACH, 0.0, None, False, False, obs.depth_m)
        if self.pipeline.segmenter.needs_prompts:  # each object clicked once it is in clear view
            prompts = click_new_objects(lambda: make_segmenter(self.segmenter), obs.rgb,
                                        oracle_masks(obs.object_ids), self.pipeline.prompts)
            if prompts is not None:
                self.pipeline.set_prompts(prompts)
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


# -- the one episode runner --------------------------------------------------------------------------
@dataclass(frozen=True)
class EvaluationSetup:
    """What every process needs to build the same controller (picklable, sent to workers and Ray).
    ``policy``: "expert", "shipped" or an absolute checkpoint path."""

    policy: str
    segmenter: str = "oracle"
    ticks: int = EPISODE_TICKS
    image_width: int = 128


class EpisodeRunner:
    """The robot model, one world and the controller of a setup, built once; runs specs one by one."""

    def __init__(self, setup: EvaluationSetup, model=None) -> None:
        from console.robot.model import RobotModel
        from console.sim.world import DressingWorld

        self.setup = setup
        self.model = model or RobotModel.load()
        self.controller = policy_factory(setup.policy, setup.segmenter, self.model)()
        self.width = setup.image_width if getattr(self.controller, "needs_images", True) else None
        self.world = DressingWorld(self.model)

    def run(self, spec):
        from console.sim.evaluate import run_spec

        return run_spec(self.world, self.controller, spec, self.setup.ticks, self.width)


_PROCESS_RUNNER: EpisodeRunner | None = None  # one per process: a worker builds its controller once


def run_episode_spec(setup: EvaluationSetup, spec):
    """Run one ``EpisodeSpec`` with this process's runner for ``setup`` (built on first use)."""
    global _PROCESS_RUNNER
    if _PROCESS_RUNNER is None or _PROCESS_RUNNER.setup != setup:
        _PROCESS_RUNNER = EpisodeRunner(setup)
    return _PROCESS_RUNNER.run(spec)


def _init_worker(setup: EvaluationSetup) -> None:
    """Pool initializer: one torch thread, and the controller built before the first episode."""
    import torch

    global _PROCESS_RUNNER
    torch.set_num_threads(1)
    _PROCESS_RUNNER = EpisodeRunner(setup)


@contextmanager
def _one_thread_children():
    """Spawned children read these when they import numpy/torch: one BLAS/OpenMP thread per worker."""
    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _bar(total: int, show: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="episode", file=sys.stderr, disable=not show, mininterval=0.5,
                dynamic_ncols=True, smoothing=0.1)


def run_specs(setup: EvaluationSetup, specs: Sequence, workers: int = 1, ray_address: str | None = None,
              show_progress: bool = True, runner: EpisodeRunner | None = None) -> list:
    """Every spec's ``EpisodeResult``, in spec order, with a progress bar (and ETA) on stderr."""
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if not specs:
        return []
    with _ray_session(ray_address, workers) as ray, _bar(len(specs), show_progress) as bar:
        dressed = 0

        def tick(result) -> None:
            nonlocal dressed
            dressed += bool(result.judge.dress_success)
            bar.set_postfix_str(f"dressed {dressed}", refresh=False)
            bar.update(1)

        if ray is not None:
            return _run_on_ray(ray, setup, specs, tick)
        if workers == 1:
            runner = runner or EpisodeRunner(setup)
            out = []
            for spec in specs:
                out.append(runner.run(spec))
                tick(out[-1])
            return out
        ctx = multiprocessing.get_context("spawn")  # fork after torch/BLAS threads exist is unsafe
        with _one_thread_children(), ctx.Pool(min(workers, len(specs)), _init_worker, (setup,)) as pool:
            out = []
            for result in pool.imap(_RunWith(setup), specs, chunksize=1):
                out.append(result)
                tick(result)
            return out


class _RunWith:
    """``run_episode_spec`` bound to a setup, picklable for the pool."""

    def __init__(self, setup: EvaluationSetup) -> None:
        self.setup = setup

    def __call__(self, spec):
        return run_episode_spec(self.setup, spec)


@contextmanager
def _ray_session(address: str | None, workers: int):
    """The ``ray`` module, connected (``local`` starts an instance of ``workers`` CPUs here, shut down
    after), or None without ``--ray``; an instance the caller already started is used as it is."""
    if address is None:
        yield None
        return
    try:
        import ray
    except ImportError:
        raise UserError(RAY_HINT) from None
    started = not ray.is_initialized()
    if started:
        if address != "local":
            _check_reachable(address)
        try:
            if address == "local":
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as err:
            raise UserError(f"--ray {address}: cannot connect: {str(err).splitlines()[0]}") from None
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def _check_reachable(address: str) -> None:
    """A HOST:PORT (or ray://HOST:PORT) that nothing answers on is one line, not Ray's minutes of retries."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" and the like: Ray finds the cluster itself
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as err:
        raise UserError(f"--ray {address}: nothing answers at {host}:{port} ({err.strerror or err})") from None


def _run_on_ray(ray, setup: EvaluationSetup, specs: Sequence, tick: Callable[[object], None]) -> list:
    """The same runner as Ray remote tasks, one CPU each (Ray's scheduler, none of our own)."""
    task = ray.remote(num_cpus=1)(run_episode_spec)
    refs = [task.remote(setup, spec) for spec in specs]
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            tick(_ray_get(ray, ref))
    return [_ray_get(ray, ref) for ref in refs]


def _ray_get(ray, ref):
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as err:
        if isinstance(err.cause, UserError):
            raise UserError(str(err.cause)) from None
        raise


# -- the command -------------------------------------------------------------------------------------
def record_of(result):
    """The trials layer's plain record of a sim ``EpisodeResult``."""
    from console.trials.evaluation import EpisodeRecord, group_of

    c, j = result.condition, result.judge
    return EpisodeRecord(float(c.foot_length_cm), float(c.foot_angle_deg), c.background,
                         result.background_group or group_of(c.background), int(result.seed),
                         bool(j.dress_success), bool(j.insert_success), j.failure, result.ticks_to_dress,
                         tuple(float(v) for v in j.max_tactile_n), result.participant_id)


def episode_specs(args) -> list:
    """The cohort's trials (``--cohort``) or every condition of the grid times ``--trials`` seeds."""
    from console.sim.evaluate import EpisodeSpec, conditions_grid, specs_grid

    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials must be at least 1, got {args.trials}")
    grid = {"--foot-lengths": args.foot_lengths, "--angles": args.angles, "--backgrounds": args.backgrounds}
    if args.cohort:
        from console.sim.cohort import make_cohort

        given = [flag for flag, value in grid.items() if value is not None]
        if given:
            raise UserError(f"--cohort sets each trial's foot, angle and background: leave out {', '.join(given)}")

        cohort = make_cohort(args.cohort)
        trials = cohort.trials(per_background=args.trials or 5, seed=args.seed)
        return [EpisodeSpec(t.condition, t.seed, t.participant_id, t.background_group) for t in trials]
    conditions = conditions_grid(args.foot_lengths or [19.0], args.angles or [30.0, 40.0, 50.0],
                                 args.backgrounds or ["known"])
    if not conditions:
        raise UserError("no conditions: give at least one foot length, angle and background")
    return specs_grid(conditions, args.trials or 2, args.seed)


def _setup_of(args) -> EvaluationSetup:
    if args.ticks < 1:
        raise UserError(f"--ticks must be at least 1, got {args.ticks}")
    policy = args.policy
    if Path(policy).is_file():
        policy = str(Path(policy).resolve())  # workers (and Ray) may start in another folder
    return EvaluationSetup(policy, args.segmenter, args.ticks)


def run_cli(args) -> int:
    from console.trials.evaluation import summarize
    from console.trials.evaluation_tables import check_out_dir, write_tables

    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if args.out:
        check_out_dir(Path(args.out))
    specs = episode_specs(args)
    setup = _setup_of(args)
    workers = min(workers, len(specs))
    runner = EpisodeRunner(setup) if workers == 1 and args.ray is None else None  # bad checkpoints fail here
    if runner is None and setup.policy != "expert":
        from console.app import load_runner

        checked = load_runner(setup.policy)  # one-line error before any worker starts
        if hasattr(checked, "close"):
            checked.close()  # a policy worker process (lerobot:DIR): each episode worker starts its own
    start = time.monotonic()
    results = run_specs(setup, specs, workers, args.ray, runner=runner)
    out = {"policy": args.policy, "segmenter": args.segmenter if args.policy != "expert" else None,
           "cohort": args.cohort, "seed": args.seed, "ticks": args.ticks, "workers": workers,
           "ray": args.ray} | summarize([record_of(r) for r in results])
    out["seconds"] = round(time.monotonic() - start, 1)
    if args.out:
        files = write_tables(out, Path(args.out))
        print(f"evaluate: wrote {len(files)} files to {args.out}", file=sys.stderr)
    if args.json:
        print(json.dumps(out), flush=True)
    else:
        print(f"{args.policy}: dress {out['dress_success_rate']:.0%} {out['dress_ci95']}, insert "
              f"{out['insert_success_rate']:.0%} over {out['trials']} trials; failures {out['failure_modes']}")
        for row in out["by_condition"]:
            print(f"  {row}")
    return 0
