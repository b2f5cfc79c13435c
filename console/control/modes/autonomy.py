"""AUTONOMOUS: the policy proposes the next arm angles from masked depth, torques and thumb forces.

Its own rules: a run holds when perception has produced no good frame for ``stale_s`` or a
perception backend failed on a new frame; every proposal is clipped to the velocity rating before
the supervisor sees it. The run object outlives the run, so the snapshot can show how it ended.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from console.control.modes.base import ControlMode, TickInput
from console.control.outcome import EndReason, RunEnd, SafetyRule, Trip, Tripped
from console.control.snapshot import Mode
from console.policy.runner import Policy, PolicyFailure, PolicyObservation


@dataclass(frozen=True)
class AutonomyLimits:
    arm_indices: np.ndarray  # the 14 arm joints the policy drives, in RobotModel.joint_names
    max_step: np.ndarray  # (n,) rad per tick, the velocity rating
    stale_s: float  # no good perception frame for this long -> trip


class Autonomy(ControlMode):
    kind = Mode.AUTONOMOUS

    def __init__(self, policy: Policy, ticks: int, limits: AutonomyLimits, started_t: float,
                 trial: dict | None = None) -> None:
        super().__init__()
        self.policy, self.ticks, self.limits, self.trial = policy, int(ticks), limits, trial
        self.tick = 0
        self.started_t = started_t
        self.ended: RunEnd | None = None
        self.keypoints_now: np.ndarray | None = None
        self.keypoints_next: np.ndarray | None = None
        self.policy_ms = 0.0
        self._last_frame_index = -1

    @property
    def active(self) -> bool:
        return self.ended is None

    def enter(self) -> None:
        self.policy.reset()

    def target(self, tick: TickInput) -> np.ndarray:
        seen = tick.seen
        if seen is not None and seen.result.frame_index != self._last_frame_index:
            self._last_frame_index = seen.result.frame_index
            if seen.result.error is not None and seen.frame_t >= self.started_t:
                raise Tripped(Trip(SafetyRule.PERCEPTION_ERROR, seen.result.error))
        age = tick.state.t - max(tick.seen_ok_t, self.started_t)
        if seen is None or age > self.limits.stale_s:
            raise Tripped(Trip(SafetyRule.STALE_PERCEPTION, f"no new mask for {age * 1e3:.0f} ms"))
        p, state, idx = seen.result, tick.state, self.limits.arm_indices
        obs = PolicyObservation(masked_depth=p.masked_depth, masks=p.masks, rgb=seen.rgb,
                                q_arm=state.q[idx], tau_arm=state.tau[idx], tactile=state.tactile)
        t0 = time.perf_counter()
        try:
            out = self.policy.step(obs)
        except PolicyFailure as err:
            raise Tripped(Trip(SafetyRule.POLICY_FAILURE, str(err))) from None
        self.policy_ms = (time.perf_counter() - t0) * 1e3
        self.keypoints_now, self.keypoints_next = out.keypoints_now, out.keypoints_next
        proposal = tick.q_last.copy()
        proposal[idx] = out.q_arm_next
        # The policy proposes; its step is clipped to the velocity rating before the supervisor checks it.
        step = np.clip(proposal - tick.q_last, -self.limits.max_step, self.limits.max_step)
        self.tick += 1
        if self.tick >= self.ticks:
            self.finished = "autonomous run completed"
        return tick.q_last + step

    def exit(self, end: RunEnd | None) -> None:
        self.ended = end or RunEnd(EndReason.COMPLETED)
