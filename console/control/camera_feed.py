"""What the loop sees: each new camera frame handed to the perception worker, its latest result taken.

The frame is the robot's own (``RobotState.rgb``) or an external camera's. Handing over and taking
back never block (the worker is latest-wins). The worker gets the tick's frame when the tick is done
(``hand_over``): started mid-tick, its Python competed with the policy and the IK for the interpreter
lock and stretched the tick (bench loop). An inline worker perceives it at once, as the tick reads it.
Nobody looking (no browser), no recording and no run: the robot is told its camera is unused and
nothing is segmented, so an idle console costs little. Control thread only.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from console.perception.worker import PerceivedFrame, PerceptionWorker
from console.robot.interface import Robot
from console.robot.state import RobotState


class CameraFeed:
    def __init__(self, robot: Robot, perception: PerceptionWorker | None, camera=None, max_age_ms: float = 250.0,
                 watched: Callable[[], bool] | None = None) -> None:
        self.robot, self.perception = robot, perception
        self.camera = camera  # a console.perception.camera.Camera used instead of the robot's own image
        self.max_age_ms = max_age_ms  # an external camera's frame older than this is not used
        self.watched = watched  # whether anyone looks (a connected browser); None = always
        self.camera_rgb: np.ndarray | None = None  # the latest camera frame, (H, W, 3) uint8
        self.seen: PerceivedFrame | None = None  # the latest perception result taken
        self.seen_ok_t = -float("inf")  # capture time (monotonic s) of the latest frame perceived without error
        self._on: bool | None = None
        self._frame: tuple | None = None  # (rgb, truth, t) for the worker once the tick is done

    def update(self, state: RobotState, needed: bool) -> None:
        """Once per tick. ``needed``: a recording or a run uses the images whoever watches."""
        wanted = needed or self.watched is None or self.watched()
        if wanted != self._on:
            self._on = wanted
            self.robot.set_camera_active(wanted)
        if self.perception is None or not wanted:
            return
        rgb, truth, t = state.rgb, state.truth, state.t
        if self.camera is not None:  # a real camera next to the (sim) robot: no ground truth for it
            frame = self.camera.read_latest(max_age_ms=self.max_age_ms)
            rgb, truth, t = (frame.rgb, None, frame.t) if frame is not None else (None, None, t)
        if rgb is not None:
            self.camera_rgb = rgb
            self._frame = (rgb, truth, t)
            if self.perception.inline:
                self.hand_over()
        seen = self.perception.latest()
        if seen is not None and seen is not self.seen:
            self.seen = seen
            if seen.result.ok:
                self.seen_ok_t = seen.frame_t

    def hand_over(self) -> None:
        """Give the worker the tick's frame; the loop calls it when the tick is done."""
        if self._frame is not None:
            self.perception.offer(*self._frame)
            self._frame = None
