"""HOLD and E-STOP: send nothing new; the loop re-sends the last target so the robot does not creep."""

from __future__ import annotations

from console.control.modes.base import ControlMode, TickInput
from console.control.snapshot import Mode


class Hold(ControlMode):
    def __init__(self, kind: Mode = Mode.HOLD) -> None:
        super().__init__()
        self.kind = kind

    def target(self, tick: TickInput) -> None:
        return None
