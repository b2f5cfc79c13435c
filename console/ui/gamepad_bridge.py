"""A gamepad in the operator's browser drives the robot through the same paths as the Teleop buttons.

viser 1.1.1 reads no gamepads and offers no custom client->server channel, so two private pieces are
used, both through console/ui/viser_private.py (pinned viser; tests/unit/test_viser_private.py and
tests/e2e/test_gamepad.py fail if either breaks):

1. ``webassets/gamepad.js`` is run in the page by a ``RunJavascriptMessage`` queued on this client's
   own websocket connection (what viser itself does to ship plotly.js);
2. the script sends each poll as JSON through ``window.__viserMutable.sendMessage`` as viser's own
   ``GuiUpdateMessage`` for a hidden text input. The server handles it like any GUI update: an
   ``on_update`` event carrying the sending client's id, which the loop checks for every actuation.

Each report goes through one ``GamepadMapper`` per client (console/robot/gamepad.py) and becomes the
intents the buttons post: a jog with the panel's pattern and step, the pattern switch, STOP (anyone),
record start/stop. The handler is async so viser runs the reports in order, on its event loop; it is
short (a JSON parse and a few numpy ops) and never blocks.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import viser

from console.control import intents as I
from console.errors import UserError
from console.robot.gamepad import L1, R1, GamepadCommand, GamepadMapper, GamepadSample
from console.robot.teleop import JogCommand, Pattern
from console.ui.context import UiContext
from console.ui.viser_private import gui_uuid, run_javascript

SCRIPT = Path(__file__).resolve().parents[2] / "webassets" / "gamepad.js"
MAX_REPORT_CHARS = 4000
REFUSAL_EVERY_S = 3.0  # an observer's pushed stick is refused 20 times a second: say so once in a while
WAITING = "**Gamepad:** waiting for the browser…"


@dataclass(frozen=True)
class PadReport:
    """One poll in the browser. ``sample`` is None when no pad is usable there (none connected, no
    Gamepad API, not a secure context, page hidden, or a pad without the standard layout)."""

    seq: int
    secure: bool
    api: bool
    visible: bool
    pad_id: str | None  # the browser's name for the pad, reduced to safe characters
    standard: bool
    sample: GamepadSample | None


def _numbers(value, name: str, limit: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) > limit:
        raise UserError(f"gamepad report: {name} must be a list of at most {limit} numbers")
    out = []
    for x in value:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise UserError(f"gamepad report: {name} holds a non-number {x!r}")
        out.append(float(x))
    return tuple(out)


def parse_report(text: str) -> PadReport:
    """The JSON the browser script sends; a one-line ``UserError`` names what is wrong with it."""
    if len(text) > MAX_REPORT_CHARS:
        raise UserError(f"gamepad report of {len(text)} characters (at most {MAX_REPORT_CHARS})")
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as err:
        raise UserError(f"gamepad report is not JSON: {err.msg}") from None
    if not isinstance(raw, dict) or raw.get("v") != 1:
        raise UserError("gamepad report: not a version-1 object")
    seq = raw.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int):
        raise UserError("gamepad report: seq must be an integer")
    axes = _numbers(raw.get("axes", []), "axes", 8)
    values = _numbers(raw.get("values", []), "values", 20)
    buttons = raw.get("buttons", [])
    if not isinstance(buttons, list) or len(buttons) > 20 or not all(isinstance(b, bool) for b in buttons):
        raise UserError("gamepad report: buttons must be a list of at most 20 booleans")
    pad_id = raw.get("id")
    pad_id = (re.sub(r"[^A-Za-z0-9 .:()/-]", "", pad_id)[:60].strip() or "unnamed pad") if isinstance(
        pad_id, str) else None
    standard = raw.get("mapping") == "standard"
    visible = raw.get("visible", True) is True
    sample = GamepadSample(axes, tuple(buttons), values) if pad_id is not None and standard and visible and (
        axes or buttons) else None
    return PadReport(seq=seq, secure=raw.get("secure") is True, api=raw.get("api") is True, visible=visible,
                     pad_id=pad_id, standard=standard, sample=sample)


def describe(report: PadReport | None, controlling: bool) -> str:
    """The one status line the Teleop panel shows for this browser's pad."""
    if report is None:
        return WAITING
    if not report.secure:
        return ("**Gamepad unavailable:** browsers offer pads only on a secure page. Open the console as "
                "http://localhost:PORT (e.g. through `ssh -L`) or behind https.")
    if not report.api:
        return "**Gamepad unavailable:** this browser has no Gamepad API."
    if report.pad_id is None:
        return "**Gamepad:** none seen. Connect one and press any button on it (browsers show a pad only then)."
    if not report.standard:
        return f"**Gamepad ignored:** {report.pad_id} has no standard button layout in this browser."
    if not report.visible:
        return f"**Gamepad:** {report.pad_id}, paused while the page is hidden."
    role = "" if controlling else " (observing: only Circle = STOP acts)"
    return f"**Gamepad:** {report.pad_id}{role}"


