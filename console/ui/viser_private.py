"""Every use the console makes of viser's private internals, in this one module.

Checked against viser 1.1.1 (the pin in pyproject.toml, ``CHECKED_VISER``). tests/unit/test_viser_private.py
fails, naming the symbol, if any of them disappears or changes shape; tests/e2e/test_gamepad.py checks
the whole path in a real browser. Re-run both before moving the pin.

Why each is needed (viser 1.1.1 has no public way to do these):

1. ``viser._messages.RunJavascriptMessage(source=...)``, queued on
   ``ClientHandle._websock_connection.queue_message``: runs a script in one client's page. The gamepad
   bridge installs webassets/gamepad.js this way, because viser reads no gamepads. viser itself ships
   plotly.js like this (``GuiApi.add_plotly``), only to every client.
2. ``GuiInputHandle._impl.uuid``: the id viser's client uses for a GUI input. The gamepad script needs
   it to write the hidden text input.
3. In the page (not Python): ``window.__viserMutable.sendMessage`` (exposed by viser's client,
   client/src/App.tsx, "for E2E testing") posts ``{type: "GuiUpdateMessage", uuid, updates: {value}}``,
   which the server handles like any edit of that input (``_messages.GuiUpdateMessage(uuid, updates)``).

Test harnesses (tests/, benchmarks/stream.py, benchmarks/loop.py) also play a browser with
``_messages.ViewerCameraMessage`` and ``_messages.GuiUpdateMessage``; the unit test checks those too.
The URDF view is ours (console/ui/robot_view.py) and uses only the public scene API.
"""

from __future__ import annotations

import viser
from viser import _messages

CHECKED_VISER = "1.1.1"

RunJavascriptMessage = _messages.RunJavascriptMessage
GuiUpdateMessage = _messages.GuiUpdateMessage
"""What webassets/gamepad.js sends, by this type name and with these fields (uuid, updates)."""


def run_javascript(client: viser.ClientHandle, source: str) -> None:
    """Run ``source`` in this one client's page (from any thread; queued like any viser message)."""
    client._websock_connection.queue_message(RunJavascriptMessage(source=source))


def gui_uuid(handle) -> str:
    """The id viser's browser client knows a GUI input by (what a ``GuiUpdateMessage`` names)."""
    return handle._impl.uuid
