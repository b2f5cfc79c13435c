"""A deadline-paced loop timer with named sections and overrun counts.

The control loop sleeps to absolute monotonic deadlines (no drift), measures each tick's compute
time per named section, and keeps a rolling window for median/p99/jitter. The clock is injectable
so tests can drive it without sleeping. Recording a tick costs a few appends; the statistics are
computed by whoever reads them (the UI, a benchmark), never on the control thread's time.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LoopStats:
    """Rolling statistics over the last ``window`` ticks. Times in ms, rate in Hz."""

    ticks: int
    rate_hz: float
    tick_median_ms: float
    tick_p99_ms: float
    period_jitter_ms: float  # std of the start-to-start period
    overruns: int  # ticks whose compute exceeded the period
    sections_median_ms: dict[str, float]
    sections_p99_ms: dict[str, float]


class LoopTimer:
    """Deadlines at ``t0 + k * period``; call ``start_tick``/``section``/``end_tick`` around each tick."""

    def __init__(self, rate_hz: float, window: int = 400, clock: Callable[[], float] = time.monotonic):
        self.period = 1.0 / rate_hz
        self.clock = clock
        self._starts: deque[float] = deque(maxlen=window)
        self._compute: deque[float] = deque(maxlen=window)
        self._sections: dict[str, deque[float]] = {}
        self._deadline: float | None = None
        self._tick_start = 0.0
        self._mark = 0.0
        self.ticks = 0
        self.overruns = 0
        self._lock = threading.Lock()  # the control thread appends, readers copy
        self._cached: tuple[float, LoopStats] | None = None

    def next_deadline(self) -> float:
        """The monotonic time the next tick should start at."""
        if self._deadline is None:
            self._deadline = self.clock()
        return self._deadline

    def start_tick(self) -> float:
        now = self.clock()
        self._tick_start = self._mark = now
        with self._lock:
            self._starts.append(now)
        deadline = self.next_deadline()
        # Advance by whole periods; if we fell more than a period behind, re-anchor rather than burst.
        self._deadline = deadline + self.period
        if now - self._deadline > self.period:
            self._deadline = now + self.period
        return now

    def section(self, name: str) -> None:
        """Close the section that started at the previous mark."""
        now = self.clock()
        with self._lock:
            self._sections.setdefault(name, deque(maxlen=self._compute.maxlen)).append(now - self._mark)
        self._mark = now

    def end_tick(self) -> float:
        """Return this tick's compute time in seconds."""
        compute = self.clock() - self._tick_start
        with self._lock:
            self._compute.append(compute)
        self.ticks += 1
        if compute > self.period:
            self.overruns += 1
        return compute

    def reset_window(self) -> None:
        """Forget the rolling window (not the schedule): measure from now on, e.g. after start-up."""
        with self._lock:
            self._starts.clear()
            self._compute.clear()
            self._sections.clear()
            self._cached = None
        self.overruns = 0

    def stats(self, max_age_s: float = 0.0) -> LoopStats:
        """Statistics of the window; any thread. ``max_age_s``: a result that recent may be reused."""
        now = time.monotonic()
        cached = self._cached
        if cached is not None and now - cached[0] <= max_age_s:
            return cached[1]
        with self._lock:  # plain copies only: the control thread waits for this lock at every section
            starts, compute = list(self._starts), list(self._compute)
            sections = {k: list(v) for k, v in self._sections.items() if v}
        stats = self._compute_stats(np.asarray(starts), np.asarray(compute) * 1e3,
                                    {k: np.asarray(v) for k, v in sections.items()})
        self._cached = (now, stats)
        return stats

    def _compute_stats(self, starts: np.ndarray, compute: np.ndarray, sections: dict[str, np.ndarray]) -> LoopStats:
        periods = np.diff(starts) if len(starts) > 1 else np.zeros(0)
        rate = float(1.0 / periods.mean()) if len(periods) else 0.0
        return LoopStats(
            ticks=self.ticks,
            rate_hz=rate,
            tick_median_ms=float(np.median(compute)) if len(compute) else 0.0,
            tick_p99_ms=float(np.percentile(compute, 99)) if len(compute) else 0.0,
            period_jitter_ms=float(periods.std() * 1e3) if len(periods) else 0.0,
            overruns=self.overruns,
            sections_median_ms={k: float(np.median(v) * 1e3) for k, v in sections.items()},
            sections_p99_ms={k: float(np.percentile(v, 99) * 1e3) for k, v in sections.items()},
        )
