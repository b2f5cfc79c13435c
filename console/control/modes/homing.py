"""HOMING: a ramped move to a named pose, at a fraction of the velocity rating."""

from __future__ import annotations

import numpy as np

from console.control import intents as I
from console.control.modes.base import ControlMode, TickInput
from console.control.snapshot import Mode
from console.robot.teleop import TeleopMapper


class Homing(ControlMode):
    kind = Mode.HOMING

    def __init__(self, mapper: TeleopMapper, goal: np.ndarray, pose_name: str, speed_fraction: float,
                 tolerance_rad: float, dt: float, then: I.StartAutonomous | None = None) -> None:
        super().__init__()
        self.mapper, self.goal, self.pose_name = mapper, np.asarray(goal, float), pose_name
        self.speed_fraction, self.tolerance_rad, self.dt = speed_fraction, tolerance_rad, dt
        self.then = then  # an autonomous start that waits for this move (re-posted when it arrives)

    def target(self, tick: TickInput) -> np.ndarray:
        q_next = self.mapper.move_toward(tick.q_last, self.goal, self.speed_fraction, self.dt)
        if np.max(np.abs(q_next - self.goal)) < self.tolerance_rad:
            self.finished = f"at {self.pose_name}"
            return self.goal.copy()
        return q_next
