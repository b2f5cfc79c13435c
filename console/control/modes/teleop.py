"""TELEOP: jogs from buttons or a gamepad (with a deadman) and thumb-tip targets from the gizmos."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from console.control import intents as I
from console.control.modes.base import ControlMode, TickInput
from console.control.snapshot import Mode
from console.robot.state import THUMB_TIP_FRAMES
from console.robot.teleop import TeleopMapper


class Teleop(ControlMode):
    kind = Mode.TELEOP

    def __init__(self, mapper: TeleopMapper, dt: float, jog_timeout_s: float, clock: Callable[[], float]) -> None:
        super().__init__()
        self.mapper, self.dt, self.jog_timeout_s, self.clock = mapper, dt, jog_timeout_s, clock
        self._jog: I.Jog | None = None
        self._jog_expires = 0.0
        self.hand_targets: np.ndarray | None = None  # (2, 3) m world, thumb tips left/right

    def jog(self, intent: I.Jog) -> None:
        """Move by this jog each tick until it expires (a held button renews it: the deadman)."""
        self._jog, self._jog_expires = intent, self.clock() + self.jog_timeout_s
        self.hand_targets = None

    def set_hands(self, intent: I.SetHandTargets, q_last: np.ndarray) -> None:
        """Walk the thumb tips toward these targets (a side left None keeps its current target)."""
        targets = self.hand_targets if self.hand_targets is not None else self.mapper.model.thumb_tips(q_last).copy()
        if intent.left is not None:
            targets[0] = intent.left
        if intent.right is not None:
            targets[1] = intent.right
        self.hand_targets, self._jog = targets, None

    def target(self, tick: TickInput) -> np.ndarray:
        if self._jog is not None and self.clock() <= self._jog_expires:
            q_next, _ = self.mapper.targets(tick.q_last, self._jog.jog, self._jog.pattern)
            return q_next
        self._jog = None
        if self.hand_targets is not None:
            frames = dict(zip(THUMB_TIP_FRAMES, self.hand_targets, strict=True))
            return self.mapper.ik.solve(tick.q_last, frames, dt=self.dt).q
        return tick.q_last
