"""The gamepad bridge, server side: browser reports in, intents out, through viser's real GUI path.

A websocket viewer plays the browser: it sends the exact ``GuiUpdateMessage`` that
webassets/gamepad.js sends, into a running console; the real mapper turns it into intents that
the real control loop accepts or refuses.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from console.errors import UserError
from console.robot.gamepad import CIRCLE, CROSS, L1, TRIANGLE
from console.ui.gamepad_bridge import describe, parse_report
from console.ui.viser_private import GuiUpdateMessage, gui_uuid

NB = 17


def report(seq: int, lx=0.0, ly=0.0, pressed=(), **extra) -> str:
    raw = {"v": 1, "seq": seq, "secure": True, "api": True, "visible": True, "count": 1,
           "id": "Wireless Controller (STANDARD GAMEPAD)", "mapping": "standard",
           "axes": [lx, ly, 0.0, 0.0], "buttons": [i in pressed for i in range(NB)],
           "values": [1.0 if i in pressed else 0.0 for i in range(NB)]}
    raw.update(extra)
    return json.dumps(raw)


def test_parse_report_reads_the_script_format_and_names_bad_input():
    r = parse_report(report(3, lx=0.5, pressed=(CROSS,)))
    assert r.seq == 3 and r.secure and r.standard and r.sample is not None
    assert r.sample.axes[0] == 0.5 and r.sample.pressed(CROSS) and not r.sample.pressed(CIRCLE)
    assert parse_report(report(4, mapping="")).sample is None, "a non-standard pad moves nothing"
    assert parse_report(report(5, visible=False)).sample is None, "a hidden page moves nothing"
    assert parse_report(report(6, id="<img src=x onerror=alert(1)>")).pad_id == "img srcx onerroralert(1)"
    for bad, word in [("{", "JSON"), (json.dumps({"v": 2}), "version"), (report(1, axes=["x"]), "axes"),
                      (report(1, buttons=[1, 0]), "buttons"), (report(1).replace('"seq": 1', '"seq": "7"'), "seq"),
                      ("x" * 5000, "characters")]:
        with pytest.raises(UserError, match=word):
            parse_report(bad)


def test_describe_says_why_there_is_no_pad():
    assert "secure" in describe(parse_report(report(1, secure=False, id=None)), True)
    assert "none seen" in describe(parse_report(report(1, id=None, axes=[], buttons=[], values=[])), True)
    assert "observing" in describe(parse_report(report(1)), False)
    assert "standard" in describe(parse_report(report(1, mapping="")), True)


@pytest.fixture
def console(tmp_path):
    from console.app import AppOptions, ConsoleApp

    app = ConsoleApp(AppOptions(port=0, data=tmp_path, policy=None, environment_map=False))
    app.serve()
    viewers = []
    yield app, viewers
    app.close()
    for v in viewers:
        v.close()


def _wait(pred, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not (value := pred()):
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.01)
    return value


class Browser:
    """A viewer that registers with the console and writes its gamepad bridge's hidden input."""

    def __init__(self, app, viewers):
        from benchmarks.stream import ViewerClient

        self.app = app
        self.scripts: list[str] = []
        before = set(app.ui.clients)
        self.viewer = ViewerClient(app.port, self._seen)
        viewers.append(self.viewer)
        self.id = max(_wait(lambda: set(app.ui.clients) - before))
        panel = app.ui.clients[self.id]
        # The lead wires one bridge per client into ClientConsole; build it here until then.
        self.bridge = panel.gamepad
        self.panel = panel

    def _seen(self, m, lengths, t):
        if m.get("type") == "RunJavascriptMessage":
            self.scripts.append(m["source"])

    def send(self, text: str) -> None:
        n = self.bridge.reports
        self.viewer.send(GuiUpdateMessage(gui_uuid(self.bridge.channel), {"value": text}))
        _wait(lambda: self.bridge.reports > n)


