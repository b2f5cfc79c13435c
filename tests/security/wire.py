"""A raw websocket client that speaks viser's wire protocol with viser's own message classes.

What the browser does, without a browser: the subprotocol ``viser-v<version>``, each outgoing message as
msgpack of ``Message.as_serializable_dict()`` (viser.infra._messages), each incoming frame as
``[8 B inner length][8 B compressed length][zstd(msgpack {"messages": [...]})][binary buffers]``
(viser.infra._infra._message_producer). The client can bind its socket to another loopback address
(127.0.0.2, ...), so one test machine plays several remote addresses against a server on 127.0.0.1.
"""

from __future__ import annotations

import socket
import threading
import time

import msgspec
import viser
import websockets.exceptions
import websockets.sync.client
import zstandard
from viser import _messages as M


def encode(message: M.Message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


def decode_frame(frame: bytes) -> list[dict]:
    inner_len = int.from_bytes(frame[:8], "little")
    compressed_len = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + compressed_len], max_output_size=inner_len)
    return list(msgspec.msgpack.decode(inner)["messages"])


def camera_message() -> M.ViewerCameraMessage:
    return M.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(1.6, -1.6, 1.45), fov=1.0, near=0.01,
                                 far=100.0, image_height=800, image_width=1280, look_at=(0.4, 0.0, 0.65),
                                 up_direction=(0.0, 0.0, 1.0))


class RawClient:
    """One websocket connection; a reader thread keeps every message the server sends (decoded)."""

    def __init__(self, port: int, source: str = "127.0.0.1", timeout: float = 20.0, keep: set[str] | None = None):
        """``keep``: the message types to store (None: all); the rest are only counted (an admitted console
        receives camera frames all the time)."""
        self.source, self.keep = source, keep
        self.client_id: int | None = None
        sock = socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(source, 0))
        self.ws = websockets.sync.client.connect(f"ws://127.0.0.1:{port}", sock=sock, open_timeout=timeout,
                                                 subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                                                 compression=None)
        self.received: list[dict] = []
        self.bytes_received = 0
        self.messages_received = 0
        self.closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        try:
            for frame in self.ws:
                if isinstance(frame, bytes):
                    self.bytes_received += len(frame)
                    messages = decode_frame(frame)
                    self.messages_received += len(messages)
                    self.received.extend(m for m in messages if self.keep is None or m["type"] in self.keep)
        except (websockets.exceptions.ConnectionClosed, OSError):
            pass
        finally:
            self.closed.set()

    def send(self, message: M.Message) -> bool:
        return self.send_raw(encode(message))

    def send_raw(self, data: bytes) -> bool:
        try:
            self.ws.send(data)
            return True
        except (websockets.exceptions.ConnectionClosed, OSError):
            return False

    def announce(self) -> None:
        """The browser's first message: viser registers the client with it."""
        self.send(camera_message())

    def wait(self, predicate, timeout: float = 20.0, what: str = "message"):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate(self)
            if value:
                return value
            if self.closed.is_set():
                break
            time.sleep(0.01)
        raise AssertionError(f"no {what} within {timeout} s (closed: {self.closed.is_set()}, "
                             f"{len(self.received)} messages: {sorted(self.types())})")

    def types(self) -> set[str]:
        return {m["type"] for m in list(self.received)}

    def of_type(self, *types: str) -> list[dict]:
        return [m for m in list(self.received) if m["type"] in types]

    def widget(self, type_: str, label: str) -> str | None:
        """The uuid of a widget the server built for this client (by message type and label)."""
        for m in self.of_type(type_):
            if m.get("props", {}).get("label") == label:
                return m["uuid"]
        return None

    def prompt(self, timeout: float = 20.0) -> tuple[str, str]:
        """(field uuid, Enter uuid) of the passcode prompt."""
        return self.wait(lambda c: (c.widget("GuiTextMessage", "Passcode"), c.widget("GuiButtonMessage", "Enter"))
                         if c.widget("GuiButtonMessage", "Enter") else None, timeout, "passcode prompt")

    def enter(self, passcode: str, prompt: tuple[str, str] | None = None) -> None:
        field, enter = prompt or self.prompt()
        self.send(M.GuiUpdateMessage(field, {"value": passcode}))
        self.send(M.GuiUpdateMessage(enter, {"value": True}))

    def labels(self) -> set[str]:
        return {m["props"]["label"] for m in list(self.received)
                if isinstance(m.get("props"), dict) and isinstance(m["props"].get("label"), str)}

    def close(self) -> None:
        try:
            self.ws.close()
        except Exception:
            pass
        self._reader.join(5.0)


# ---- attack traffic from another process (so the test process's memory is the server's alone) ----------


def churn(port: int, source: str, connections: int, parallel: int, hold_s: float = 0.3) -> dict:
    """``connections`` connections in ``parallel`` threads: each announces, sends a little junk, leaves."""
    import uuid

    errors: list[str] = []
    notified = 0

    def run(n: int) -> None:
        nonlocal notified
        for _ in range(n):
            try:
                client = RawClient(port, source, keep={"NotificationShowMessage"})
            except Exception as err:  # noqa: BLE001 - reported
                errors.append(repr(err))
                continue
            client.announce()
            client.send(M.GuiFormDirtyMessage("k" * 65_536))
            client.send(M.ShareUrlRequest())
            client.send(M.GuiUpdateMessage(str(uuid.uuid4()), {"value": True}))
            time.sleep(hold_s)
            notified += len(client.of_type("NotificationShowMessage"))
            client.close()

    threads = [threading.Thread(target=run, args=(connections // parallel,)) for _ in range(parallel)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"errors": errors[:5], "notifications": notified}


def form_junk(port: int, source: str, count: int, size: int) -> dict:
    """Form-dirty messages with ``size``-character ids, as in the issue (20 x 1 MB)."""
    client = RawClient(port, source)
    client.announce()
    client.prompt()
    for i in range(count):
        client.send_raw(msgspec.msgpack.encode(M.GuiFormDirtyMessage("j" * size + str(i)).as_serializable_dict()))
    client.close()
    return {"notifications": len(client.of_type("NotificationShowMessage"))}


def flood(port: int, source: str, seconds: int, parallel: int) -> dict:
    """Wrong passcodes as fast as the server answers, each thread on fresh connections (5 tries each)."""
    deadline = time.monotonic() + seconds
    tries, connections, errors = 0, 0, []

    def run(k: int) -> None:
        nonlocal tries, connections
        n = 0
        while time.monotonic() < deadline:
            try:
                client = RawClient(port, source, keep={"GuiTextMessage", "GuiButtonMessage"})
                connections += 1
                client.announce()
                prompt = client.prompt(timeout=10)
                for _ in range(5):
                    n += 1
                    client.enter(f"guess-{k}-{n}-wrong", prompt)
                    tries += 1
                    time.sleep(0.02)
                client.close()
            except AssertionError:  # turned away (too many waiting from this address): try again
                client.close()
            except Exception as err:  # noqa: BLE001 - reported
                errors.append(repr(err))
                time.sleep(0.1)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(parallel)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"tries": tries, "connections": connections, "errors": errors[:5]}


if __name__ == "__main__":
    import json
    import sys

    what, port, source, *rest = sys.argv[1:]
    result = {"churn": churn, "junk": form_junk, "flood": flood}[what](int(port), source, *map(int, rest))
    print(json.dumps(result), flush=True)
