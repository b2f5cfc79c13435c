"""Record and Trials panels in a real browser, one console and two page loads.

The controller records a 20-tick demo while jogging (R to start, auto-stop), sees it in the list and
replays it, discards a second take, enrols a participant, starts a session, runs a teleop trial with a
live phase mark, corrects the pre-filled outcome form and confirms it, deletes the demo through the
modal and downloads the report zip. An observer then sees the same study state with the actuation
widgets disabled, and its R is refused. Everything is asserted server-side (files on disk, study log)."""

from __future__ import annotations

import threading
import zipfile

import numpy as np
import pytest

from console.data.episodes import list_episodes, open_episode
from tests.e2e.conftest import wait_for

pytestmark = pytest.mark.e2e


def field(page, label: str):
    """viser's <label> does not point at the Mantine input (notes/e2e.md §8.3)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']"
                        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input")


def fill(page, label: str, text: str, handle, expected) -> None:
    """Type into a field until the server holds the value: under load a fill typed right after another
    (or while its folder opens) is now and then not sent, so it is typed again."""
    for _ in range(3):
        field(page, label).fill(text)
        try:
            wait_for(lambda: handle.value == expected, timeout=5)
            return
        except AssertionError:
            continue
    raise AssertionError(f"{label}: the server has {handle.value!r}, typed {text!r}")


class Wiring:
    """Until the app builds the Record and Trials tabs itself (``app.study`` exists), do what it will do:
    one StudyContext for the console, the two panels per client, a thread that updates them like the
    UI render thread and hands the loop's finished recordings to the study state."""

    def __init__(self, app):
        from console.trials.study import StudyContext

        self.app = app
        self.native = hasattr(app, "study")
        self.panels: dict[int, dict] = {}
        self.errors: list[str] = []
        self.halt = threading.Event()
        if self.native:
            return
        app.study = StudyContext(app.store, app.data_root)
        app.trial_banner = app.study.banner
        app.server.on_client_connect(self._connect)
        threading.Thread(target=self._run, daemon=True).start()

    def _connect(self, client) -> None:
        from console.ui.record import RecordPanel
        from console.ui.trials import TrialsPanel

        ctx = self.app.ui.ctx
        tabs = client.gui.add_tab_group()
        with tabs.add_tab("Record", icon="player-record"):
            record = RecordPanel(ctx, client)
        with tabs.add_tab("Trials", icon="clipboard-list"):
            trials = TrialsPanel(ctx, client)
        self.panels[client.client_id] = {"Record": record, "Trials": trials, "role": None}

    def _run(self) -> None:
        import queue

        while not self.halt.wait(0.05):
            while True:
                try:
                    self.app.study.recording_finished(self.app.loop.finished_recordings.get_nowait())
                except queue.Empty:
                    break
            snap = self.app.loop.bus.latest()
            if snap is None:
                continue
            for cid, entry in list(self.panels.items()):
                role = snap.controller_id == cid
                try:
                    for name in ("Record", "Trials"):
                        if role != entry["role"]:
                            entry[name].set_role(role)
                        entry[name].update(snap)
                except Exception as err:  # like the render thread: log and go on
                    self.errors.append(f"{type(err).__name__}: {err}")
                entry["role"] = role

    def panels_of(self, client_id: int) -> dict:
        if self.native:
            return wait_for(lambda: getattr(self.app.ui.clients.get(client_id), "panels", None),
                            message=lambda: "the console never built this client's panels")
        return wait_for(lambda: self.panels.get(client_id), message=lambda: "panels never built")


def test_record_a_demo_by_jogging_then_log_a_teleop_trial(console_factory, open_page):
    app = console_factory()
    wiring = Wiring(app)
    try:
        page = open_page(app)
        _record_and_trial(app, page, wiring.panels_of(page.client_id))
        _observer_sees_but_cannot_record(app, open_page(app), wiring)
        assert wiring.errors == []
    finally:
        wiring.halt.set()


