"""System panel: which backends run, versions, the data folder, the event log."""

from __future__ import annotations

import viser

from console.control.snapshot import Snapshot
from console.ui.context import UiContext


class SystemPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle, facts: dict[str, str]):
        self.ctx = ctx
        g = client.gui
        rows = "\n".join(f"| {k} | {v} |" for k, v in facts.items())
        g.add_markdown(f"| | |\n|---|---|\n{rows}")
        self.sections = g.add_markdown("")
        self.log = g.add_markdown("")
        self._text = ("", "")

    def update(self, snap: Snapshot) -> None:
        sections = " · ".join(f"{k} {v:.2f} ms" for k, v in snap.loop.sections_median_ms.items())
        stats = (f"ticks {snap.loop.ticks} · overruns {snap.loop.overruns} · jitter "
                 f"{snap.loop.period_jitter_ms:.2f} ms  \n{sections}")
        log = "```\n" + "\n".join(list(self.ctx.log)[-12:]) + "\n```" if self.ctx.log else ""
        if (stats, log) != self._text:
            self._text = (stats, log)
            self.sections.content, self.log.content = stats, log

    def set_role(self, controlling: bool) -> None:
        pass
