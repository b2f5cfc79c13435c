"""``PerceptionPipeline``: segmenter + depth + masked depth, once per control tick, timed.

Threads: ``set_prompts``/``clear_prompts`` may be called from any thread (the UI); they only store the
new set under a lock, and the next ``step`` (control thread) hands it to the segmenter. ``step`` never
raises for a backend failure: the error becomes ``PerceptionResult.error`` with empty masks (or zero
depth), so the control loop can hold safely and the console can show the message.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from console.perception.depth import Depth
from console.perception.masked import masked_depth
from console.perception.prompts import PromptSet
from console.perception.segmenter import Masks, Segmenter, check_frame
from console.robot.state import OBJECTS, SceneTruth


@dataclass(frozen=True)
class PerceptionResult:
    """What perception made of one camera frame (rows in ``OBJECTS`` order)."""

    frame_index: int  # steps since the pipeline was built, from 0
    masks: np.ndarray  # (2, H, W) bool
    scores: np.ndarray  # (2,) float32 segmenter confidence in [0, 1]
    visible: np.ndarray  # (2,) bool
    depth: np.ndarray  # (H, W) float32 relative inverse depth in [0, 1], larger = nearer
    masked_depth: np.ndarray  # (2, H, W) float32, (M/255) * D, zero outside each mask
    prompted: bool  # the segmenter is tracking (prompts applied, or a backend that needs none)
    prompts: PromptSet | None  # the prompts in effect, None before any
    latency_ms: float  # whole step, wall clock
    segment_ms: float
    depth_ms: float
    error: str | None = None  # one line when a backend failed on this frame

    @property
    def ok(self) -> bool:
        return self.error is None


_CLEAR = object()  # pending marker: forget all prompts


class PerceptionPipeline:
    """Owns one segmenter and one depth backend; ``step`` is called by the control thread only."""

    def __init__(self, segmenter: Segmenter, depth: Depth, outside: str = "zero") -> None:
        self.segmenter = segmenter
        self.depth = depth
        self.outside = outside
        self._lock = threading.Lock()
        self._pending: PromptSet | object | None = None
        self._latest: PromptSet | None = None  # last set given by the UI (pending or applied)
        self._active: PromptSet | None = None  # applied to the segmenter (control thread only)
        self._index = 0

    # ---- any thread ---------------------------------------------------------------------------
    def set_prompts(self, prompts: PromptSet) -> None:
        """Use these prompts from the next ``step`` on (the whole set, not a delta)."""
        with self._lock:
            self._pending = prompts
            self._latest = prompts

    def clear_prompts(self) -> None:
        """Stop tracking at the next ``step``: masks go back to empty until the next prompt."""
        with self._lock:
            self._pending = _CLEAR
            self._latest = None

    @property
    def prompts(self) -> PromptSet | None:
        """The latest prompts given (for the UI, storing with an episode, and the start-run check)."""
        with self._lock:
            return self._latest

    # ---- control thread -----------------------------------------------------------------------
    def _segment(self, rgb: np.ndarray, size: tuple[int, int], truth: SceneTruth | None) -> Masks:
        with self._lock:
            pending, self._pending = self._pending, None
        seg = self.segmenter
        if pending is _CLEAR or (isinstance(pending, PromptSet) and pending.empty):
            seg.reset()
            self._active = None
        elif pending is not None:
            self._active = None  # if set_prompts fails, tracking stops rather than using stale prompts
            masks = seg.set_prompts(rgb, pending, truth)
            self._active = pending
            return masks
        if self._active is not None or not seg.needs_prompts:
            return seg.track(rgb, truth)
        return Masks.empty(*size)

    def step(self, rgb: np.ndarray, truth: SceneTruth | None = None) -> PerceptionResult:
        """Masks, depth and masked depth of one (H, W, 3) uint8 frame; never raises for backend errors."""
        t0 = time.perf_counter()
        index = self._index
        self._index += 1
        errors = []
        try:
            size = check_frame(rgb)
        except Exception as err:  # noqa: BLE001 - a bad frame must not take the loop down
            n = len(OBJECTS)
            return PerceptionResult(index, np.zeros((n, 0, 0), bool), np.zeros(n, np.float32),
                                    np.zeros(n, bool), np.zeros((0, 0), np.float32),
                                    np.zeros((n, 0, 0), np.float32), False, self.prompts,
                                    (time.perf_counter() - t0) * 1e3, 0.0, 0.0, f"camera: {err}")
        try:
            masks = self._segment(rgb, size, truth)
            segmented = True
        except Exception as err:  # noqa: BLE001 - reported in the result, the loop holds
            errors.append(f"{self.segmenter.name}: {err}")
            masks = Masks.empty(*size)
            segmented = False
        t1 = time.perf_counter()
        try:
            depth = self.depth.estimate(rgb, None if truth is None else truth.depth_m)
        except Exception as err:  # noqa: BLE001
            errors.append(f"depth {self.depth.name}: {err}")
            depth = np.zeros(size, np.float32)
        t2 = time.perf_counter()
        md = masked_depth(masks.masks, depth, self.outside).values
        prompted = segmented and (self._active is not None or not self.segmenter.needs_prompts)
        t3 = time.perf_counter()
        return PerceptionResult(
            frame_index=index, masks=masks.masks, scores=masks.scores, visible=masks.visible, depth=depth,
            masked_depth=md, prompted=prompted, prompts=self.prompts, latency_ms=(t3 - t0) * 1e3,
            segment_ms=(t1 - t0) * 1e3, depth_ms=(t2 - t1) * 1e3, error="; ".join(errors) or None)
