"""Fixtures for attacking a real console (``console_factory``, port 0) over raw websockets on loopback."""

from __future__ import annotations

import gc
import time

import pytest

from tests.security.wire import RawClient

PASSCODE = "operator-passcode-2024"
PROMPT_TYPES = {"GuiTextMessage", "GuiButtonMessage", "GuiModalMessage", "NotificationShowMessage",
                "GuiUpdateMessage", "FileTransferStartDownload"}


def rss_mb() -> float:
    """This process's resident memory (the console runs in the test process)."""
    gc.collect()
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def wait_for(predicate, timeout: float = 20.0, message=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"condition not met within {timeout} s" + (f": {message()}" if message else ""))


def registered_id(app, client: RawClient, before: set[int], timeout: float = 20.0) -> int:
    """The client id viser gave this connection (the new one whose remote address is the client's)."""
    client.client_id = new_client(app, before, client.source, timeout)
    return client.client_id


def new_client(app, before: set[int], source: str | None = None, timeout: float = 20.0) -> int:
    """The newest client viser registered since ``before`` (from ``source``, when given); ids start at 0."""
    def new():
        return [cid for cid in set(app.server.get_clients()) - before
                if source is None or app.ui.access.address(cid) == source]

    return max(wait_for(new, timeout, lambda: "the server never registered the client"))


def enter_counted(client: RawClient, passcode: str, prompt, gate) -> None:
    """Enter a passcode until the server counted the attempt: a click that arrives while the previous one
    is still being handled is dropped (the prompt handles one attempt at a time)."""
    for _ in range(10):
        tried = gate.wrong + gate.refused_locked
        client.enter(passcode, prompt)
        try:
            wait_for(lambda tried=tried: gate.wrong + gate.refused_locked > tried, timeout=3)
            return
        except AssertionError:
            continue
    raise AssertionError(f"the server never counted the attempt {passcode!r}")


def admit(app, source: str = "127.0.0.1", passcode: str = PASSCODE, keep=frozenset(PROMPT_TYPES)) -> RawClient:
    """A raw client that enters the right passcode and gets its console built."""
    before = set(app.server.get_clients())
    client = RawClient(app.port, source, keep=set(keep))
    client.announce()
    prompt = client.prompt()
    cid = registered_id(app, client, before)
    for _ in range(5):  # a click that lands while the previous one is handled is dropped: press again
        client.enter(passcode, prompt)
        try:
            wait_for(lambda: app.ui.access.is_admitted(cid), timeout=5)
            break
        except AssertionError:
            continue
    assert app.ui.wait_console(cid, timeout=60) is not None, list(app.ui.ctx.log)[-3:]
    return client


@pytest.fixture
def gated(console_factory):
    """A console behind the passcode, with one admitted operator (the controller) on 127.0.0.1."""
    app = console_factory(passcode=PASSCODE)
    operator = admit(app)
    wait_for(lambda: app.roles.controller == operator.client_id)
    yield app, operator
    operator.close()
