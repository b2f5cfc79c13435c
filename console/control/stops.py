"""Stops and e-stops: posted from any thread, served by the control thread the moment they arrive.

A stop never waits for the next tick. ``StopInbox.sleep_until`` is how the control thread waits for
its deadline: it wakes on every posted stop and serves it at once, then goes back to sleep. A tick in
progress asks ``pending()`` before it commands, and holds instead of moving.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from console.control import intents as I

StopIntent = I.Stop | I.EStop


class StopInbox:
    def __init__(self):
        self._lock = threading.Lock()
        self._items: list[tuple[float, StopIntent]] = []
        self._wake = threading.Event()
        self.last_t = -float("inf")  # when the latest served stop was posted: motion queued before it is dropped

    def put(self, t_posted: float, intent: StopIntent) -> None:
        with self._lock:
            self._items.append((t_posted, intent))
        self._wake.set()

    def pending(self) -> bool:
        with self._lock:
            return bool(self._items)

    def take(self) -> list[tuple[float, StopIntent]]:
        """Every stop posted since the last call, oldest first."""
        with self._lock:
            items, self._items = self._items, []
        for t_posted, _ in items:
            self.last_t = max(self.last_t, t_posted)
        return items

    def wake(self) -> None:
        """End a ``sleep_until`` early (shutting down)."""
        self._wake.set()

    def sleep_until(self, deadline: float, clock: Callable[[], float], serve: Callable[[], None],
                    halt: threading.Event) -> None:
        """Sleep until ``deadline`` (or ``halt``), calling ``serve()`` whenever a stop arrives meanwhile."""
        while not halt.is_set():
            remaining = deadline - clock()
            if remaining <= 0:
                return
            if self._wake.wait(remaining):
                self._wake.clear()
                serve()
