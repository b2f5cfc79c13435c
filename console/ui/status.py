"""The strip at the top of every client's panel: STOP, mode, loop health, safety, who controls."""

from __future__ import annotations

import viser

from console.control import intents as I
from console.control.snapshot import Mode, Snapshot
from console.ui.context import UiContext

STATS_MAX_AGE_S = 0.5  # loop statistics are computed on the UI's time, at most this often

MODE_COLOURS = {Mode.HOLD: "#9aa4b2", Mode.TELEOP: "#4dabf7", Mode.HOMING: "#4dabf7",
                Mode.AUTONOMOUS: "#51cf66", Mode.ESTOP: "#ff6b6b"}


class StatusStrip:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle):
        self.ctx, self.client = ctx, client
        g = client.gui
        self.stop = g.add_button("STOP", color="red", icon="hand-stop", hint="Hold now (Esc). Works for everyone.")
        with g.add_folder("Status", expand_by_default=True):
            self.text = g.add_markdown("connecting…")
            self.estop = g.add_button("E-STOP (latch)", color="red", icon="alert-octagon", hint="Hold and latch (X)")
            self.clear_estop = g.add_button("Clear E-STOP", visible=False, icon="lock-open")
            self.clear_fault = g.add_button("Acknowledge fault", visible=False, color="yellow", icon="check")
            self.request = g.add_button("Request control", visible=False, icon="hand-grab")
            self.grant = g.add_button("Grant control to requester", visible=False, icon="hand-grab")
        self._text = ""

        def stop(event: viser.GuiEvent) -> None:
            ctx.post(event.client, I.Stop(event.client_id, "STOP pressed"))
            ctx.server.flush()

        def estop(event: viser.GuiEvent) -> None:
            ctx.post(event.client, I.EStop(event.client_id))
            ctx.server.flush()

        self.stop.on_click(stop)
        self.estop.on_click(estop)
        g.add_command("STOP", hotkey="escape", description="Hold the robot now").on_trigger(stop)
        g.add_command("E-STOP", hotkey="X", description="Hold and latch until cleared").on_trigger(estop)
        self.clear_estop.on_click(lambda e: ctx.post(e.client, I.ClearEStop(e.client_id)))
        self.clear_fault.on_click(lambda e: ctx.post(e.client, I.ClearFault(e.client_id)))

        @self.request.on_click
        def _(event: viser.GuiEvent) -> None:
            ctx.roles.request(event.client_id)
            ctx.notify(event.client, "Control requested", "the controller can grant it")

        @self.grant.on_click
        def _(event: viser.GuiEvent) -> None:
            pending = ctx.roles.pending_requests()
            if pending and ctx.roles.grant(event.client_id, pending[0]):
                ctx.notify_all("Control handed over", f"client {pending[0]} now controls")
            else:
                ctx.notify(event.client, "Not allowed", "only the controller can grant control", "red")

    def update(self, snap: Snapshot) -> None:
        me = self.client.client_id
        controlling = snap.controller_id == me
        who = "you" if controlling else (f"client {snap.controller_id}" if snap.controller_id is not None else "nobody")
        colour = MODE_COLOURS.get(snap.mode, "#ffffff")
        loop = self.ctx.loop.timer.stats(max_age_s=STATS_MAX_AGE_S)
        safety = "E-STOP latched" if snap.safety.estop else (
            f"**fault:** {snap.safety.fault}" if snap.safety.fault else "ok")
        lines = [
            f"<span style='color:{colour};font-weight:700;font-size:1.2em'>{snap.mode.value}</span>"
            + (" &nbsp;● REC" if snap.recording.active else ""),
            f"loop {loop.rate_hz:.1f} Hz · tick {loop.tick_median_ms:.1f} ms "
            f"(p99 {loop.tick_p99_ms:.1f} ms) · perception {snap.perception.rate_hz:.1f} Hz",
            f"safety: {safety}",
            f"control: {who}" + ("" if controlling else " (observing)"),
        ]
        trial = self.ctx.services.trial_banner()
        if trial:
            lines.append(trial)
        if snap.message:
            lines.append(f"<small>{snap.message}</small>")
        text = "  \n".join(lines)
        if text != self._text:
            self.text.content = self._text = text
        self.clear_estop.visible = snap.safety.estop and controlling
        self.clear_fault.visible = bool(snap.safety.fault) and controlling
        self.request.visible = not controlling
        self.grant.visible = controlling and bool(self.ctx.roles.pending_requests())
