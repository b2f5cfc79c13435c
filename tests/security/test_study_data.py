"""Study data is the controller's: the report download and participant details (issue 15).

Both clients are admitted (raw websockets, the right passcode); the first controls, the second observes.
An observer's "Download report" builds nothing and sends nothing; the controller's is rate-limited; an
observer sees only the current participant, not the list or their outcomes. ``serve --study-observers``
(``AppOptions.study_observers``) shares both with observers.
"""

from __future__ import annotations

import pytest

import console.trials.report
from console.errors import UserError
from console.trials.store import Participant
from tests.security.conftest import PASSCODE, admit, wait_for

NONE = "—"


@pytest.fixture
def build_calls(monkeypatch):
    calls = []

    def fake_build(*args, **kwargs):
        calls.append(args)
        raise UserError("no trials to report yet")  # cheap, and the panel says so

    monkeypatch.setattr(console.trials.report, "build_report", fake_build)
    return calls


def _notifications(client) -> list[str]:
    return [f"{m['props']['title']}: {m['props']['body']}" for m in client.of_type("NotificationShowMessage")]


def _press(client, label: str) -> None:
    from viser import _messages as M

    uuid = client.wait(lambda c: c.widget("GuiButtonMessage", label), what=f"button {label!r}")
    client.send(M.GuiUpdateMessage(uuid, {"value": True}))


def _two_consoles(app):
    controller = admit(app)
    wait_for(lambda: app.roles.controller == controller.client_id)
    observer = admit(app)
    app.study.add_participant(Participant("P01", 24.0))
    app.study.add_participant(Participant("P02", 26.0))  # selected: the current participant
    return controller, observer


def test_observers_get_neither_the_report_nor_participant_details(console_factory, build_calls):
    app = console_factory(passcode=PASSCODE)
    controller, observer = _two_consoles(app)
    mine = app.ui.wait_console(controller.client_id, 30).panels["Trials"]
    theirs = app.ui.wait_console(observer.client_id, 30).panels["Trials"]
    wait_for(lambda: tuple(mine.participant.options) == (NONE, "P01", "P02"), message=lambda: mine.participant.options)
    wait_for(lambda: tuple(theirs.participant.options) == (NONE, "P02"), message=lambda: theirs.participant.options)
    # The panels render at the UI thread's pace (slow on a busy machine): wait for what they show.
    wait_for(lambda: "controller's" in theirs.summary.content and mine.summary.content
             and theirs.download.disabled, message=lambda: theirs.summary.content)
    assert "controller's" not in mine.summary.content and not mine.download.disabled

    _press(observer, "Download report")  # a raw message: the disabled button is no obstacle
    observer.wait(lambda c: any("Not allowed" in n for n in _notifications(c)), what="the refusal")
    assert build_calls == [] and not observer.of_type("FileTransferStartDownload")

    _press(controller, "Download report")
    controller.wait(lambda c: any("No report" in n for n in _notifications(c)), what="the (fake) build")
    assert len(build_calls) == 1
    _press(controller, "Download report")  # again at once: rate-limited, nothing built
    controller.wait(lambda c: any("Not yet" in n for n in _notifications(c)), what="the rate limit")
    assert len(build_calls) == 1
    controller.close()
    observer.close()


def test_study_observers_share_the_report_and_details(console_factory, build_calls):
    app = console_factory(passcode=PASSCODE, study_observers=True)
    controller, observer = _two_consoles(app)
    theirs = app.ui.wait_console(observer.client_id, 30).panels["Trials"]
    wait_for(lambda: tuple(theirs.participant.options) == (NONE, "P01", "P02"),
             message=lambda: theirs.participant.options)
    assert not theirs.download.disabled and "controller's" not in theirs.summary.content
    _press(observer, "Download report")
    observer.wait(lambda c: any("No report" in n for n in _notifications(c)), what="the (fake) build")
    assert len(build_calls) == 1
    controller.close()
    observer.close()
