"""Teleop panel: hold-to-jog per axis, the paper's two motion patterns, step size, Home, hand gizmos.

Every widget is per client (``client.gui``) and every callback posts an intent carrying the
client id, so the loop can refuse observers server-side. A held button re-posts its jog at 20 Hz;
the loop's deadman stops the motion when the re-posts stop.
"""

from __future__ import annotations

import numpy as np
import viser

from console.control import intents as I
from console.control.snapshot import Snapshot
from console.robot.teleop import JogCommand, Pattern
from console.ui.context import UiContext

AXES = {"x": 0, "y": 1, "z": 2}
# Viewer camera keys (WASDQE, arrows) belong to viser; jog keys sit on the right hand instead.
JOG_KEYS = {("x", +1): "I", ("x", -1): "K", ("y", +1): "J", ("y", -1): "L", ("z", +1): "U", ("z", -1): "O"}


class TeleopPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle, step_choices_m: tuple[float, ...],
                 step_m: float, hold_hz: float = 20.0):
        self.ctx, self.client = ctx, client
        g = client.gui
        self.hand = g.add_button_group("Hand", ("both", "left", "right"))
        self.hand.value = "both"
        self.pattern = g.add_dropdown("Pattern", (Pattern.PARALLEL.value, Pattern.ALTERNATING.value),
                                      initial_value=Pattern.PARALLEL.value,
                                      hint="parallel: both hands move together; alternating: opposite directions")
        labels = [f"{s * 1000:g} mm" for s in step_choices_m]
        self._steps = dict(zip(labels, step_choices_m, strict=True))
        initial = min(self._steps, key=lambda k: abs(self._steps[k] - step_m))
        self.step = g.add_dropdown("Step / tick", labels, initial_value=initial)
        self.buttons: list[viser.GuiButtonHandle] = []
        for axis in AXES:
            for sign in (+1, -1):
                key = JOG_KEYS[(axis, sign)]
                b = g.add_button(f"{'+' if sign > 0 else '−'}{axis.upper()}  ({key})", icon=None)
                b.on_hold(self._jogger(axis, sign), callback_hz=hold_hz)
                self.buttons.append(b)
                g.add_command(f"Jog {'+' if sign > 0 else '-'}{axis}", hotkey=key,
                              description=f"jog the selected hand(s) along {'+' if sign > 0 else '-'}{axis}"
                              ).on_trigger(self._jogger(axis, sign))
        self.home = g.add_button("Home (dressing posture)", icon="home", hint="ramped move to dressing_home (H)")
        self.home.on_click(lambda e: ctx.post(e.client, I.GoHome(e.client_id)))
        g.add_command("Home", hotkey="H", description="ramp to dressing_home").on_trigger(
            lambda e: ctx.post(e.client, I.GoHome(e.client_id)))

        @g.add_command("Toggle pattern", hotkey="P", description="parallel <-> alternating").on_trigger
        def _(event) -> None:
            self.toggle_pattern()

        self.gizmos_on = g.add_checkbox("Hand gizmos", False, hint="drag a target per hand in the 3D view")
        self.gizmos_on.on_update(lambda _: self._show_gizmos(self.gizmos_on.value))
        self._gizmos: list = []
        self.readout = g.add_markdown("")
        self._readout = ""
        self._actuation = [*self.buttons, self.home, self.gizmos_on]  # selections (hand, pattern) stay free

    @property
    def step_m(self) -> float:
        """The selected displacement per tick, m."""
        return self._steps[self.step.value]

    def toggle_pattern(self) -> None:
        self.pattern.value = (Pattern.ALTERNATING if self.pattern.value == Pattern.PARALLEL.value
                              else Pattern.PARALLEL).value

    def jog(self, client_id: int | None, axis: str, sign: int, hand: str | None = None) -> bool:
        d = np.zeros(3)
        d[AXES[axis]] = sign * self.step_m
        intent = I.Jog(client_id, JogCommand(hand or self.hand.value, d), Pattern(self.pattern.value))
        return self.ctx.post(self.client, intent)

    def _jogger(self, axis: str, sign: int):
        def callback(event) -> None:
            self.jog(event.client_id, axis, sign)
        return callback

    def _show_gizmos(self, show: bool) -> None:
        for g in self._gizmos:
            g.remove()
        self._gizmos = []
        if not show or not self.ctx.controls(self.client.client_id):
            return
        snap = self.ctx.latest()
        tips = snap.thumb_tips if snap is not None else np.zeros((2, 3))
        for i, side in enumerate(("left", "right")):
            gizmo = self.client.scene.add_transform_controls(
                f"/teleop/{side}_target", scale=0.12, disable_rotations=True, position=tips[i])

            def moved(event, side=side, gizmo=gizmo) -> None:
                target = np.asarray(gizmo.position, float)
                self.ctx.post(self.client, I.SetHandTargets(event.client_id, **{side: target}))

            gizmo.on_update(moved)
            self._gizmos.append(gizmo)

    def set_role(self, controlling: bool) -> None:
        for w in self._actuation:
            w.disabled = not controlling
        if not controlling and self._gizmos:
            self._show_gizmos(False)

    def update(self, snap: Snapshot) -> None:
        """Where the thumbs are (the sock opening), to the millimetre."""
        (lx, ly, lz), (rx, ry, rz) = np.round(snap.thumb_tips * 100, 1)
        gap = np.linalg.norm(snap.thumb_tips[0] - snap.thumb_tips[1]) * 100
        text = (f"thumbs (cm): L ({lx:.1f}, {ly:.1f}, {lz:.1f}) · R ({rx:.1f}, {ry:.1f}, {rz:.1f}) · "
                f"gap {gap:.1f}")
        if text != self._readout:
            self.readout.content = self._readout = text