def _record_and_trial(app, page, panels):
    record, trials = panels["Record"], panels["Trials"]
    bus = app.loop.bus

    # ---- a 20-tick demo, started with the R hotkey while jogging from the Teleop tab ---------------
    page.get_by_role("tab", name="Record").click()
    fill(page, "Auto-stop (ticks)", "20", record.auto_stop, 20)
    fill(page, "Foot angle (deg)", "35", record.angle, 35)
    page.get_by_role("tab", name="Teleop").click()
    start = bus.latest().thumb_tips.copy()
    button = page.get_by_role("button", name="+X  (I)")
    button.hover()
    page.mouse.down()  # jog first, then start the recording with R while the hands move
    try:
        wait_for(lambda: bus.latest().thumb_tips[0, 0] - start[0, 0] > 0.005, timeout=15,
                 message=lambda: bus.latest().message)
        page.keyboard.press("r")
        wait_for(lambda: bus.latest().recording.last_saved is not None, timeout=20,
                 message=lambda: f"{bus.latest().recording}, {bus.latest().message}")
    finally:
        page.mouse.up()
    demo = app.data_root / "demos" / bus.latest().recording.last_saved.split("/")[-1]
    with open_episode(demo) as ep:
        assert ep.num_frames == 20 and ep.meta.kind == "demo" and ep.meta.foot_angle_deg == 35.0
        q_all = ep.array("q_all")
    assert np.abs(q_all[-1] - q_all[0]).max() > 1e-3, f"the jog moved no arm while recording: {bus.latest().safety}"
    wait_for(lambda: [r[0] for r in app.store.demos()] == [f"demos/{demo.name}"], message=app.store.demos)

    page.get_by_role("tab", name="Record").click()
    page.get_by_text(demo.stem).first.wait_for()
    # The list's text can reach the page before the refresh picks the new demo: wait for the server's choice.
    wait_for(lambda: record.choice.value == demo.name, message=lambda: f"Demo dropdown shows {record.choice.value!r}")
    page.get_by_role("button", name="Replay in 3D").click()
    wait_for(lambda: record._replay is not None and len(record._replay.q) == 20)
    assert np.allclose(record._replay.q[-1], q_all[-1], atol=1e-6), "the ghost follows the episode's q_all"

    # A second take, kept by nobody: Discard right after the auto-stop moves it aside, no dialog.
    page.mouse.click(640, 700)
    page.keyboard.press("r")
    wait_for(lambda: bus.latest().recording.last_saved not in (None, str(demo)), timeout=20,
             message=lambda: f"{bus.latest().recording}, {bus.latest().message}")
    second = app.data_root / "demos" / bus.latest().recording.last_saved.split("/")[-1]
    wait_for(lambda: record.choice.value == second.name)
    page.get_by_role("button", name="Discard").click()
    wait_for(lambda: not second.exists() and (app.data_root / "demos" / ".deleted" / second.name).exists())
    wait_for(lambda: [s.path.name for s in record.demos.items] == [demo.name])
    assert [r[0] for r in app.store.demos()] == [f"demos/{demo.name}"]

    # ---- participant, session, a teleop schedule ---------------------------------------------------
    page.get_by_role("tab", name="Trials").click()
    page.get_by_text("New participant").click()
    fill(page, "Pseudonym", "P07", trials.p_id, "P07")
    fill(page, "Foot length (cm)", "24.5", trials.p_length, 24.5)
    field(page, "Consent recorded").check()
    wait_for(lambda: trials.p_consent.value)
    page.get_by_role("button", name="Add participant").click()
    wait_for(lambda: app.study.participant is not None, message=lambda: list(app.ui.ctx.log)[-3:])
    assert app.store.participant("P07").foot_length_cm == 24.5
    page.get_by_text("New session").click()
    fill(page, "Session operator", "op1", trials.s_operator, "op1")
    page.get_by_role("button", name="Start session").click()
    wait_for(lambda: app.study.session is not None, message=lambda: list(app.ui.ctx.log)[-3:])
    page.get_by_text("Design").click()
    fill(page, "Methods", "teleop", trials.d_methods, "teleop")
    fill(page, "Backgrounds", "known", trials.d_backgrounds, "known")
    fill(page, "Trials per condition", "2", trials.d_per, 2)
    page.get_by_role("button", name="Apply schedule").click()
    wait_for(lambda: app.study.design == (("teleop",), ("known",), 2))
    page.get_by_text("trial 1 of 2").first.wait_for()  # the banner, always on screen

    # ---- the teleop trial: start, mark a phase with the hotkey, finish -----------------------------
    page.get_by_role("button", name="Start teleop trial").click()
    wait_for(lambda: bus.latest().recording.active and app.study.running is not None,
             message=lambda: bus.latest().message)
    trial_id = app.study.running.trial_id
    wait_for(lambda: bus.latest().recording.ticks >= 5)
    page.mouse.click(640, 700)  # focus the page, not a text field, so hotkeys fire
    page.keyboard.press("m")
    wait_for(lambda: app.study.marks and app.study.marks[0][1] == 1, message=lambda: app.study.marks)
    page.get_by_role("button", name="Finish teleop trial").click()
    wait_for(lambda: app.study.pending is not None, timeout=15, message=lambda: bus.latest().message)
    pending = app.study.pending
    assert pending.trial_id == trial_id and pending.source == "sim judge"
    assert not pending.outcome.dress_success and pending.outcome.failure_mode == "other"

    # ---- the operator corrects the form and confirms ----------------------------------------------
    field(page, "Failure note").wait_for()
    fill(page, "Failure note", "sock not reached (short test run)", trials.o_note, "sock not reached (short test run)")
    page.get_by_role("button", name="Confirm outcome").click()
    wait_for(lambda: app.study.pending is None, message=lambda: list(app.ui.ctx.log)[-3:])
    (trial,) = app.store.trials(participant_id="P07")
    assert trial.trial_id == trial_id and trial.method == "teleop" and trial.background == "known"
    assert trial.outcome.failure_note == "sock not reached (short test run)" and not trial.outcome.dress_success
    episode = app.data_root / trial.episode_path
    with open_episode(episode) as ep:
        assert ep.meta.kind == "trial" and ep.num_frames >= 5
    assert episode.name not in [s.path.name for s in record.demos.items], "a trial is not listed as a demo"
    assert list_episodes(app.data_root / "demos").unfinished == []
    assert app.study.schedule.position == 1
    page.get_by_role("tab", name="Record").click()
    page.get_by_role("button", name="Discard").click()  # the last file saved is a trial: not a take
    page.get_by_text("Nothing to discard").first.wait_for()
    assert episode.exists()
    page.get_by_text("trial 2 of 2").filter(visible=True).first.wait_for()  # the status strip's banner

    # ---- delete asks once; the report comes down as one zip ------------------------------------------
    page.get_by_role("button", name="Delete…").click()
    page.get_by_role("button", name="Delete", exact=True).click()
    wait_for(lambda: (app.data_root / "demos" / ".deleted" / demo.name).exists() and app.store.demos() == [])
    page.get_by_role("tab", name="Trials").click()
    with page.expect_download(timeout=60_000) as download:
        page.get_by_role("button", name="Download report").click()
    with zipfile.ZipFile(download.value.path()) as z:
        assert {"report.md", "trials.csv", "participants.csv"} <= set(z.namelist())
        assert "P07" in z.read("trials.csv").decode()


def _observer_sees_but_cannot_record(app, observer, wiring):
    panels = wiring.panels_of(observer.client_id)
    wait_for(lambda: panels["Trials"]._version == app.study.version, message=lambda: wiring.errors[-3:])
    assert app.roles.controller != observer.client_id
    observer.get_by_role("tab", name="Trials").click()
    observer.get_by_text("trial 2 of 2").first.wait_for()  # the same study state
    assert observer.get_by_role("button", name="Start teleop trial").is_disabled()
    observer.get_by_role("tab", name="Record").click()
    assert observer.get_by_role("button", name="Start recording (R)").is_disabled()
    wait_for(lambda: panels["Record"].demos.items == [], message=lambda: panels["Record"].demos.items)
    tick = app.loop.bus.latest().tick
    observer.mouse.click(640, 700)
    observer.keyboard.press("r")  # the hotkey reaches the server; the loop refuses it
    observer.get_by_text("you are observing").first.wait_for()
    after = app.loop.bus.wait_newer(tick + 4, timeout=10.0)
    assert not after.recording.active
