"""The one small interface every robot backend implements (sim, real, replay)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from console.robot.state import RobotState


class Robot(ABC):
    """A robot the control loop owns. Only the control thread calls these methods."""

    @abstractmethod
    def read(self) -> RobotState:
        """Latest state; must not block longer than a few ms."""

    @abstractmethod
    def command(self, q_target: np.ndarray) -> np.ndarray:
        """Send joint position targets (rad, RobotModel.joint_names order); return what was sent."""

    @abstractmethod
    def hold(self) -> None:
        """Stop where the robot is now: the target becomes the measured position."""

    def set_camera_active(self, active: bool) -> None:  # noqa: B027 - optional hook
        """Whether anyone uses the camera now; a backend may stop producing images nobody looks at."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the transport (sockets, threads)."""
