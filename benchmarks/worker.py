"""``bench worker``: what the process boundary costs a policy step.

Our shipped checkpoint in this process, then the same checkpoint behind the worker protocol (the
``console`` backend: a real worker process), on the same observations; with ``--policy lerobot:DIR``
also that LeRobot checkpoint through its worker (start time, step latency; chunked policies show a
slow step per chunk, hence the max and the count of steps over one 50 ms tick).
"""

from __future__ import annotations

import time

import numpy as np

STEPS = 200
TICK_MS = 50.0


def observations(n: int, h: int = 96, w: int = 128) -> list:
    from console.policy.runner import PolicyObservation

    rng = np.random.default_rng(0)
    return [PolicyObservation(rng.random((2, h, w), dtype=np.float32), rng.random((2, h, w)) > 0.5,
                              rng.integers(0, 255, (h, w, 3), dtype=np.uint8), rng.normal(0, 0.5, 14).astype(np.float32),
                              rng.normal(0, 2, 14).astype(np.float32), rng.random(2, dtype=np.float32) * 3)
            for _ in range(n)]


def step_ms(policy, obs: list) -> np.ndarray:
    policy.reset()
    out = []
    for o in obs:
        t0 = time.perf_counter()
        policy.step(o)
        out.append((time.perf_counter() - t0) * 1e3)
    return np.array(out)


def summary(prefix: str, ms: np.ndarray) -> dict:
    return {f"{prefix}_step_median_ms": round(float(np.median(ms)), 3),
            f"{prefix}_step_p99_ms": round(float(np.percentile(ms, 99)), 3),
            f"{prefix}_step_max_ms": round(float(ms.max()), 3),
            f"{prefix}_steps_over_tick": int((ms > TICK_MS).sum())}


def run(args=None) -> dict:
    from console.app import load_runner
    from console.baselines.client import worker_policy

    obs = observations(STEPS)
    result = summary("inprocess", step_ms(load_runner("shipped"), obs))
    t0 = time.monotonic()
    worker = worker_policy("console:shipped", step_timeout_s=60.0)
    result["console_worker_start_s"] = round(time.monotonic() - t0, 2)
    try:
        result |= summary("console_worker", step_ms(worker, obs))
    finally:
        worker.close()
    spec = getattr(args, "policy", None)
    if spec and spec.startswith("lerobot:"):
        t0 = time.monotonic()
        lerobot = worker_policy(spec, step_timeout_s=120.0)
        result["lerobot_worker_start_s"] = round(time.monotonic() - t0, 2)
        try:
            result |= summary("lerobot_worker", step_ms(lerobot, [o for o in obs[:60]]))
        finally:
            lerobot.close()
    result["steps"] = STEPS
    return result
