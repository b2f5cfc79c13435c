"""System panel: which backends run, versions, the data folder, the event log."""

from __future__ import annotations

import html
from pathlib import Path

import viser

from console.control.snapshot import Snapshot
from console.ui.context import UiContext
from console.ui.status import STATS_MAX_AGE_S


class SystemPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle, facts: dict[str, str], help_page: Path):
        self.ctx = ctx
        g = client.gui
        if help_page.exists():
            # A data: link opens nothing in Chromium; an iframe in a modal does (srcdoc, no scripts in the page).
            text = help_page.read_text()
            help_button = g.add_button("Operator help", icon="help")

            @help_button.on_click
            def _(event: viser.GuiEvent) -> None:
                with client.gui.add_modal("Operator help") as modal:
                    client.gui.add_html(f'<iframe title="Operator help" srcdoc="{html.escape(text, quote=True)}" '
                                        'style="width:100%;height:70vh;border:0"></iframe>')
                    client.gui.add_button("Close").on_click(lambda _: modal.close())
        rows = "\n".join(f"| {k} | {v} |" for k, v in facts.items())
        g.add_markdown(f"| | |\n|---|---|\n{rows}")
        self.sections = g.add_markdown("")
        self.log = g.add_markdown("")
        self._text = ("", "")

    def update(self, snap: Snapshot) -> None:
        loop = self.ctx.loop.timer.stats(max_age_s=STATS_MAX_AGE_S)
        sections = " · ".join(f"{k} {v:.2f} ms" for k, v in loop.sections_median_ms.items())
        stats = (f"ticks {loop.ticks} · overruns {loop.overruns} · jitter "
                 f"{loop.period_jitter_ms:.2f} ms  \n{sections}")
        access = self.ctx.access.summary() if self.ctx.access is not None else ""
        if access:  # connections that never entered the passcode: one counted line, never one per event
            stats += f"  \n{access}"
        log = "```\n" + "\n".join(list(self.ctx.log)[-12:]) + "\n```" if self.ctx.log else ""
        if (stats, log) != self._text:
            self._text = (stats, log)
            self.sections.content, self.log.content = stats, log

    def set_role(self, controlling: bool) -> None:
        pass
