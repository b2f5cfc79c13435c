"""Turns loop ticks into episode files (demos and trials), crash-safe through EpisodeWriter.

Called only from the control thread. A write error (disk full, read-only folder) ends the
recording with a message instead of raising into the loop.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from console.data.episodes import EpisodeWriter
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError


@dataclass(frozen=True)
class RecordingResult:
    path: Path | None  # the committed file, None when discarded or failed
    frames: int
    error: str | None


class Recorder:
    def __init__(self, data_root: Path, joint_names: list[str]):
        self.data_root = Path(data_root)
        self.joint_names = list(joint_names)
        self._writer: EpisodeWriter | None = None
        self._path: Path | None = None
        self.frames = 0
        self.auto_stop_ticks = 0

    @property
    def active(self) -> bool:
        return self._writer is not None

    @property
    def path(self) -> Path | None:
        return self._path

    def start(self, meta: EpisodeMeta, auto_stop_ticks: int, folder: str = "demos") -> Path:
        """Open a new episode under ``data_root/folder``; raises UserError if it cannot be written."""
        if self._writer is not None:
            raise UserError("a recording is already running")
        target = self.data_root / folder
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(f"cannot create {target}: {err.strerror}") from None
        stamp = time.strftime("%Y%m%d_%H%M%S")
        path = target / f"{meta.kind}_{stamp}.h5"
        n = 1
        while path.exists():
            n += 1
            path = target / f"{meta.kind}_{stamp}_{n}.h5"
        self._writer = EpisodeWriter(path, meta)
        self._path = path
        self.frames = 0
        self.auto_stop_ticks = auto_stop_ticks
        return path

    def append(self, frame: EpisodeFrame) -> RecordingResult | None:
        """Add a frame; return a result when the recording ended (auto-stop or error)."""
        if self._writer is None:
            return None
        try:
            self._writer.append(frame)
        except (UserError, OSError) as err:
            return self._abandon(f"recording stopped: {err}")
        self.frames += 1
        if self.auto_stop_ticks and self.frames >= self.auto_stop_ticks:
            return self.stop()
        return None

    def stop(self, discard: bool = False, outcome: dict | None = None) -> RecordingResult:
        if self._writer is None:
            return RecordingResult(None, 0, "no recording is running")
        writer, path, frames = self._writer, self._path, self.frames
        self._writer, self._path = None, None
        if discard:
            writer.discard()
            return RecordingResult(None, frames, None)
        try:
            if outcome is not None:
                writer.meta.outcome.update(outcome)
            writer.close()
        except (UserError, OSError) as err:
            writer.discard()
            return RecordingResult(None, frames, f"could not save {path.name}: {err}")
        return RecordingResult(path, frames, None)

    def _abandon(self, message: str) -> RecordingResult:
        writer, frames = self._writer, self.frames
        self._writer, self._path = None, None
        try:
            writer.discard()
        except OSError:
            pass
        return RecordingResult(None, frames, message)
