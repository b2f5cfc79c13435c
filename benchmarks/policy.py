"""Policy speed and memory: online step latency, one training window, a training run's peak memory.

``run(args) -> dict`` (flat ``<what>_<unit>`` keys). Step latency is measured on one thread (the
control loop's core) with synthetic observations at the sim camera's 128 x 96: ``step_*`` for the
paper's network at 64 px (the latency goal), ``step_*_default`` for the default preset (what ships).
The training run is a child process on synthetic data shaped like the paper's (12 episodes x 210
steps), so ``ru_maxrss`` of the child is that run's peak resident memory.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np

CAMERA_HW = (96, 128)


def _observations(n: int, seed: int = 0):
    from console.policy.data import masked_depth, synthetic_episodes
    from console.policy.runner import PolicyObservation

    ep = synthetic_episodes(1, n, *CAMERA_HW, seed=seed)[0]
    md = masked_depth(ep["masks"], ep["depth"])
    return [PolicyObservation(md[t], ep["masks"][t], ep["rgb"][t], ep["q"][t], ep["tau"][t], ep["tactile"][t])
            for t in range(n)]


def _random_checkpoint(cfg):
    from console.policy.checkpoint import Checkpoint
    from console.policy.data import Normalizer
    from console.policy.model import PolicyModel

    lo = {"angle": np.full(14, -2.0), "torque": np.full(14, -20.0), "tactile": np.zeros(2)}
    norm = Normalizer.fit({k: np.stack([v, -v + 1.0]) for k, v in lo.items()})
    return Checkpoint(cfg, norm, PolicyModel(cfg).state_dict())


def step_latency(cfg, steps: int = 300) -> dict:
    """Median and p99 of PolicyRunner.step (image preparation included) after 20 steps, and the slowest
    of those first 20 (a run's first ticks: TorchScript's first calls must happen at load time)."""
    from console.policy.runner import PolicyRunner, RunnerConfig

    runner = PolicyRunner(_random_checkpoint(cfg), RunnerConfig(threads=1))
    obs = _observations(steps + 20)
    times = [runner.step(o).latency_ms for o in obs]
    t = np.asarray(times[20:])
    return {"median": float(np.median(t)), "p99": float(np.percentile(t, 99)), "first_max": float(max(times[:20]))}


def train_window_ms(cfg, tc, repeats: int = 3) -> float:
    """Median wall time of one truncated-BPTT window (forward + backward + Adam step) at the recipe's
    batch and window size, with the recipe's thread count."""
    import torch

    from console.policy.model import PolicyModel
    from console.policy.train import window_loss

    torch.set_num_threads(tc.threads)
    model = PolicyModel(cfg)
    opt = torch.optim.Adam(model.parameters(), lr=tc.lr, eps=tc.eps)
    b, w, s = tc.batch_size, tc.window or 209, cfg.image_size
    data = {"images": torch.rand(b, w + 1, cfg.num_objects, cfg.image_channels, s, s),
            "angle": torch.rand(b, w + 1, cfg.joint_dim), "torque": torch.rand(b, w + 1, cfg.torque_dim),
            "tactile": torch.rand(b, w + 1, cfg.tactile_dim)}
    times = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        loss, _, _ = window_loss(model, data, data, 0, w, None, tc.weights, 1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append((time.perf_counter() - t0) * 1000.0)
    return float(np.median(times[1:]))


def _train_child(preset: str, epochs: int) -> None:
    """Child process: train ``epochs`` of a preset on synthetic 12 x 210 data; print timing as JSON."""
    import tempfile

    from console.policy.data import PolicyDataset, synthetic_episodes
    from console.policy.train import preset_configs, train

    cfg, tc = preset_configs(preset)
    eps = synthetic_episodes(12, 210, *CAMERA_HW, seed=0)
    conds = [{"foot_angle_deg": 30.0 + 10 * (i % 3)} for i in range(12)]
    ds = PolicyDataset.from_sequences(cfg, eps, [f"synthetic_{i:02d}" for i in range(12)], conds)
    del eps
    with tempfile.TemporaryDirectory() as tmp:
        res = train(cfg, ds, f"{tmp}/p.pt", replace(tc, epochs=epochs), progress=False)
    print(json.dumps({"epoch_s": res.wall_s / epochs, "total_epochs": tc.epochs}))


def train_run(preset: str, epochs: int, timeout_s: float) -> dict:
    """Peak RSS (MB) and seconds per epoch of a child training run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run([sys.executable, "-m", "benchmarks.policy", "--train-child", preset, str(epochs)],
                          capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode != 0:
        raise RuntimeError(f"training child failed: {proc.stderr.strip().splitlines()[-1:]}")
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # ru_maxrss of children is the largest child so far; this is the first and only training child
    return {"peak_rss_mb": max(peak, before) / 1024.0, **out}


def run(args=None) -> dict:
    from console.policy.model import PolicyModel, count_parameters
    from console.policy.train import PRESETS

    paper_cfg, paper_tc = PRESETS["paper"]
    default_cfg, default_tc = PRESETS["default"]
    result: dict = {}
    paper = step_latency(paper_cfg)
    default = step_latency(default_cfg)
    result.update(step_p99_ms=paper["p99"], step_median_ms=paper["median"],
                  step_p99_ms_default=default["p99"], step_median_ms_default=default["median"],
                  first_steps_max_ms=paper["first_max"], first_steps_max_ms_default=default["first_max"])
    result["train_step_ms"] = train_window_ms(default_cfg, default_tc)
    result["train_step_ms_paper"] = train_window_ms(paper_cfg, replace(paper_tc, window=30), repeats=1)
    run_ = train_run("default", epochs=1, timeout_s=1800)
    result.update(train_peak_rss_mb=run_["peak_rss_mb"], train_epoch_s=run_["epoch_s"],
                  train_estimate_min=run_["epoch_s"] * default_tc.epochs / 60.0)
    result.update(params_paper=count_parameters(PolicyModel(paper_cfg)),
                  params_default=count_parameters(PolicyModel(default_cfg)),
                  train_window_steps=default_tc.window, train_batch=default_tc.batch_size,
                  train_threads=default_tc.threads, image_px_default=default_cfg.image_size)
    return result


def main(argv: list[str]) -> int:
    if argv[:1] == ["--train-child"]:
        _train_child(argv[1], int(argv[2]))
        return 0
    print(json.dumps(run()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
