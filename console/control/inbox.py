"""What the control thread is asked to do, posted from any thread: ``IntentInbox``.

Stops and e-stops go to the ``StopInbox`` and are served the moment they arrive: a stop never waits
for the next tick. ``StopInbox.sleep_until`` is how the control thread waits for its deadline: it wakes
on every posted stop and serves it at once, then goes back to sleep. A tick in progress asks
``pending()`` before it commands, and holds instead of moving. Every other intent waits in a queue for
the next tick's drain; motion asked for before a stop was served is dropped there.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterator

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


class IntentInbox:
    """Stops to the ``StopInbox``, everything else to the tick's queue, each stamped with when it was posted."""

    def __init__(self, clock: Callable[[], float]):
        self.clock = clock
        self.stops = StopInbox()
        self._queue: queue.SimpleQueue[tuple[float, I.Intent]] = queue.SimpleQueue()

    def put(self, intent: I.Intent) -> None:
        if isinstance(intent, I.IMMEDIATE):
            self.stops.put(self.clock(), intent)
        else:
            self._queue.put((self.clock(), intent))

    def drain(self) -> Iterator[I.Intent]:
        """The queued intents, oldest first; a stop cancels the motion queued before it, not just what runs."""
        while True:
            try:
                t_posted, intent = self._queue.get_nowait()
            except queue.Empty:
                return
            if not (isinstance(intent, I.MOTION) and t_posted <= self.stops.last_t):
                yield intent
