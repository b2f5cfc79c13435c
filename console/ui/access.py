"""The passcode gate for a console served beyond localhost.

A browser that connects sees only a passcode prompt; its scene and panels are built after the
right passcode. Comparison is constant-time. Wrong passcodes are rate-limited per browser
(lockout doubling after ``max_attempts`` failures) and for the whole server (a burst of failures
from many tabs locks everyone out for a while), so guessing is slow.
"""

from __future__ import annotations

import hmac
import threading
import time
from collections import deque
from collections.abc import Callable

import viser


def passcode_matches(given: str, expected: str) -> bool:
    return hmac.compare_digest(given.encode(), expected.encode())


class PasscodeGate:
    def __init__(self, passcode: str, max_attempts: int = 3, lockout_s: float = 5.0,
                 global_max: int = 10, global_window_s: float = 60.0, clock: Callable[[], float] = time.monotonic):
        self._passcode = passcode
        self.max_attempts, self.lockout_s = max_attempts, lockout_s
        self.global_max, self.global_window_s = global_max, global_window_s
        self.clock = clock
        self._lock = threading.Lock()
        self._failures: dict[int, int] = {}
        self._locked_until: dict[int, float] = {}
        self._recent: deque[float] = deque()
        self.admitted: set[int] = set()

    def check(self, client_id: int, given: str) -> tuple[bool, str | None]:
        """(admitted, why not). A locked-out attempt is refused without even comparing."""
        with self._lock:
            now = self.clock()
            while self._recent and now - self._recent[0] > self.global_window_s:
                self._recent.popleft()
            if len(self._recent) >= self.global_max:
                wait = self.global_window_s - (now - self._recent[0])
                return False, f"too many wrong passcodes on this console: try again in {wait:.0f} s"
            until = self._locked_until.get(client_id, 0.0)
            if now < until:
                return False, f"too many wrong passcodes: try again in {until - now:.0f} s"
            if passcode_matches(given, self._passcode):
                self._failures.pop(client_id, None)
                self.admitted.add(client_id)
                return True, None
            self._recent.append(now)
            n = self._failures.get(client_id, 0) + 1
            self._failures[client_id] = n
            if n >= self.max_attempts:
                self._locked_until[client_id] = now + self.lockout_s * 2 ** (n - self.max_attempts)
                return False, f"wrong passcode; locked for {self.lockout_s * 2 ** (n - self.max_attempts):.0f} s"
            return False, "wrong passcode"

    def forget(self, client_id: int) -> None:
        """A reload is a new client id; the server-wide window still remembers its failures."""
        with self._lock:
            self.admitted.discard(client_id)
            self._failures.pop(client_id, None)
            self._locked_until.pop(client_id, None)

    def ask(self, client: viser.ClientHandle, on_admit: Callable[[viser.ClientHandle], None]) -> None:
        """Show only a passcode prompt to this client; build its console once admitted."""
        g = client.gui
        modal = g.add_modal("Dressing console: passcode")
        with modal:
            g.add_markdown("This console controls a robot next to a person. Enter the passcode.")
            field = g.add_text("Passcode", "")
            enter = g.add_button("Enter")
            message = g.add_markdown("")
        busy = threading.Lock()

        @enter.on_click
        def _(event: viser.GuiEvent) -> None:
            if event.client_id != client.client_id or not busy.acquire(blocking=False):
                return
            try:
                ok, why = self.check(client.client_id, field.value)
                if not ok:
                    message.content = f"**{why}**"
                    field.value = ""
                    return
                modal.close()
                on_admit(client)
            finally:
                busy.release()
