"""The recording the loop is writing: what kind it is, where it goes, what each frame holds.

Wraps the ``Recorder`` (which never blocks the tick) with what the loop knows: the demo or trial
context, the prompts in effect, the latest perception, the trips during the recording and the sim's
judge verdict at the end. Control thread only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from console.control.intents import DemoContext
from console.control.outcome import RunEnd, Trip
from console.control.recorder import Recorder, RecordingResult
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.perception.worker import PerceivedFrame
from console.robot.state import OBJECTS, RobotState, SceneTruth
from console.trials.study import TrialContext


class RecordingSession:
    def __init__(self, recorder: Recorder, joint_names: list[str], arm_indices: np.ndarray,
                 image_size: tuple[int, int]) -> None:
        self.recorder = recorder
        self.joint_names = list(joint_names)
        self.arm_indices = arm_indices
        self.image_size = image_size  # (H, W), for frames recorded before the camera's first image
        self.trip: Trip | None = None  # the first trip during the recording now being written
        self.last_saved: str | None = None
        self.error: str | None = None

    @property
    def active(self) -> bool:
        return self.recorder.active

    def start(self, context: DemoContext | TrialContext, source: str, prompts: dict, auto_stop_ticks: int) -> Path:
        """Open an episode: demos under ``demos/``, trials under ``trials/<participant>/``."""
        if isinstance(context, TrialContext):
            meta = EpisodeMeta(kind="trial", joint_names=self.joint_names, foot_length_cm=context.foot_length_cm,
                               background=context.background, source=source, prompts=prompts,
                               outcome={"trial": context.to_json()})
            folder = f"trials/{context.participant}"
        else:
            meta = EpisodeMeta(kind="demo", joint_names=self.joint_names, foot_angle_deg=context.foot_angle_deg,
                               motion_pattern=context.motion_pattern, operator=context.operator,
                               notes=context.notes, source=source, prompts=prompts)
            folder = "demos"
        path = self.recorder.start(meta, auto_stop_ticks, folder=folder)
        self.trip, self.error = None, None
        return path

    def note_trip(self, trip: Trip) -> None:
        if self.active and self.trip is None:
            self.trip = trip

    def record(self, state: RobotState, seen: PerceivedFrame | None, camera_rgb: np.ndarray | None,
               q_target: np.ndarray, mode: str, phase: int) -> list[RecordingResult]:
        """Write this tick when recording (auto-stopping when due); the recordings that finished since."""
        done = self.recorder.poll()
        if self.active:
            failed = self._append(state, seen, camera_rgb, q_target, mode, phase)
            if failed is not None:
                done.append(failed)
            elif self.recorder.due:
                self.finish(state.truth)
        return done

    def _append(self, state: RobotState, seen: PerceivedFrame | None, camera_rgb: np.ndarray | None,
                q_target: np.ndarray, mode: str, phase: int) -> RecordingResult | None:
        """One frame: the perceived frame with its masks, else the camera's latest frame."""
        idx = self.arm_indices
        rgb = seen.rgb if seen is not None else camera_rgb
        h, w = rgb.shape[:2] if rgb is not None else self.image_size
        rgb = rgb if rgb is not None else np.zeros((h, w, 3), np.uint8)
        p = seen.result if seen is not None else None
        masks = p.masks if p is not None and p.masks.shape[1:] == (h, w) else np.zeros((len(OBJECTS), h, w), bool)
        depth = p.depth if p is not None and p.depth.shape == (h, w) else np.zeros((h, w), np.float32)
        frame = EpisodeFrame(
            t=state.t, rgb=rgb, masks=masks, depth=depth,
            q=state.q[idx].astype(np.float32), tau=state.tau[idx].astype(np.float32),
            tactile=state.tactile.astype(np.float32), command=q_target[idx].astype(np.float32),
            q_all=state.q.astype(np.float32), phase=int(phase), mode=mode,
        )
        return self.recorder.append(frame)

    def finish(self, truth: SceneTruth | None, end: RunEnd | None = None, discard: bool = False) -> Path | None:
        """Stop and commit in the background, with the judge's verdict (sim) and how a run ended."""
        if not self.active:
            return None
        outcome: dict = {}
        if end is not None:
            outcome["ended"] = end.to_json()
        if truth is not None:
            outcome.update(insert_success=truth.insert_success, dress_success=truth.dress_success,
                           failure=truth.failure, phase=int(truth.phase))
        if self.trip is not None:
            outcome["safety_trip"] = self.trip.to_json()
        return self.recorder.stop(discard=discard, outcome=outcome)

    def collect(self, result: RecordingResult) -> str:
        """Note a finished recording; the one-line message for the console."""
        if result.error:
            self.error = result.error
            return result.error
        if result.path is not None:
            self.last_saved = str(result.path)
            return f"saved {result.path.name} ({result.frames} ticks)"
        return f"discarded ({result.frames} ticks)"

    def poll(self) -> list[RecordingResult]:
        return self.recorder.poll()
