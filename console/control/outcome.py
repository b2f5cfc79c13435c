"""Typed outcomes: which safety rule tripped, and why an autonomous run ended.

The supervisor's verdicts, the loop's latched fault, the snapshot and the recorded episode all carry
these values; nothing downstream takes message strings apart. ``str()`` of each is the one line the
console shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class SafetyRule(str, Enum):
    """A rule whose trip holds the robot and latches a fault until the controller acknowledges it."""

    JOINT_POSITION_LIMIT = "joint_position_limit"
    """A target outside the URDF range (less the configured margin)."""
    VELOCITY_LIMIT = "velocity_limit"
    """A step faster than the joint's velocity rating allows in one tick."""
    TARGET_JUMP = "target_jump"
    """A target too far from the measured angle (the robot could not be following)."""
    TORQUE_LIMIT = "torque_limit"
    """A measured arm torque above its fraction of the rating."""
    TACTILE_LIMIT = "tactile_limit"
    """A thumb-tip force above the limit: the sock pulls on the foot too hard."""
    WORKSPACE = "workspace"
    """A thumb tip leaving the allowed box."""
    HAND_DISTANCE = "hand_distance"
    """The thumbs closer than the minimum distance."""
    LOOP_OVERRUN = "loop_overrun"
    """A tick that took several periods while the robot was moving."""
    STALE_PERCEPTION = "stale_perception"
    """No new mask for too long during an autonomous run."""
    PERCEPTION_ERROR = "perception_error"
    """A segmenter or depth backend failed during an autonomous run."""
    POLICY_FAILURE = "policy_failure"
    """The policy gave no target: its worker process died, answered late or with the wrong shape."""
    RECORDING_FAILED = "recording_failed"
    """The episode being written failed (disk full) while the robot was moving."""
    ROBOT_LINK = "robot_link"
    """A real robot's joint states or camera went stale, or its connection was lost (``RobotState.fault``)."""

    @property
    def is_force(self) -> bool:
        """A trip caused by force on the person (the study logs these as excessive force)."""
        return self in (SafetyRule.TACTILE_LIMIT, SafetyRule.TORQUE_LIMIT)


@dataclass(frozen=True)
class Trip:
    """One rule that fired, with the measured detail (units in the text)."""

    rule: SafetyRule
    detail: str

    def __str__(self) -> str:
        return f"{self.rule.value}: {self.detail}"

    def to_json(self) -> dict:
        """As stored in an episode's outcome; ``force`` tells the study log without knowing the rules."""
        return {"rule": self.rule.value, "detail": self.detail, "force": self.rule.is_force}

    @classmethod
    def from_json(cls, data: dict) -> Trip:
        return cls(SafetyRule(data["rule"]), str(data.get("detail", "")))


class EndReason(str, Enum):
    """Why an autonomous run ended."""

    COMPLETED = "completed"
    """It ran its ticks."""
    ABORTED = "aborted"
    """Someone pressed STOP (or the console stopped it, e.g. on shutdown)."""
    ESTOP = "e-stop"
    """Someone latched the E-STOP."""
    FAULT = "fault"
    """A safety rule tripped; ``RunEnd.trip`` says which."""


@dataclass(frozen=True)
class RunEnd:
    """How one autonomous run ended."""

    reason: EndReason
    detail: str = ""  # the stop's reason ("STOP pressed"), empty otherwise
    trip: Trip | None = None  # set exactly when reason is FAULT

    @property
    def interrupted(self) -> bool:
        """Not completed: the robot stopped part-way (the operator may want to retreat)."""
        return self.reason != EndReason.COMPLETED

    def __str__(self) -> str:
        if self.reason == EndReason.FAULT and self.trip is not None:
            return f"fault: {self.trip}"
        return f"{self.reason.value}: {self.detail}" if self.detail else self.reason.value

    def to_json(self) -> dict:
        """As stored in an episode's outcome (``outcome["ended"]``)."""
        out: dict = {"reason": self.reason.value, "detail": self.detail}
        if self.trip is not None:
            out["trip"] = self.trip.to_json()
        return out

    @classmethod
    def from_json(cls, data: dict) -> RunEnd:
        trip = data.get("trip")
        return cls(EndReason(data["reason"]), str(data.get("detail", "")),
                   Trip.from_json(trip) if trip else None)


class Tripped(Exception):  # noqa: N818 - it names the event, like StopIteration
    """Raised by a mode whose own safety rule fired (stale perception, a perception error)."""

    def __init__(self, trip: Trip) -> None:
        super().__init__(str(trip))
        self.trip = trip
