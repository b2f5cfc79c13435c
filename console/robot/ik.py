"""Dual-arm damped-least-squares IK on point targets (thumb-tip FSRs, palms) in the world frame.

Only the arm joints that carry a target frame move (a left-thumb target moves the left arm only).
Every iterate stays inside the joint position limits (clamped, with joints at a limit that the step
would push further taken out of the solve), and, when ``dt`` is given, inside the velocity box
``|q - q_seed| <= velocity_limit * dt`` so the result is a legal one-tick command. A small null-space
bias pulls the redundant DOF toward ``dressing_home`` so repeated teleop solves do not drift into
odd elbows. The AIREC wrist is not spherical (axis 7 is offset), hence a numerical solver.

Threads: a ``DualArmIK`` keeps no state between solves except per-thread pinocchio data (via the
model), so one instance may be shared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from console.errors import UserError
from console.robot.model import RobotModel
from console.robot.state import ARM_JOINTS


@dataclass(frozen=True)
class IKResult:
    """q: (n,) rad, the whole configuration (non-arm joints as in the seed). error_m: per target frame,
    the remaining distance (m) to its target. converged: every error below the solver's tolerance."""

    q: np.ndarray
    error_m: dict[str, float]
    iterations: int
    converged: bool

    @property
    def max_error_m(self) -> float:
        return max(self.error_m.values(), default=0.0)


class DualArmIK:
    """Damped least squares, ``dq = J^T (J J^T + damping^2 I)^-1 e``, with limit handling.

    damping: m (the DLS lambda); tol_m: convergence radius per frame; max_step_rad: the largest joint
    change per iteration (keeps the linearisation honest); null_gain: fraction of the way toward the
    home posture per iteration, projected into the task null space (0 disables it).
    """

    def __init__(self, model: RobotModel, damping: float = 0.01, tol_m: float = 1e-4,
                 max_step_rad: float = 0.25, max_error_step_m: float = 0.08, null_gain: float = 0.05,
                 home: np.ndarray | None = None) -> None:
        self.model = model
        self.damping = float(damping)
        self.tol_m = float(tol_m)
        self.max_step_rad = float(max_step_rad)
        self.max_error_step_m = float(max_error_step_m)
        self.null_gain = float(null_gain)
        self.home = model.pose("dressing_home") if home is None else np.asarray(home, float).copy()
        self._arm_set = {model.index(n) for n in ARM_JOINTS}
        self._frame_joints: dict[str, np.ndarray] = {}

    def joints_for(self, frame: str) -> np.ndarray:
        """Indices (in our q) of the arm joints that move ``frame``; UserError if none do."""
        idx = self._frame_joints.get(frame)
        if idx is None:
            m = self.model
            fid = m.frame_id(frame)
            support = m.model.supports[m.model.frames[fid].parentJoint]
            names = {m.model.names[j] for j in support}
            idx = np.array(sorted(m.index(n) for n in names if m.has_joint(n) and m.index(n) in self._arm_set),
                           dtype=int)
            if idx.size == 0:
                raise UserError(f"IK target frame {frame!r} is not moved by any arm joint")
            self._frame_joints[frame] = idx
        return idx

    def solve(self, q_seed: np.ndarray, targets: Mapping[str, np.ndarray], max_iters: int = 100,
              dt: float | None = None, data: pin.Data | None = None) -> IKResult:
        """Move the arms so each frame's origin reaches its world target (m), starting at ``q_seed``.

        dt: seconds; when given, no joint moves more than ``velocity_limit * dt`` from ``q_seed``.
        Returns the best iterate (the last one; the error is non-increasing in practice).
        """
        m = self.model
        q = np.array(m.check_q(q_seed), dtype=float)
        frames = list(targets)
        if not frames:
            return IKResult(q, {}, 0, True)
        tgt = np.stack([np.asarray(targets[f], dtype=float).reshape(3) for f in frames])
        fids = [m.frame_id(f) for f in frames]
        var = np.unique(np.concatenate([self.joints_for(f) for f in frames]))
        lo, hi = self._bounds(q, var, dt)
        x = np.clip(q[var], lo, hi)
        q[var] = x
        cols = m.pin_v_indices[var]
        d = m.workspace(data)
        lam2 = self.damping**2
        home = self.home[var]
        k = len(frames)
        err = np.zeros(k)
        best, stalled, it = np.inf, 0, 0
        for it in range(max_iters + 1):
            qp = m.to_pin_q(q)
            pin.computeJointJacobians(m.model, d, qp)
            e = np.empty(3 * k)
            J = np.empty((3 * k, var.size))
            for i, fid in enumerate(fids):
                pin.updateFramePlacement(m.model, d, fid)
                e[3 * i:3 * i + 3] = tgt[i] - d.oMf[fid].translation
                J[3 * i:3 * i + 3] = pin.getFrameJacobian(m.model, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[
                    :3, cols]
            err = np.linalg.norm(e.reshape(k, 3), axis=1)
            if err.max() < self.tol_m or it == max_iters:
                break
            # stop when the error no longer shrinks (target out of reach, or of this tick's velocity box)
            stalled = stalled + 1 if best - err.max() < 1e-3 * self.tol_m else 0
            best = min(best, err.max())
            if stalled >= 3:
                break
            scale = np.minimum(1.0, self.max_error_step_m / np.maximum(err, 1e-12))
            e = (e.reshape(k, 3) * scale[:, None]).ravel()
            dx = self._step(J, e, x, lo, hi, home, lam2)
            x = np.clip(x + dx, lo, hi)
            q[var] = x
        return IKResult(q, {f: float(v) for f, v in zip(frames, err, strict=True)}, it,
                        bool(err.max() < self.tol_m))

    def _bounds(self, q_seed: np.ndarray, var: np.ndarray, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        m = self.model
        lo, hi = m.lower[var].copy(), m.upper[var].copy()
        if dt is None:
            return lo, hi
        if dt <= 0:
            raise ValueError(f"dt must be positive, got {dt}")
        reach = m.velocity_limit[var] * dt
        vlo, vhi = q_seed[var] - reach, q_seed[var] + reach
        lo2, hi2 = np.maximum(lo, vlo), np.minimum(hi, vhi)
        bad = lo2 > hi2  # seed beyond a limit by more than one tick: head back toward it at full speed
        if bad.any():
            back = np.clip(np.clip(q_seed[var], lo, hi), vlo, vhi)
            lo2[bad] = hi2[bad] = back[bad]
        return lo2, hi2

    def _step(self, J, e, x, lo, hi, home, lam2) -> np.ndarray:
        """One limit-aware DLS step: joints pinned at a bound that the step pushes outward are frozen."""
        free = np.ones(x.size, dtype=bool)
        free &= hi - lo > 1e-12
        dx = np.zeros(x.size)
        for _ in range(4):
            Jf = J[:, free]
            A = Jf @ Jf.T + lam2 * np.eye(J.shape[0])
            dxf = Jf.T @ np.linalg.solve(A, e)
            if self.null_gain > 0.0:
                pinv = Jf.T @ np.linalg.inv(A)
                bias = self.null_gain * (home[free] - x[free])
                dxf += bias - pinv @ (Jf @ bias)
            dx[:] = 0.0
            dx[free] = dxf
            out = ((x <= lo + 1e-12) & (dx < 0.0)) | ((x >= hi - 1e-12) & (dx > 0.0))
            if not (out & free).any():
                break
            free &= ~out
            if not free.any():
                dx[:] = 0.0
                break
        big = np.abs(dx).max(initial=0.0)
        if big > self.max_step_rad:
            dx *= self.max_step_rad / big
        return dx