def test_pad_jogs_toggles_records_and_observers_are_refused(console):
    app, viewers = console
    posted = []
    real_post = app.loop.post

    def spy(intent):
        result = real_post(intent)
        posted.append((intent, result))
        return result

    app.loop.post = spy
    ctrl = Browser(app, viewers)
    obs = Browser(app, viewers)
    assert app.roles.controller == ctrl.id
    _wait(lambda: any("install(" in s and gui_uuid(ctrl.bridge.channel) in s for s in ctrl.scripts))

    step = ctrl.bridge.mapper.step_m
    start = app.loop.bus.latest().thumb_tips.copy()
    seq = 0
    for _ in range(12):  # stick up, full tilt, at ~20 Hz
        seq += 1
        ctrl.send(report(seq, ly=-1.0))
        time.sleep(0.05)
    jogs = [(i, r) for i, r in posted if type(i).__name__ == "Jog"]
    assert jogs and all(r.ok for _, r in jogs)
    intent = jogs[-1][0]
    assert intent.client_id == ctrl.id and intent.jog.hand == "both" and intent.pattern.value == "parallel"
    assert intent.jog.displacement == pytest.approx([step, 0.0, 0.0]), "full tilt = one panel step per tick"

    def held_until_moved() -> bool:
        # The deadman stops a jog 0.15 s after its last report, and a starved loop may tick only once in that
        # time: keep the stick held (as the page does) until the server's state shows the hands moved.
        nonlocal seq
        seq += 1
        ctrl.send(report(seq, ly=-1.0))
        time.sleep(ctrl.bridge.period_s)  # the page's pace: the bridge drops jogs from a burst
        return app.loop.bus.latest().thumb_tips[0, 0] - start[0, 0] > 0.01

    _wait(held_until_moved, timeout=30.0)
    moved = app.loop.bus.latest().thumb_tips - start
    assert moved[1, 0] > 0.01, "parallel: both hands move forward"

    seq += 1
    ctrl.send(report(seq, ly=-1.0, pressed=(CROSS, L1)))  # Cross toggles the pattern; L1 held: left only
    assert ctrl.panel.teleop.pattern.value == "alternating"
    intent = [i for i, _ in posted if type(i).__name__ == "Jog"][-1]
    assert intent.jog.hand == "left" and intent.pattern.value == "alternating"
    seq += 1
    ctrl.send(report(seq, ly=-1.0, pressed=(CROSS, L1)))
    assert ctrl.panel.teleop.pattern.value == "alternating", "a held button fires once"

    # Circle stops, and the still-pushed stick moves nothing until it has been released.
    n = len(posted)
    for _ in range(3):
        seq += 1
        ctrl.send(report(seq, ly=-1.0, pressed=(CIRCLE,) if _ == 0 else ()))
    names = [type(i).__name__ for i, _ in posted[n:]]
    assert names == ["Stop"], names
    seq += 1
    ctrl.send(report(seq))
    seq += 1
    ctrl.send(report(seq, ly=-1.0))
    assert type(posted[-1][0]).__name__ == "Jog", "after a release the stick jogs again"
    seq += 1
    ctrl.send(report(seq))

    # Triangle starts a recording, a second press stops it.
    seq += 1
    ctrl.send(report(seq, pressed=(TRIANGLE,)))
    _wait(lambda: app.loop.bus.latest().recording.active)
    for pressed in ((), (TRIANGLE,)):
        seq += 1
        ctrl.send(report(seq, pressed=pressed))
    _wait(lambda: not app.loop.bus.latest().recording.active)

    # The observer's pad: jogs and record are refused by the loop, its STOP is accepted.
    held = _wait(lambda: (a := app.loop.bus.latest()) and app.loop.bus.wait_newer(a.tick + 3, 1.0))
    q_before = held.q_target.copy()
    n = len(posted)
    for k in range(6):
        obs.send(report(100 + k, ly=-1.0))
        time.sleep(0.05)
    obs.send(report(110, pressed=(TRIANGLE,)))
    theirs = posted[n:]
    assert theirs and all(i.client_id == obs.id and not r.ok for i, r in theirs)
    after = app.loop.bus.wait_newer(app.loop.bus.latest().tick + 3, timeout=1.0)
    assert np.abs(after.q_target - q_before).max() < 1e-9, "an observer's pad moved the robot"
    assert not after.recording.active
    obs.send(report(111))
    obs.send(report(112, pressed=(CIRCLE,)))
    assert type(posted[-1][0]).__name__ == "Stop" and posted[-1][1].ok, "STOP works for everyone"
    assert "observing" in obs.bridge.status.content


def test_stale_and_garbage_reports_are_ignored(console):
    app, viewers = console
    b = Browser(app, viewers)
    b.send(report(5))
    n = b.bridge.reports
    b.viewer.send(GuiUpdateMessage(gui_uuid(b.bridge.channel), {"value": report(4, ly=-1.0)}))
    b.viewer.send(GuiUpdateMessage(gui_uuid(b.bridge.channel), {"value": "not json"}))
    b.send(report(6))
    assert b.bridge.reports == n + 1, "the older report and the garbage were dropped"
    assert b.bridge.last_report.seq == 6
    _wait(lambda: any("gamepad report is not JSON" in line for line in app.ui.ctx.log))
