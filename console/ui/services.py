"""``ConsoleServices``: exactly what the UI may use of the running console, typed.

The app (``console.app.ConsoleApp``) satisfies this protocol structurally; the UI names only the
protocol, so ``ui/`` never imports the app (the app imports the UI, not the reverse). Anything a panel
needs from the console that is not listed here is not the panel's to touch: robot, pipeline, recorder
and store are reached only through the loop's intents and snapshots and the study state.

The current policy is not a service: panels read ``ctx.loop.policy`` (what the loop runs now), never a
copy taken at start-up.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    import viser

    from console.config import ConsoleConfig
    from console.control.loop import ControlLoop
    from console.control.roles import Roles
    from console.control.snapshot import Snapshot
    from console.perception.depth import Depth
    from console.perception.prompts import PromptSet
    from console.perception.segmenter import Segmenter
    from console.policy.runner import PolicyRunner
    from console.robot.model import RobotModel
    from console.sim.robot import SceneView
    from console.trials.study import StudyContext


class ConsoleServices(Protocol):
    """What panels and the UI's render thread may read and call (see the module docstring)."""

    config: ConsoleConfig  # typed defaults + TOML overrides (teleop steps, safety limits, UI rates)
    model: RobotModel  # the robot's kinematic model (read-only)
    data_root: Path  # the data folder: demos/, trials/, models/, console.sqlite
    loop: ControlLoop  # post intents, read snapshots, the current ``loop.policy``
    roles: Roles  # who controls
    passcode: str | None  # when set, every browser must enter it
    study_observers: bool  # serve --study-observers: observers may read the report and participant details
    study: StudyContext  # the shared study state (participants, schedule, running trial)

    @property
    def has_scene(self) -> bool:
        """True on the simulated robot (the Scene tab and the foot/sock in the 3D view)."""
        ...

    def current_prompts(self) -> PromptSet:
        """The click prompts the segmenter uses now."""
        ...

    def set_prompts(self, client: viser.ClientHandle | None, client_id: int | None, prompts: PromptSet) -> bool:
        """Replace the prompts (posted to the loop as the client); False when the loop refused."""
        ...

    def recording_backends(self) -> tuple[Segmenter, Depth | None]:
        """New segmenter and depth backends (None: the recording's camera depth) for segmenting an
        imported recording (Record > Segment a recording); UserError when one cannot be built."""
        ...

    def facts(self) -> dict[str, str]:
        """Backends, models, versions and folders for the System panel."""
        ...

    def load_policy(self, name: str) -> PolicyRunner:
        """Load a checkpoint ('shipped' or a path) off the control thread; UserError when it cannot be.

        The runner has ``name`` (file name) and ``sha256`` (the file's content hash); post it with
        ``UsePolicy`` to make the loop run it."""
        ...

    def scene_view(self) -> SceneView | None:
        """The simulator's foot and sock for the 3D view (display only), or None."""
        ...

    def trial_banner(self) -> str | None:
        """Participant, condition and trial k of n for the status strip; None without a participant."""
        ...

    def keypoints_3d(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray] | None:
        """The policy's current and predicted keypoints lifted into the world frame (m), or None."""
        ...
