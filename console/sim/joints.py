"""How the simulated joints follow their targets at the control rate.

Position-controlled joints move straight toward the target as fast as their velocity limit allows in
one tick; each arm's joint 7 is impedance-controlled on the real robot, so here it follows a
first-order lag toward its target plus the deflection the external torque causes (tau_ext / stiffness).
"""

from __future__ import annotations

import math

import numpy as np

DT = 0.05  # s, one control tick at 20 Hz
JOINT7_STIFFNESS = 40.0  # Nm/rad
JOINT7_TIME_CONSTANT = 0.08  # s


class JointServo:
    """Per-tick joint tracking for a RobotModel's q (model.joint_names order)."""

    def __init__(self, model, dt: float = DT) -> None:
        self.dt = float(dt)
        self.lower, self.upper = model.lower.copy(), model.upper.copy()
        self.vmax = model.velocity_limit.copy()
        self.j7 = np.array([model.index(f"{s}_arm/joint_7") for s in ("left", "right")], dtype=int)
        self.alpha7 = 1.0 - math.exp(-self.dt / JOINT7_TIME_CONSTANT)

    def clip_target(self, q_target: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(q_target, dtype=float), self.lower, self.upper)

    def step(self, q: np.ndarray, q_target: np.ndarray, tau_ext: np.ndarray | None = None) -> np.ndarray:
        """Next q (n,) after one tick toward the (clipped) target; ``tau_ext`` (n,) Nm deflects joint 7."""
        target = self.clip_target(q_target)
        desired = target.copy()
        ref7 = target[self.j7] + (0.0 if tau_ext is None else tau_ext[self.j7] / JOINT7_STIFFNESS)
        desired[self.j7] = q[self.j7] + self.alpha7 * (ref7 - q[self.j7])
        step = np.clip(desired - q, -self.vmax * self.dt, self.vmax * self.dt)
        return np.clip(q + step, self.lower, self.upper)
