"""Step-by-step inference for the control loop: one call per 20 Hz tick, LSTM state carried.

Called from the control thread only. torch is imported when a runner is built, not when this module
is imported, so the console can name these types cheaply.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from console.policy.checkpoint import Checkpoint
from console.policy.data import prepare_images


@dataclass(frozen=True)
class PolicyObservation:
    """What the policy reads at one tick (camera resolution H x W; OBJECTS order sock, foot)."""

    masked_depth: np.ndarray  # (2, H, W) float32 in [0, 1], 0 (or NaN) outside the mask
    masks: np.ndarray  # (2, H, W) bool
    rgb: np.ndarray  # (H, W, 3) uint8
    q_arm: np.ndarray  # (14,) rad, ARM_JOINTS order
    tau_arm: np.ndarray  # (14,) Nm
    tactile: np.ndarray  # (2,) N, left and right thumb


@dataclass(frozen=True)
class PolicyOutput:
    """The next arm target and what the policy attends to, for the loop and the display."""

    q_arm_next: np.ndarray  # (14,) rad, denormalised, inside the training range
    # The k learned attention keypoints only: a mask's centre (PolicyConfig.mask_centroid) is an input, not attention.
    keypoints_now: np.ndarray  # (O, k, 3): x, y in [0, 1] image coordinates (x right, y down), z masked depth
    keypoints_next: np.ndarray  # (O, k, 3) predicted for the next tick; O = 2 (1 for no_sam_dam)
    tick: int  # steps since reset, 0-based
    latency_ms: float  # wall time of this step (preparation + network)


class PolicyFailure(Exception):
    """A policy could not give this tick's target (a worker process died, answered later than one tick
    or with the wrong shape): the autonomy mode holds and latches a fault with this message."""


class Policy(Protocol):
    """What the control loop runs: ``PolicyRunner``, or any controller with the same three members."""

    name: str  # shown in the console and logged with each trial

    def reset(self) -> None:
        """Forget the recurrent state: a new run starts."""

    def step(self, obs: PolicyObservation) -> PolicyOutput:
        """The next arm target for this tick's observation; ``PolicyFailure`` when there is none."""


@dataclass(frozen=True)
class RunnerConfig:
    """Online options. Warm-up: for tick < start the target is the measured angle (the state settles);
    from ``start`` to ``end`` the target is (1 - r) * prediction + r * measured with
    r = r0 - dr * (tick - start); afterwards the prediction alone. ``input_mix`` a: vector inputs are
    a * sensor + (1 - a) * previous prediction (1 = sensors only).
    """

    warmup: bool = True
    warmup_start: int = 6
    warmup_end: int = 14
    warmup_r0: float = 0.8
    warmup_dr: float = 0.08
    input_mix: float = 1.0
    # torch.set_num_threads for the process (None leaves it). One thread: a step is a few small convs,
    # and a second intra-op thread contending with the rest of the console made it 16x slower (measured).
    threads: int | None = 1


