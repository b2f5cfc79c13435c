"""One controller at a time; everyone else observes.

The first client to connect controls. Control passes by request and grant, or to the longest
connected observer when the controller leaves. Every actuation intent is checked against this
server-side; hiding widgets in the browser is only a courtesy.
"""

from __future__ import annotations

import threading


class Roles:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._clients: list[int] = []  # connection order
        self._controller: int | None = None
        self._requests: list[int] = []

    def __contains__(self, client_id: int) -> bool:
        with self._lock:
            return client_id in self._clients

    @property
    def controller(self) -> int | None:
        return self._controller

    def connect(self, client_id: int) -> bool:
        """Register a client; return True when it became the controller."""
        with self._lock:
            if client_id not in self._clients:
                self._clients.append(client_id)
            if self._controller is None:
                self._controller = client_id
            return self._controller == client_id

    def disconnect(self, client_id: int) -> int | None:
        """Forget a client; return the new controller if control moved, else None."""
        with self._lock:
            if client_id in self._clients:
                self._clients.remove(client_id)
            if client_id in self._requests:
                self._requests.remove(client_id)
            if self._controller != client_id:
                return None
            self._controller = self._clients[0] if self._clients else None
            return self._controller

    def is_controller(self, client_id: int | None) -> bool:
        """``None`` is the local process itself (CLI, tests, the loop's own watchdogs)."""
        return client_id is None or client_id == self._controller

    def request(self, client_id: int) -> None:
        with self._lock:
            if client_id != self._controller and client_id not in self._requests:
                self._requests.append(client_id)

    def pending_requests(self) -> list[int]:
        with self._lock:
            return list(self._requests)

    def grant(self, by: int | None, to: int) -> bool:
        """The controller hands control to ``to``; False when ``by`` is not the controller."""
        with self._lock:
            if not (by is None or by == self._controller) or to not in self._clients:
                return False
            self._controller = to
            if to in self._requests:
                self._requests.remove(to)
            return True
