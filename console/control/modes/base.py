"""What every mode implements, and what it sees each tick."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from console.control.outcome import RunEnd
from console.control.snapshot import Mode
from console.perception.worker import PerceivedFrame
from console.robot.state import RobotState


@dataclass(frozen=True)
class TickInput:
    """One tick's inputs to a mode (read-only)."""

    state: RobotState  # this tick's reading
    q_last: np.ndarray  # (n,) rad, the target sent last tick: where holding keeps the robot
    seen: PerceivedFrame | None  # the latest finished perception result, None before the first
    seen_ok_t: float  # monotonic s: capture time of the latest frame perceived without error
    now: float  # monotonic s (the loop's clock)


class ControlMode(ABC):
    """Base of the modes. ``kind`` is what the snapshot shows; ``finished`` is set by ``target``."""

    kind: Mode = Mode.HOLD

    def __init__(self) -> None:
        self.finished: str | None = None  # a one-line message once the mode's work is done

    def enter(self) -> None:  # noqa: B027 - optional hook
        """Called when the loop switches to this mode."""

    @abstractmethod
    def target(self, tick: TickInput) -> np.ndarray | None:
        """The joint target for this tick, or None to hold where the last target aimed."""

    def exit(self, end: RunEnd | None) -> None:  # noqa: B027 - optional hook
        """Called when the loop leaves this mode (``end`` says why when a stop or trip ended it)."""
