"""What the UI (or any other client) may ask the control loop to do.

UI callbacks build one of these and ``ControlLoop.post`` it; the control thread applies it on its
next tick (stop-type intents at once). ``client_id`` names who asked: actuation intents from anyone
but the controller are rejected before they reach the queue. Units: metres, radians, pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from console.perception.prompts import PromptSet
from console.policy.runner import Policy
from console.robot.teleop import JogCommand, Pattern
from console.trials.study import TrialContext


@dataclass(frozen=True)
class Posted:
    """The answer to ``post``: accepted or why not (shown to the client that asked)."""

    ok: bool
    reason: str | None = None


@dataclass(frozen=True)
class Jog:
    """Move a hand by ``jog.displacement`` this tick. A held button re-sends it; it expires on its own."""

    client_id: int | None
    jog: JogCommand
    pattern: Pattern


@dataclass(frozen=True)
class SetHandTargets:
    """Thumb-tip targets from the gizmos (world frame, m); the loop walks toward them under limits."""

    client_id: int | None
    left: np.ndarray | None = None  # (3,)
    right: np.ndarray | None = None  # (3,)


@dataclass(frozen=True)
class GoHome:
    """Ramp to ``dressing_home`` (or another named pose)."""

    client_id: int | None
    pose: str = "dressing_home"


@dataclass(frozen=True)
class Stop:
    """Hold now. Accepted from any client: stopping is never an actuation risk."""

    client_id: int | None
    reason: str = "operator stop"


@dataclass(frozen=True)
class EStop:
    """Hold and latch until the controller clears it. Accepted from any client."""

    client_id: int | None


@dataclass(frozen=True)
class ClearEStop:
    client_id: int | None


@dataclass(frozen=True)
class ClearFault:
    """Acknowledge the last safety trip so new motion may start."""

    client_id: int | None


@dataclass(frozen=True)
class SetPrompts:
    """New click prompts for the segmenter, applied to the next camera frame."""

    client_id: int | None
    prompts: PromptSet


@dataclass(frozen=True)
class DemoContext:
    """What the operator says about a demonstration (stored with its episode)."""

    foot_angle_deg: float | None = None
    motion_pattern: str = "parallel"
    operator: str = ""
    notes: str = ""


@dataclass(frozen=True)
class StartRecording:
    """Record a demo, or a teleoperated study trial when ``context`` is a ``TrialContext``."""

    client_id: int | None
    context: DemoContext | TrialContext = field(default_factory=DemoContext)
    auto_stop_ticks: int = 210  # 0: until stopped


@dataclass(frozen=True)
class StopRecording:
    """Finish and keep the episode (``discard`` throws it away instead)."""

    client_id: int | None
    discard: bool = False


@dataclass(frozen=True)
class StartAutonomous:
    """Run the loaded policy for ``ticks`` ticks (the paper's 300)."""

    client_id: int | None
    ticks: int = 300
    trial: TrialContext | None = None  # a study trial: recorded with it and logged


@dataclass(frozen=True)
class Retreat:
    """After an abort: ramp back to dressing_home."""

    client_id: int | None


@dataclass(frozen=True)
class UsePolicy:
    """Swap the policy the next autonomous run uses (loaded by the app, off the control thread)."""

    client_id: int | None
    runner: Policy | None  # a console.policy.runner.PolicyRunner, or None to unload


@dataclass(frozen=True)
class ResetScene:
    """Simulator only: a new scene condition (or the same one again) with a fresh sock in the hands.

    The sim puts the robot back at dressing_home, so it is accepted only while the robot holds."""

    client_id: int | None
    condition: object | None = None  # a console.sim.scene.SceneCondition, None = same condition


@dataclass(frozen=True)
class MarkPhase:
    """The operator marks the dressing phase live on the real robot (sim phases come from the sim)."""

    client_id: int | None
    phase: int


Intent = (
    Jog
    | SetHandTargets
    | GoHome
    | Stop
    | EStop
    | ClearEStop
    | ClearFault
    | SetPrompts
    | StartRecording
    | StopRecording
    | StartAutonomous
    | Retreat
    | UsePolicy
    | ResetScene
    | MarkPhase
)

MOTION = (Jog, SetHandTargets, GoHome, Retreat, StartAutonomous)
"""Intents that make the robot move; a stop cancels those still queued from before it."""

IMMEDIATE = (Stop, EStop)
"""Handled the moment they are posted (not at the next tick): abort latency stays far below a tick."""

ANYONE = (Stop, EStop)
"""Intents accepted from observers too."""
