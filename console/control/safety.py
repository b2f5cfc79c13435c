"""The safety supervisor: every command the loop sends passes ``SafetySupervisor.check`` first.

A rule that fires is a *trip*: the loop holds on that very tick and latches the named reason as a
fault until the controller acknowledges it. The rules look at the command about to be sent (its
joint values and the thumb-tip positions it implies) and at what the robot measures (torques,
thumb forces). Limits come from the URDF, scaled by configurable factors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.control.outcome import SafetyRule, Trip
from console.robot.model import RobotModel


@dataclass(frozen=True)
class SafetyConfig:
    position_margin_rad: float = 0.0  # shrink the URDF range by this much on each side
    velocity_factor: float = 1.0  # fraction of the URDF velocity rating a command step may use
    max_target_jump_rad: float = 0.35  # a target this far from the measured angle is rejected (~20 deg)
    torque_fraction: float = 0.8  # of each joint's torque rating
    tactile_limit_n: float = 35.0  # thumb-tip force; the paper's policy peaks near 22 N
    workspace_min: tuple[float, float, float] = (0.05, -0.50, 0.30)  # thumb-tip box, world m
    workspace_max: tuple[float, float, float] = (1.00, 0.50, 1.20)
    min_hand_distance_m: float = 0.02  # thumb tip to thumb tip
    start_pose_tolerance_rad: float = 0.06  # arms must be this close to dressing_home to start autonomy
    stale_perception_ms: float = 250.0  # no new mask for this long during autonomy -> hold
    min_perception_hz: float = 15.0  # an autonomous run starts only when perception keeps up (policy: 20 Hz)
    overrun_ticks: float = 2.0  # a tick taking this many periods -> hold


@dataclass(frozen=True)
class Verdict:
    """Pass, or the trip that refuses this command."""

    trip: Trip | None = None

    @property
    def ok(self) -> bool:
        return self.trip is None


OK = Verdict()


def _trip(rule: SafetyRule, detail: str) -> Verdict:
    return Verdict(Trip(rule, detail))


class SafetySupervisor:
    """Stateless checks over a fixed model; the loop owns the latched fault."""

    def __init__(self, model: RobotModel, config: SafetyConfig, dt: float):
        self.model = model
        self.config = config
        self.dt = dt
        m = config.position_margin_rad
        self.lower = model.lower + m
        self.upper = model.upper - m
        self.max_step = model.velocity_limit * config.velocity_factor * dt
        self.max_torque = model.effort_limit * config.torque_fraction
        self.box_min = np.asarray(config.workspace_min)
        self.box_max = np.asarray(config.workspace_max)

    def check(
        self, q_measured: np.ndarray, q_previous_target: np.ndarray, q_target: np.ndarray,
        tau: np.ndarray, tactile: np.ndarray,
    ) -> Verdict:
        """All rules for one tick's command. Cheap: one FK of the thumb tips (~20 us)."""
        names = self.model.joint_names
        eps = 1e-6
        bad = np.flatnonzero((q_target < self.lower - eps) | (q_target > self.upper + eps))
        if bad.size:
            i = bad[0]
            return _trip(SafetyRule.JOINT_POSITION_LIMIT, f"{names[i]} target {np.degrees(q_target[i]):.1f} deg "
                                  f"outside [{np.degrees(self.lower[i]):.1f}, {np.degrees(self.upper[i]):.1f}]")
        step = np.abs(q_target - q_previous_target)
        bad = np.flatnonzero(step > self.max_step * 1.05 + eps)
        if bad.size:
            i = bad[0]
            return _trip(SafetyRule.VELOCITY_LIMIT, f"{names[i]} step {np.degrees(step[i]) / self.dt:.0f} deg/s "
                                  f"> {np.degrees(self.max_step[i]) / self.dt:.0f} deg/s")
        jump = np.abs(q_target - q_measured)
        bad = np.flatnonzero(jump > self.config.max_target_jump_rad)
        if bad.size:
            i = bad[0]
            return _trip(SafetyRule.TARGET_JUMP, f"{names[i]} target {np.degrees(jump[i]):.1f} deg from measured")
        arms = self.model.arm_indices  # the joints whose torque is sensed (the hands' is not)
        bad = arms[np.abs(tau[arms]) > self.max_torque[arms]]
        if bad.size:
            i = bad[0]
            return _trip(SafetyRule.TORQUE_LIMIT, f"{names[i]} {tau[i]:.1f} Nm > {self.max_torque[i]:.1f} Nm")
        if tactile.size and float(np.max(tactile)) > self.config.tactile_limit_n:
            side = ("left", "right")[int(np.argmax(tactile))]
            return _trip(SafetyRule.TACTILE_LIMIT, f"{side} thumb {float(np.max(tactile)):.1f} N "
                                  f"> {self.config.tactile_limit_n:.0f} N")
        tips = self.model.thumb_tips(q_target)
        for side, p in zip(("left", "right"), tips, strict=True):
            if np.any(p < self.box_min) or np.any(p > self.box_max):
                return _trip(SafetyRule.WORKSPACE, f"{side} thumb at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m "
                                      f"leaves the box")
        gap = float(np.linalg.norm(tips[0] - tips[1]))
        if gap < self.config.min_hand_distance_m:
            return _trip(SafetyRule.HAND_DISTANCE, f"thumbs {gap * 100:.1f} cm apart "
                                  f"< {self.config.min_hand_distance_m * 100:.1f} cm")
        return OK

    def start_pose_error(self, q: np.ndarray, home: np.ndarray) -> str | None:
        """Autonomy starts only from dressing_home (arms), so the policy sees what it was trained on.

        None when the arms are there, else which joint is how far off (a precondition, not a trip)."""
        idx = self.model.arm_indices
        err = np.abs(q[idx] - home[idx])
        i = int(np.argmax(err))
        if err[i] > self.config.start_pose_tolerance_rad:
            name = self.model.joint_names[idx[i]]
            return f"{name} is {np.degrees(err[i]):.1f} deg from dressing_home"
        return None