def traced_step(model):
    """``model.step`` without the image decoders as one TorchScript graph, the state passed explicitly.

    Why: eager PyTorch gives up the interpreter lock around each of the step's ~100 operators and must
    win it back from the console's other Python threads every time, up to a switch interval (5 ms) each:
    a 1.8 ms step took 6-19 ms in the running console (bench loop). The traced graph gives it up once.
    Shapes are fixed by the checkpoint (batch 1, ``image_size``), so a trace is exact; a test checks it
    against the eager step over many ticks for every variant. TorchScript is deprecated in the pinned
    torch (2.13) in favour of torch.compile / torch.export, neither of which runs a graph under one release
    of the lock on a CPU without a compiler toolchain; the warning is silenced here only.
    """
    import warnings

    import torch

    from console.policy.model import StepInput

    class OnlineStep(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.model = model

        def forward(self, images, angle, torque, tactile, clock, state):
            clock = clock if model.config.clock_ticks else None
            out = self.model.step(StepInput(images, angle, torque, tactile, clock), state, decode_images=False)
            return out.angle, out.torque, out.tactile, out.enc_pts, out.dec_pts, out.state

    c = model.config
    example = (torch.zeros(1, c.num_objects, c.image_channels, c.image_size, c.image_size),
               torch.zeros(1, c.joint_dim), torch.zeros(1, c.torque_dim), torch.zeros(1, c.tactile_dim),
               torch.zeros(1, 1), model.zero_state(1))
    with torch.inference_mode(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="torch.jit")
        traced = torch.jit.trace(OnlineStep().eval(), example, check_trace=False)
        for _ in range(3):  # TorchScript profiles and optimises its first two calls (65 and 27 ms, measured):
            traced(*example)  # here at load time, not in the run's first ticks (a 100 ms tick trips the loop)
    return traced


class PolicyRunner:
    """Wraps a checkpoint for online use: ``reset()`` at episode start, then ``step(obs)`` each tick."""

    def __init__(self, checkpoint: Checkpoint, config: RunnerConfig | None = None):
        import torch

        self._torch = torch
        if (config or RunnerConfig()).threads:
            torch.set_num_threads((config or RunnerConfig()).threads)
        self.checkpoint = checkpoint
        self.name = checkpoint.path.name if checkpoint.path else checkpoint.config.variant  # for logs and the UI
        self.config = config or RunnerConfig()
        self.model = checkpoint.build_model()
        self._step = traced_step(self.model)
        self._no_clock = torch.zeros(1, 1)  # made once, not on every tick
        self.norm = checkpoint.normalizer
        self.reset()

    def reset(self) -> None:
        """Zero LSTM state; the next step is tick 0."""
        self._state = self.model.zero_state(1)
        self._tick = 0
        self._prev: dict[str, np.ndarray] | None = None  # last prediction, normalised; its angle is the target sent

    def _clock(self):
        """This tick's clock input (1, 1); for a network without one, a zero its traced step ignores."""
        if not self.checkpoint.config.clock_ticks:
            return self._no_clock
        return self.model.clock(self._torch.tensor([self._tick]))

    def blend_ratio(self, tick: int) -> float:
        """Weight r of the measured angle in the commanded target at ``tick`` (0 = prediction only)."""
        c = self.config
        if not c.warmup or self.checkpoint.config.steps_toward_head or tick > c.warmup_end:
            return 0.0
        if tick < c.warmup_start:
            return 1.0
        return float(min(max(c.warmup_r0 - c.warmup_dr * (tick - c.warmup_start), 0.0), 1.0))

    def _from_head(self, head: np.ndarray, q_arm: np.ndarray) -> np.ndarray:
        """This tick's target (rad) from the angle head (normalised). The head's target ``angle_horizon``
        ticks ahead: the absolute prediction, the measured angle plus the predicted step (delta),
        that step pulled toward the absolute prediction by ``angle_anchor`` (hybrid), or the demos' mean
        target at the next tick plus the predicted residual (reference); the target moves
        1/horizon of the way there from the last target sent (the measured angle on the first tick).

        Why from the last target, not the measured angle: under the sock's pull the arm lags its target
        by several ticks' steps, as the demos' commands do (docs/policy.md "The horizon's lost lead").
        A step from the measured angle keeps only 1/horizon of that lead, so the arm stops where the
        pull balances it."""
        cfg = self.checkpoint.config
        j = cfg.joint_dim
        q = np.asarray(q_arm, np.float32)
        if cfg.angle_output == "absolute":
            ahead = self.norm.denormalize("angle", head)
        elif cfg.angle_output == "reference":
            ahead = self.norm.reference_at(self._tick + 1) + self.norm.denormalize("angle_residual", head)
        else:
            ahead = q + self.norm.denormalize("angle_delta", head[-j:])
            if cfg.angle_output == "hybrid":
                a = cfg.angle_anchor
                ahead = (1.0 - a) * ahead + a * self.norm.denormalize("angle", head[:j])
        base = q if self._prev is None else self.norm.denormalize("angle", self._prev["angle"])
        return base + (ahead - base) / cfg.angle_horizon

    def step(self, obs: PolicyObservation) -> PolicyOutput:
        t0 = time.perf_counter()
        torch = self._torch
        cfg = self.checkpoint.config
        images = prepare_images(cfg, obs.masked_depth[None], obs.masks[None], obs.rgb[None])
        raw = {"angle": obs.q_arm, "torque": obs.tau_arm, "tactile": obs.tactile}
        vec = {n: np.clip(self.norm.normalize(n, np.asarray(v, np.float32).reshape(-1)), 0.0, 1.0)
               for n, v in raw.items()}
        a = self.config.input_mix
        if self._prev is not None and a < 1.0:
            vec = {n: a * v + (1.0 - a) * self._prev[n] for n, v in vec.items()}
        with torch.inference_mode():
            angle, torque, tactile, enc_pts, dec_pts, self._state = self._step(
                torch.from_numpy(images), *(torch.from_numpy(vec[n][None]) for n in ("angle", "torque", "tactile")),
                self._clock(), self._state)
        pred = {n: np.clip(v[0].numpy(), 0.0, 1.0) for n, v in (("angle", angle), ("torque", torque),
                                                                 ("tactile", tactile))}
        if cfg.steps_toward_head:
            pred["angle"] = np.clip(self.norm.normalize("angle", self._from_head(pred["angle"], obs.q_arm)), 0.0, 1.0)
        self._prev = pred
        q_next = self.norm.denormalize("angle", pred["angle"])
        r = self.blend_ratio(self._tick)
        if r > 0:
            q_next = ((1.0 - r) * q_next + r * np.asarray(obs.q_arm, np.float32)).astype(np.float32)
        k = cfg.keypoints
        kp_now = enc_pts[0, :, :k].numpy().copy()
        kp_next = dec_pts[0, :, :k].numpy().copy()
        kp_next[..., :2] = np.clip(kp_next[..., :2], 0.0, 1.0)
        tick = self._tick
        self._tick += 1
        return PolicyOutput(q_next, kp_now, kp_next, tick, (time.perf_counter() - t0) * 1000.0)
