"""viser's private pieces that console/ui/viser_private.py uses: each test names the symbol it checks,
so a viser upgrade that moves one fails here, loudly, before an operator's gamepad goes quiet."""

from __future__ import annotations

import dataclasses
import re
import time
from pathlib import Path

import pytest


def fields(cls) -> set[str]:
    assert dataclasses.is_dataclass(cls), f"viser._messages.{cls.__name__} is no longer a dataclass"
    return {f.name for f in dataclasses.fields(cls)}


def test_the_checked_version_is_the_pinned_one():
    import viser

    from console.ui.viser_private import CHECKED_VISER

    pyproject = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    pin = re.search(r'"viser==([^"]+)"', pyproject)
    assert pin and pin.group(1) == CHECKED_VISER, (
        f"pyproject pins viser {pin and pin.group(1)}, viser_private.py was checked against {CHECKED_VISER}: "
        "re-check every private use listed there, then update CHECKED_VISER")
    assert viser.__version__ == CHECKED_VISER, (
        f"viser {viser.__version__} is installed, viser_private.py was checked against {CHECKED_VISER}")


def test_the_message_classes_keep_their_shape():
    from viser import _messages

    for name, want in [("RunJavascriptMessage", {"source"}), ("GuiUpdateMessage", {"uuid", "updates"}),
                       ("ViewerCameraMessage", {"wxyz", "position", "image_height", "image_width", "fov",
                                                "near", "far", "look_at", "up_direction"})]:
        cls = getattr(_messages, name, None)
        assert cls is not None, f"viser._messages.{name} is gone"
        assert issubclass(cls, _messages.Message), f"viser._messages.{name} is no longer a viser._messages.Message"
        got = fields(cls)
        assert want <= got, f"viser._messages.{name} lost fields {sorted(want - got)}"
        if name != "ViewerCameraMessage":
            assert got == want, f"viser._messages.{name} has new fields {sorted(got - want)} the console does not set"
    js = _messages.RunJavascriptMessage(source="1")
    assert js.as_serializable_dict() == {"type": "RunJavascriptMessage", "source": "1"}, (
        "viser._messages.RunJavascriptMessage serialises differently")
    update = _messages.GuiUpdateMessage("u", {"value": "x"}).as_serializable_dict()
    assert update == {"type": "GuiUpdateMessage", "uuid": "u", "updates": {"value": "x"}}, (
        "viser._messages.GuiUpdateMessage is no longer what webassets/gamepad.js sends")


def test_the_browser_client_still_exposes_sendMessage():
    import viser

    src = Path(viser.__file__).parent / "client" / "src"
    app, context = src / "App.tsx", src / "ViewerContext.ts"
    assert app.is_file() and context.is_file(), (
        f"viser's client sources are no longer shipped under {src}: check window.__viserMutable.sendMessage "
        "with tests/e2e/test_gamepad.py")
    assert "w.__viserMutable = mutable.current" in app.read_text(), "window.__viserMutable is gone (client App.tsx)"
    assert re.search(r"sendMessage: \(message: Message\) => void", context.read_text()), (
        "window.__viserMutable.sendMessage changed (client ViewerContext.ts)")


@pytest.fixture
def server_and_client():
    import viser

    from benchmarks.stream import ViewerClient

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    seen: list[dict] = []
    viewer = ViewerClient(server.get_port(), lambda m, lengths, t: seen.append(m))
    try:
        deadline = time.monotonic() + 10
        while not server.get_clients():
            assert time.monotonic() < deadline, "the fake viewer never registered"
            time.sleep(0.01)
        yield server, next(iter(server.get_clients().values())), viewer, seen
    finally:
        viewer.close()
        server.stop()


def wait(pred, what: str, timeout: float = 10.0):
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, what
        time.sleep(0.01)


def test_run_javascript_and_gui_uuid_work_on_a_live_client(server_and_client):
    from viser import _messages

    from console.ui.viser_private import gui_uuid, run_javascript

    server, client, viewer, seen = server_and_client
    connection = getattr(client, "_websock_connection", None)
    assert callable(getattr(connection, "queue_message", None)), (
        "viser.ClientHandle._websock_connection.queue_message is gone")
    run_javascript(client, "window.__probe = 1;")
    client.flush()
    wait(lambda: {"type": "RunJavascriptMessage", "source": "window.__probe = 1;"} in list(seen),
         "RunJavascriptMessage queued on ClientHandle._websock_connection never reached the client")

    text = client.gui.add_text("probe", initial_value="")
    impl = getattr(text, "_impl", None)
    assert isinstance(getattr(impl, "uuid", None), str), "viser GUI handle ._impl.uuid is gone"
    viewer.send(_messages.GuiUpdateMessage(gui_uuid(text), {"value": "from the page"}))
    wait(lambda: text.value == "from the page",
         "a GuiUpdateMessage naming gui_uuid(handle) no longer sets the input's value")
