"""``PerceptionWorker``: perception in its own thread, so a control tick never waits for a network.

The control thread ``offer``s each new camera frame (it never blocks: a frame still waiting is
replaced, latest wins) and reads ``latest()``: the newest finished ``PerceivedFrame``, with the time
its frame was captured so the loop can judge its age. A real-size SAM2 on a CPU takes seconds per
frame; meanwhile ticks, teleop and STOP go on at 20 Hz, and the measured ``rate_hz`` tells the loop
whether an autonomous run may start.

``inline=True`` runs the pipeline inside ``offer`` instead: deterministic, for tests that step the
loop by hand and for offline tools. The console always runs the thread.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from console.perception.pipeline import PerceptionPipeline, PerceptionResult
from console.robot.state import SceneTruth
from console.threads import lower_priority


@dataclass(frozen=True)
class PerceivedFrame:
    """One finished perception step and the frame it was made from."""

    result: PerceptionResult
    rgb: np.ndarray  # (H, W, 3) uint8, the frame the masks belong to
    frame_t: float  # monotonic s when the frame was captured (the tick's RobotState.t or the camera's)
    done_t: float  # monotonic s when perception finished it


@dataclass(frozen=True)
class _Offer:
    rgb: np.ndarray
    truth: SceneTruth | None
    t: float


class PerceptionWorker:
    """Owns one ``PerceptionPipeline``; only its thread (or ``offer`` when inline) calls ``step``."""

    def __init__(self, pipeline: PerceptionPipeline, inline: bool = False, rate_frames: int = 20,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.pipeline = pipeline
        self.inline = inline
        self.clock = clock
        self._lock = threading.Lock()
        self._new = threading.Condition(self._lock)
        self._pending: _Offer | None = None
        self._last_offered: np.ndarray | None = None  # same object again = same frame, not offered twice
        self._latest: PerceivedFrame | None = None
        self._done: deque[float] = deque(maxlen=rate_frames)  # finish times of the last frames, for the rate
        self._halt = False
        self._busy = False
        self._thread: threading.Thread | None = None
        self.last_error: str | None = None  # an unexpected exception in the perception thread

    # ---- lifecycle ------------------------------------------------------------------------------
    def start(self) -> None:
        if self.inline or self._thread is not None:
            return
        self._halt = False
        self._thread = threading.Thread(target=self._run, name="perception", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 30.0) -> bool:
        """Stop after the frame in progress (a native model must finish its call); True when joined."""
        with self._lock:
            self._halt = True
            self._pending = None
            self._new.notify_all()
        thread, self._thread = self._thread, None
        if thread is None:
            return True
        thread.join(timeout)
        return not thread.is_alive()

    # ---- control thread -------------------------------------------------------------------------
    def offer(self, rgb: np.ndarray, truth: SceneTruth | None, t: float) -> None:
        """Hand over a camera frame captured at ``t``; returns at once (inline: after perceiving it)."""
        if rgb is self._last_offered:
            return
        self._last_offered = rgb
        offer = _Offer(rgb, truth, t)
        if self.inline:
            self._perceive(offer)
            return
        with self._lock:
            self._pending = offer
            self._new.notify()

    def latest(self) -> PerceivedFrame | None:
        with self._lock:
            return self._latest

    def rate_hz(self, now: float | None = None) -> float:
        """Finished frames per second over the last ``rate_frames`` frames (0 until two have finished).

        The mean period of the recent frames, or the silence since the last one when that is longer:
        a stalled segmenter's rate falls at once instead of a window later."""
        now = self.clock() if now is None else now
        with self._lock:
            recent = list(self._done)
        if len(recent) < 2:
            return 0.0
        period = (recent[-1] - recent[0]) / (len(recent) - 1)
        return 1.0 / max(period, now - recent[-1], 1e-9)

    @property
    def busy(self) -> bool:
        """A frame is being perceived right now."""
        with self._lock:
            return self._busy

    # ---- the perception thread ------------------------------------------------------------------
    def _run(self) -> None:
        lower_priority(5)  # perception serves the tick at its own rate; the tick itself wins the cores
        while True:
            with self._lock:
                self._new.wait_for(lambda: self._pending is not None or self._halt)
                if self._halt:
                    return
                offer, self._pending = self._pending, None
                self._busy = True
            try:
                self._perceive(offer)
            except Exception as err:  # noqa: BLE001 - a bug must not end perception; the age rule holds a run
                self.last_error = f"{type(err).__name__}: {err}"
            finally:
                with self._lock:
                    self._busy = False

    def _perceive(self, offer: _Offer) -> None:
        result = self.pipeline.step(offer.rgb, offer.truth)  # never raises for backend errors
        done = self.clock()
        with self._lock:
            self._latest = PerceivedFrame(result, offer.rgb, offer.t, done)
            self._done.append(done)
