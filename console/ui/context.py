"""What every panel gets: the server, the services it may use, and helpers to post and notify."""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import viser

from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.roles import Roles
from console.control.snapshot import Snapshot
from console.ui.access import ActionLimiter
from console.ui.services import ConsoleServices


def _everyone(client_id: int | None) -> bool:
    return True


@dataclass
class UiContext:
    server: viser.ViserServer
    loop: ControlLoop
    roles: Roles
    services: ConsoleServices  # what panels may use of the app (console/ui/services.py)
    log: deque = field(default_factory=lambda: deque(maxlen=200))
    _lock: threading.Lock = field(default_factory=threading.Lock)
    # Who has entered the passcode (console/ui/access.py): notifications reach admitted consoles only.
    admitted: Callable[[int | None], bool] = _everyone
    access: object | None = None  # the AccessGuard, for the System panel's one-line summary
    study_observers: bool = False  # serve --study-observers: observers may read study data too
    report_limit: ActionLimiter = field(default_factory=lambda: ActionLimiter(20.0))

    def post(self, client: viser.ClientHandle | None, intent: I.Intent) -> bool:
        """Post to the loop; tell the client why when it is refused."""
        result = self.loop.post(intent)
        if not result.ok and client is not None:
            self.notify(client, "Not allowed", result.reason, color="red")
        return result.ok

    def controls(self, client_id: int | None) -> bool:
        return self.roles.is_controller(client_id)

    def may_read_study(self, client_id: int | None) -> bool:
        """The report and participant details: the controller's, or everyone's with --study-observers."""
        return self.admitted(client_id) and (self.study_observers or self.controls(client_id))

    def notify(self, client: viser.ClientHandle | None, title: str, body: str | None, color: str = "blue") -> None:
        """Log the event and tell the client; a client that has not entered the passcode gets nothing."""
        if client is not None and not self.admitted(client.client_id):
            return
        self.write_log(f"{title}: {body}" if body else title)
        self._send(client, title, body, color)

    def notify_all(self, title: str, body: str, color: str = "blue") -> None:
        """One log line; a notification to every admitted console."""
        self.write_log(f"{title}: {body}" if body else title)
        for client in self.server.get_clients().values():
            if self.admitted(client.client_id):
                self._send(client, title, body, color)

    @staticmethod
    def _send(client: viser.ClientHandle | None, title: str, body: str | None, color: str) -> None:
        if client is None:
            return
        try:
            client.add_notification(title, body or "", auto_close_seconds=4.0, color=color)
        except Exception:  # the client may have just left
            pass

    def write_log(self, line: str) -> None:
        import time

        with self._lock:
            self.log.append(f"{time.strftime('%H:%M:%S')}  {line}")

    def latest(self) -> Snapshot | None:
        return self.loop.bus.latest()
