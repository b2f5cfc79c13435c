"""What every panel gets: the server, the services it may use, and helpers to post and notify."""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

import viser

from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.roles import Roles
from console.control.snapshot import Snapshot
from console.ui.services import ConsoleServices


@dataclass
class UiContext:
    server: viser.ViserServer
    loop: ControlLoop
    roles: Roles
    services: ConsoleServices  # what panels may use of the app (console/ui/services.py)
    log: deque = field(default_factory=lambda: deque(maxlen=200))
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def post(self, client: viser.ClientHandle | None, intent: I.Intent) -> bool:
        """Post to the loop; tell the client why when it is refused."""
        result = self.loop.post(intent)
        if not result.ok and client is not None:
            self.notify(client, "Not allowed", result.reason, color="red")
        return result.ok

    def controls(self, client_id: int | None) -> bool:
        return self.roles.is_controller(client_id)

    def notify(self, client: viser.ClientHandle | None, title: str, body: str | None, color: str = "blue") -> None:
        self.write_log(f"{title}: {body}" if body else title)
        if client is None:
            return
        try:
            client.add_notification(title, body or "", auto_close_seconds=4.0, color=color)
        except Exception:  # the client may have just left
            pass

    def notify_all(self, title: str, body: str, color: str = "blue") -> None:
        for client in self.server.get_clients().values():
            self.notify(client, title, body, color)

    def write_log(self, line: str) -> None:
        import time

        with self._lock:
            self.log.append(f"{time.strftime('%H:%M:%S')}  {line}")

    def latest(self) -> Snapshot | None:
        return self.loop.bus.latest()