class GamepadBridge:
    """Per client: a status line, the hidden input the browser writes, and the pad's mapper.

    ``on_record(client_id)`` lets the Record panel own start/stop (pass ``RecordPanel.toggle``, so its
    auto-stop and metadata fields apply); without it the bridge posts StartRecording/StopRecording.
    """

    def __init__(self, ctx: UiContext, client: viser.ClientHandle, teleop, *, rate_hz: float = 20.0,
                 deadzone: float = 0.15, on_record: Callable[[int | None], object] | None = None):
        self.ctx, self.client, self.teleop = ctx, client, teleop
        self.period_s = 1.0 / rate_hz
        self.on_record = on_record
        self.mapper = GamepadMapper(step_m=teleop.step_m, deadzone=deadzone)
        g = client.gui
        self.status = g.add_markdown(WAITING)
        self.channel = g.add_text("gamepad", initial_value="", visible=False)
        self.channel.on_update(self._on_update)
        self.last_report: PadReport | None = None
        self.reports = 0  # handled so far (tests wait on it)
        self._controlling = ctx.controls(client.client_id)
        self._stopped = False  # after Circle, the pad moves nothing until the stick and triggers rest
        self._last_jog = -math.inf
        self._last_refusal = -math.inf
        self._last_error = ""
        self._text = WAITING
        self.inject()

    # ---- browser side ---------------------------------------------------------------------------

    def script(self) -> str:
        config = {"uuid": gui_uuid(self.channel), "period_ms": round(self.period_s * 1000),
                  "heartbeat_ms": 1000}
        return SCRIPT.read_text() + f"\ninstall({json.dumps(config)});\n"

    def inject(self) -> None:
        """(Re)start the polling script in this client's page (private viser API, see module doc)."""
        run_javascript(self.client, self.script())

    # ---- server side ----------------------------------------------------------------------------

    async def _on_update(self, event: viser.GuiEvent) -> None:
        try:
            report = parse_report(self.channel.value)
        except UserError as err:
            if str(err) != self._last_error:  # once per kind of garbage, not at 20 Hz
                self._last_error = str(err)
                self.ctx.write_log(f"client {event.client_id}: {err}")
            return
        try:
            self.handle(report, event.client_id)
        except Exception as err:  # a bug here must not pass silently, nor kill viser's event loop
            self.ctx.write_log(f"gamepad bridge error: {type(err).__name__}: {err}")
            self.ctx.notify(self.client, "Gamepad error", str(err), color="red")

    def handle(self, report: PadReport, client_id: int | None) -> GamepadCommand | None:
        """Apply one report from ``client_id``; returns what the mapper made of it (None: no pad)."""
        if self.last_report is not None and report.seq <= self.last_report.seq:
            return None  # a repeat or an older report
        self.last_report = report
        try:
            return self._apply(report, client_id)
        finally:
            self.reports += 1  # counted once its intents are posted (tests wait on it)

    def _apply(self, report: PadReport, client_id: int | None) -> GamepadCommand | None:
        self._show(describe(report, self.ctx.controls(client_id)))
        if report.sample is None:
            self.mapper.reset()  # a button still held when the pad comes back is a new press
            return None
        self.mapper.step_m = self.teleop.step_m
        cmd = self.mapper.update(report.sample)
        if cmd.stop:
            self._stopped = True
            self.ctx.post(self.client, I.Stop(client_id, "gamepad STOP (Circle)"))
            self.ctx.server.flush()
        if cmd.toggle_pattern:
            self.teleop.toggle_pattern()  # a selection, like the P key: free for observers too
        if cmd.toggle_record:
            self._toggle_record(client_id)
        if cmd.jog is None:
            self._stopped = False
            self._last_jog = -math.inf  # the next push jogs at once, however soon it comes
        elif not self._stopped:
            self._jog(client_id, report.sample, cmd.jog)
        return cmd

    def _jog(self, client_id: int | None, sample: GamepadSample, jog: JogCommand) -> None:
        now = time.monotonic()
        if now - self._last_jog < 0.5 * self.period_s:
            return  # a burst of reports: the loop keeps the latest jog anyway, don't flood its queue
        self._last_jog = now
        held = sample.pressed(L1) or sample.pressed(R1)
        hand = jog.hand if held else self.teleop.hand.value
        intent = I.Jog(client_id, JogCommand(hand, jog.displacement), Pattern(self.teleop.pattern.value))
        result = self.ctx.loop.post(intent)  # the loop refuses observers; we only pace the message
        if not result.ok and now - self._last_refusal >= REFUSAL_EVERY_S:
            self._last_refusal = now
            self.ctx.notify(self.client, "Not allowed", result.reason, color="red")

    def _toggle_record(self, client_id: int | None) -> None:
        if self.on_record is not None:
            self.on_record(client_id)
            return
        snap = self.ctx.latest()
        if snap is not None and snap.recording.active:
            self.ctx.post(self.client, I.StopRecording(client_id))
        else:
            self.ctx.post(self.client, I.StartRecording(client_id, I.DemoContext(motion_pattern=self.teleop.pattern.value)))

    def _show(self, text: str) -> None:
        if text != self._text:
            self.status.content = self._text = text

    def set_role(self, controlling: bool) -> None:
        self._controlling = controlling
        self._show(describe(self.last_report, controlling))
