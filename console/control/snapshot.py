"""What the control loop publishes each tick for the UI to render at its own pace (latest wins)."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from enum import Enum

import numpy as np

from console.control.outcome import RunEnd, Trip
from console.robot.state import Phase


class Mode(str, Enum):
    HOLD = "HOLD"
    TELEOP = "TELEOP"
    HOMING = "HOMING"
    AUTONOMOUS = "AUTONOMOUS"
    ESTOP = "E-STOP"


@dataclass(frozen=True)
class SafetyStatus:
    estop: bool
    fault: Trip | None  # the latched trip, None when clear
    last_trip: Trip | None  # the most recent trip, kept for display after a clear


@dataclass(frozen=True)
class RecordingStatus:
    active: bool
    ticks: int
    auto_stop_ticks: int
    path: str | None  # the episode being written (final name)
    last_saved: str | None
    error: str | None


@dataclass(frozen=True)
class AutonomyStatus:
    active: bool
    tick: int
    ticks: int
    checkpoint: str | None
    ended: RunEnd | None  # how the last run ended, None while none has
    keypoints_now: np.ndarray | None  # (O, k, 3) x, y in [0, 1] image coords, z masked depth
    keypoints_next: np.ndarray | None
    policy_ms: float


@dataclass(frozen=True)
class PerceptionView:
    """The camera frame the loop used this tick and what perception made of it."""

    frame_index: int
    rgb: np.ndarray | None  # (H, W, 3) uint8
    masks: np.ndarray | None  # (2, H, W) bool, OBJECTS order
    depth: np.ndarray | None  # (H, W) float32 in [0, 1]
    latency_ms: float
    error: str | None
    depth_m: np.ndarray | None = None  # (H, W) metric depth when the backend knows it (sim), else None
    rate_hz: float = 0.0  # frames perception finished per second (its own rate, not the loop's)
    age_ms: float | None = None  # how old the perceived frame is at this tick


@dataclass(frozen=True)
class Snapshot:
    tick: int
    t: float  # monotonic s at tick start
    mode: Mode
    q: np.ndarray  # (n,) rad measured
    q_target: np.ndarray  # (n,) rad sent this tick
    tau: np.ndarray  # (n,) Nm
    tactile: np.ndarray  # (2,) N
    thumb_tips: np.ndarray  # (2, 3) m world
    hand_targets: np.ndarray | None  # (2, 3) m, teleop targets when teleoperating
    phase: Phase | None  # sim truth, or operator marks on the real robot
    controller_id: int | None
    safety: SafetyStatus
    recording: RecordingStatus
    autonomy: AutonomyStatus
    perception: PerceptionView
    prompts: dict  # PromptSet.to_json()
    message: str | None  # the latest notable event, for the System log


@dataclass(frozen=True)
class TickRecord:
    """One line of the loop's own log; tests and the abort benchmark read it."""

    tick: int
    t_start: float
    t_command: float  # when the command (or hold) was sent
    mode: str
    held: bool
    event: str | None = None
    t_posted: float | None = None  # for stop events: when the intent was posted


class SnapshotBus:
    """Latest-wins hand-off from the control thread to any number of readers."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._latest: Snapshot | None = None

    def publish(self, snap: Snapshot) -> None:
        with self._cond:
            self._latest = snap
            self._cond.notify_all()

    def latest(self) -> Snapshot | None:
        return self._latest

    def wait_newer(self, tick: int, timeout: float) -> Snapshot | None:
        """Block until a snapshot with a tick > ``tick`` exists (or timeout); return the latest."""
        with self._cond:
            self._cond.wait_for(lambda: self._latest is not None and self._latest.tick > tick, timeout)
            return self._latest
