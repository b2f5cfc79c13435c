"""Turns loop ticks into episode files (demos and trials), crash-safe through the episode writer.

Called only from the control thread, and never blocks it: frames go to ``AsyncEpisodeWriter``'s
queue, and committing a finished file (waiting for the queue, fsync, rename) happens on a finisher
thread whose result the loop collects with ``poll``. A write error (disk full, read-only folder)
ends the recording with a message instead of raising into the loop.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

from console.data.episodes import AsyncEpisodeWriter
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError


@dataclass(frozen=True)
class RecordingResult:
    path: Path | None  # the committed file, None when discarded or failed
    frames: int
    error: str | None
    meta: EpisodeMeta | None = None


class Recorder:
    def __init__(self, data_root: Path, joint_names: list[str]):
        self.data_root = Path(data_root)
        self.joint_names = list(joint_names)
        self._writer: AsyncEpisodeWriter | None = None
        self._path: Path | None = None
        self.frames = 0
        self.auto_stop_ticks = 0
        self._done: list[RecordingResult] = []
        self._done_lock = threading.Lock()
        self._finishers: list[threading.Thread] = []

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
        stamp = time.strftime("%Y%m%d_%H%M%S")
        path = target / f"{meta.kind}_{stamp}.h5"
        n = 1
        while path.exists():
            n += 1
            path = target / f"{meta.kind}_{stamp}_{n}.h5"
        self._writer = AsyncEpisodeWriter(path, meta)
        self._path = path
        self.frames = 0
        self.auto_stop_ticks = auto_stop_ticks
        return path

    def append(self, frame: EpisodeFrame) -> RecordingResult | None:
        """Add a frame; return a result when the recording ended because of an error."""
        if self._writer is None:
            return None
        try:
            self._writer.append(frame)
        except (UserError, OSError) as err:
            writer, frames = self._writer, self.frames
            self._writer, self._path = None, None
            thread = threading.Thread(target=writer.abandon, name="abandon recording", daemon=True)
            thread.start()
            self._finishers.append(thread)
            return RecordingResult(None, frames, f"recording stopped: {err}")
        self.frames += 1
        return None

    @property
    def due(self) -> bool:
        """The auto-stop tick count is reached."""
        return self._writer is not None and bool(self.auto_stop_ticks) and self.frames >= self.auto_stop_ticks

    def stop(self, discard: bool = False, outcome: dict | None = None) -> Path | None:
        """End the recording; the file is committed in the background (see ``poll``)."""
        if self._writer is None:
            return None
        writer, path, frames = self._writer, self._path, self.frames
        self._writer, self._path = None, None
        if outcome is not None:
            writer.meta.outcome.update(outcome)

        def finish() -> None:
            if discard:
                writer.discard()
                result = RecordingResult(None, frames, None, writer.meta)
            else:
                try:
                    result = RecordingResult(writer.close(), frames, None, writer.meta)
                except (UserError, OSError) as err:
                    result = RecordingResult(None, frames, f"could not save {path.name}: {err}", writer.meta)
            with self._done_lock:
                self._done.append(result)

        thread = threading.Thread(target=finish, name=f"finish {path.name}", daemon=True)
        thread.start()
        self._finishers.append(thread)
        return path

    def poll(self) -> list[RecordingResult]:
        """Results of recordings that finished committing since the last poll."""
        with self._done_lock:
            done, self._done = self._done, []
        self._finishers = [t for t in self._finishers if t.is_alive()]
        return done

    def wait(self, timeout: float = 5.0) -> None:
        """Let pending commits finish (shutdown, tests)."""
        for thread in list(self._finishers):
            thread.join(timeout)
