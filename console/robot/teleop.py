"""The paper's teleoperation mapping: hand xyz displacements per tick -> joint targets through IK.

The operator jogs the thumb tips (where the sock is held) in the world frame. With both hands,
``PARALLEL`` moves them by the same displacement (carry the sock), ``ALTERNATING`` moves them in
opposite directions (work the opening over the foot). One call is one control tick: the IK result
respects joint position limits and each joint's velocity limit over ``dt``.

Threads: called by the control thread only; holds no state between ticks.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from console.robot.ik import DualArmIK
from console.robot.model import RobotModel
from console.robot.state import THUMB_TIP_FRAMES

TICK_S = 0.05  # the 20 Hz control tick
HANDS = ("left", "right", "both")


class Pattern(str, Enum):
    PARALLEL = "parallel"
    ALTERNATING = "alternating"

    def toggled(self) -> Pattern:
        return Pattern.ALTERNATING if self is Pattern.PARALLEL else Pattern.PARALLEL


@dataclass(frozen=True)
class JogCommand:
    """One tick of jogging: ``hand`` is "left", "right" or "both"; ``displacement`` (3,) m in the world
    frame (x forward, y left, z up), for the left hand (the right follows the pattern when both move)."""

    hand: str
    displacement: np.ndarray

    def __post_init__(self) -> None:
        if self.hand not in HANDS:
            raise ValueError(f"hand must be one of {HANDS}, got {self.hand!r}")
        d = np.array(self.displacement, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise ValueError(f"displacement must be 3 finite numbers (m), got {self.displacement!r}")
        d.setflags(write=False)
        object.__setattr__(self, "displacement", d)


class TeleopMapper:
    """Turns jog commands into one-tick joint targets (IK on the thumb-tip FSR frames)."""

    def __init__(self, model: RobotModel, ik: DualArmIK | None = None, dt: float = TICK_S,
                 max_iters: int = 30) -> None:
        self.model = model
        self.ik = ik if ik is not None else DualArmIK(model)
        self.dt = float(dt)
        self.max_iters = int(max_iters)

    def thumb_targets(self, q: np.ndarray, jog: JogCommand, pattern: Pattern) -> np.ndarray:
        """(2, 3) world targets of the left and right thumb tips after this jog."""
        tips = self.model.thumb_tips(q)
        d = jog.displacement
        if jog.hand in ("left", "both"):
            tips[0] += d
        if jog.hand == "right":
            tips[1] += d
        elif jog.hand == "both":
            tips[1] += d if Pattern(pattern) is Pattern.PARALLEL else -d
        return tips

    def targets(self, q: np.ndarray, jog: JogCommand, pattern: Pattern) -> tuple[np.ndarray, np.ndarray]:
        """(q_target (n,) rad, thumb_targets (2, 3) m): the joint targets of one tick and the tips aimed at.

        Only the jogged hands' arms move; a target out of reach within the tick gets as close as the
        velocity limits allow, and the next tick continues from the measured q.
        """
        tgt = self.thumb_targets(q, jog, pattern)
        moving = {"left": (0,), "right": (1,), "both": (0, 1)}[jog.hand]
        result = self.ik.solve(q, {THUMB_TIP_FRAMES[i]: tgt[i] for i in moving}, max_iters=self.max_iters,
                               dt=self.dt)
        return result.q, tgt

    def move_toward(self, q: np.ndarray, q_goal: np.ndarray, max_fraction_of_velocity: float = 0.5,
                    dt: float | None = None) -> np.ndarray:
        """One velocity-limited ramp step toward a pose; see the module function ``move_toward``."""
        return move_toward(self.model, q, q_goal, max_fraction_of_velocity, self.dt if dt is None else dt)


def move_toward(model: RobotModel, q: np.ndarray, q_goal: np.ndarray, max_fraction_of_velocity: float = 0.5,
                dt: float = TICK_S) -> np.ndarray:
    """One ramp step (n,) from q toward q_goal along a straight joint-space line, all joints arriving
    together, none faster than ``max_fraction_of_velocity * velocity_limit`` (the Home button)."""
    q = model.check_q(q)
    delta = model.check_q(q_goal) - q
    cap = max_fraction_of_velocity * model.velocity_limit * dt
    big = np.abs(delta)
    with np.errstate(divide="ignore"):
        ratio = np.where(big > 0, cap / np.maximum(big, 1e-300), np.inf)
    s = min(1.0, float(ratio.min(initial=np.inf)))
    return np.clip(q + s * delta, model.lower, model.upper)
