"""Run panel: choose a checkpoint, start autonomous dressing, watch it, abort it.

Start goes through the one start path of console/ui/trial_start.py (the Trials panel uses it too):
the role and every precondition (prompts for both objects, no safety fault, a policy loaded, the
study state) are checked before anything is written; when the schedule's next trial is a policy
trial, the run is that trial, logged with the checkpoint the loop runs. The loop checks again and
ramps to dressing_home first when needed. Abort is the same immediate stop as STOP: the robot holds
at once, then the operator chooses to retreat home or stay.
"""

from __future__ import annotations

import threading
from collections import deque
from pathlib import Path

import numpy as np
import viser
import viser.uplot

from console.control import intents as I
from console.control.snapshot import Snapshot
from console.errors import UserError
from console.ui.context import UiContext
from console.ui.overlay import KEYPOINT_NEXT, KEYPOINT_NOW
from console.ui.trial_start import policy_identity, start_run, use_policy

WINDOW = 300  # ticks of thumb force on the live plot (one run)


def policy_label(policy) -> str:
    """``name (sha256 prefix)`` of the loop's policy, for the Run panel; "none" without one."""
    if policy is None:
        return "none"
    who = policy_identity(policy)
    return f"{who.name} ({who.sha256[:12]})" if who.sha256 else who.name


def checkpoint_choices(data_root: Path) -> list[str]:
    """'shipped' (when present) plus every checkpoint under data/models."""
    from console.policy.checkpoint import SHIPPED_CHECKPOINT

    names = ["shipped"] if SHIPPED_CHECKPOINT.exists() else []
    models = Path(data_root) / "models"
    if models.is_dir():
        names += [str(p) for p in sorted(models.glob("*.pt"))]
    return names or ["(no checkpoint: train one)"]


class RunPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle):
        self.ctx, self.client = ctx, client
        services = ctx.services
        g = client.gui
        choices = checkpoint_choices(services.data_root)
        self.checkpoint = g.add_dropdown("Checkpoint", choices, initial_value=choices[0])
        self._loaded_policy = ctx.loop.policy
        self.loaded = g.add_markdown(f"loaded: **{policy_label(self._loaded_policy)}**")
        self.load = g.add_button("Load checkpoint", icon="download")
        self.start = g.add_button("Start autonomous dressing", color="green", icon="player-play",
                                  hint="needs sock + foot prompts; ramps to dressing_home first")
        self.abort = g.add_button("Abort", color="red", icon="player-stop", hint="hold now (same as STOP)")
        self.retreat = g.add_button("Retreat to home", icon="home", visible=False)
        self.progress = g.add_progress_bar(0.0, animated=False)
        self.info = g.add_markdown("")
        self.left = g.add_progress_bar(0.0, color="orange")
        self.right = g.add_progress_bar(0.0, color="orange")
        self.gauge = g.add_markdown("")
        limit = services.config.safety.tactile_limit_n
        self.limit = limit
        self._t = deque(maxlen=WINDOW)
        self._f = (deque(maxlen=WINDOW), deque(maxlen=WINDOW))
        empty = np.zeros(1)
        self.plot = g.add_uplot(
            data=(empty, empty, empty, empty + limit),
            series=(viser.uplot.Series(label="s"),
                    viser.uplot.Series(label="left thumb (N)", stroke="#ffa94d", width=2),
                    viser.uplot.Series(label="right thumb (N)", stroke="#74c0fc", width=2),
                    viser.uplot.Series(label="limit", stroke="#ff6b6b", width=1)),
            scales={"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(range=(0, limit * 1.1))},
            aspect=1.6)
        g.add_markdown(f"keypoints: <span style='color:rgb{KEYPOINT_NOW}'>● current</span> "
                       f"<span style='color:rgb{KEYPOINT_NEXT}'>● predicted next</span>")
        self._text = ("", "", "")
        self._last_tick = -1
        self._loading = threading.Lock()

        self.load.on_click(self._load)
        self.start.on_click(self._start)
        self.abort.on_click(lambda e: (ctx.post(e.client, I.Stop(e.client_id, "operator abort")), ctx.server.flush()))
        self.retreat.on_click(lambda e: ctx.post(e.client, I.Retreat(e.client_id)))
        self._actuation = [self.load, self.start, self.retreat]

    def _load(self, event: viser.GuiEvent) -> None:
        if not self.ctx.controls(event.client_id):
            self.ctx.notify(event.client, "Not allowed", "you are observing: request control first", "red")
            return
        if not self._loading.acquire(blocking=False):
            return
        try:
            runner = self.ctx.services.load_policy(self.checkpoint.value)
            use_policy(self.ctx, event.client_id, runner)
        except UserError as err:
            self.ctx.notify(event.client, "Checkpoint not loaded", str(err), "red")
            return
        finally:
            self._loading.release()
        self.ctx.notify(event.client, "Checkpoint loaded", policy_label(runner))

    def _start(self, event: viser.GuiEvent) -> None:
        try:
            start_run(self.ctx, event.client, event.client_id, scheduled=False)
        except UserError as err:
            self.ctx.notify(event.client, "Not started", str(err), "red")

    def set_role(self, controlling: bool) -> None:
        for w in self._actuation:
            w.disabled = not controlling

    def update(self, snap: Snapshot) -> None:
        policy = self.ctx.loop.policy  # what the loop runs now, whoever loaded it
        if policy is not self._loaded_policy:
            self._loaded_policy = policy
            self.loaded.content = f"loaded: **{policy_label(policy)}**"
        a = snap.autonomy
        if snap.tick != self._last_tick:
            self._last_tick = snap.tick
            self._t.append(snap.tick * 0.05)
            self._f[0].append(float(snap.tactile[0]))
            self._f[1].append(float(snap.tactile[1]))
        fraction = a.tick / a.ticks if a.ticks else 0.0
        phase = snap.phase.name.lower().replace("_", " ") if snap.phase is not None else "-"
        info = (f"tick **{a.tick}** of {a.ticks or 300} · phase **{phase}** · policy {a.policy_ms:.1f} ms"
                + (f"  \nlast run: {a.ended}" if a.ended and not a.active else ""))
        gauge = (f"thumb force L **{snap.tactile[0]:.1f} N** · R **{snap.tactile[1]:.1f} N** "
                 f"(limit {self.limit:.0f} N)")
        if (info, gauge) != self._text[:2]:
            self.info.content, self.gauge.content = info, gauge
            self._text = (info, gauge, "")
        self.progress.value = round(100 * fraction, 1)
        self.left.value = round(min(100.0, 100 * snap.tactile[0] / self.limit), 1)
        self.right.value = round(min(100.0, 100 * snap.tactile[1] / self.limit), 1)
        self.retreat.visible = bool(a.ended and a.ended.interrupted and not a.active)
        if snap.tick % 4 == 0 and len(self._t) > 1:
            t = np.asarray(self._t)
            self.plot.data = (t, np.asarray(self._f[0]), np.asarray(self._f[1]), np.full(len(t), self.limit))
