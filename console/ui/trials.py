"""Trials panel: participant and study session, the counterbalanced schedule, running a trial, the outcome
form, live phase marks, a live summary and the report download.

All state lives in the shared ``StudyContext`` (``services.study``); every client's panel redraws from
it when its ``version`` changes, so two browsers always show the same participant, schedule and form.
Writing (participants, sessions, schedule, starting a trial, marks, confirming) is the controller's:
the widgets are disabled for observers and every callback checks the client id. Store errors
(duplicate id, foot length out of range, ...) are notifications to the client that caused them.

"Start trial" goes through the one start path of console/ui/trial_start.py (the Run panel uses it too):
role and preconditions are checked before the trial is written. A trial of method ``teleop`` is
recorded with StartRecording (meta ``kind="trial"``) and ended with "Finish teleop trial"; any other
method runs the policy the loop has loaded (logged by name and content hash) with
StartAutonomous(trial=...), whose recording the loop ends with the run. Either way the outcome form
opens pre-filled when the recording comes back, and the schedule advances once the operator confirms it.
"""

from __future__ import annotations

import io
import tempfile
import time
import zipfile
from pathlib import Path

import viser

from console.control import intents as I
from console.control.snapshot import Snapshot
from console.errors import UserError
from console.robot.state import Phase
from console.trials.store import (
    BACKGROUNDS,
    FAILURE_MODES,
    SKIN_TONES,
    TACTILE_PHASES,
    Participant,
    TrialOutcome,
)
from console.ui.context import UiContext
from console.ui.trial_start import start_run

NONE = "—"
NO_TONE = "not recorded"
MARK_PHASES = {"toe in": Phase.TOE_INSERTION, "toe→heel": Phase.TOE_TO_HEEL, "heel→ankle": Phase.HEEL_TO_ANKLE,
               "done": Phase.DONE}
MARK_KEY = "M"  # next phase; digits 1-2 select prompt objects, WASDQE/arrows move the viewer
MARK_DEBOUNCE_S = 0.5  # a held key auto-repeats: one mark per half second


def parse_force(label: str, text: str) -> float | None:
    """A max-force field: empty means not measured; otherwise newtons >= 0."""
    text = text.strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"max tactile ({label}) must be a number of newtons or empty, got {text!r}") from None
    if value < 0:
        raise UserError(f"max tactile ({label}) cannot be negative")
    return value


def parse_list(name: str, text: str) -> tuple[str, ...]:
    items = tuple(x.strip() for x in text.split(",") if x.strip())
    if not items:
        raise UserError(f"list at least one {name} (comma-separated)")
    return items


class TrialsPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle):
        self.ctx, self.client = ctx, client
        self.study = ctx.services.study
        g = client.gui
        self.header = g.add_markdown("")
        with g.add_folder("Participant", expand_by_default=True):
            self.participant = g.add_dropdown("Participant", [NONE], initial_value=NONE)
            with g.add_folder("New participant", expand_by_default=False):
                self.p_id = g.add_text("Pseudonym", "", hint="letters, digits, - or _; never a name")
                self.p_length = g.add_number("Foot length (cm)", 25.0, min=15.0, max=35.0, step=0.1)
                self.p_width = g.add_number("Foot width (cm)", 0.0, min=0.0, max=20.0, step=0.1,
                                            hint="0 = not measured")
                self.p_ankle = g.add_text("Ankle flexibility", "")
                self.p_tone = g.add_dropdown("Skin tone (Fitzpatrick)", [NO_TONE, *[t for t in SKIN_TONES if t]],
                                             initial_value=NO_TONE)
                self.p_consent = g.add_checkbox("Consent recorded", False)
                self.p_notes = g.add_text("Participant notes", "")
                self.p_add = g.add_button("Add participant", icon="user-plus")
        with g.add_folder("Session", expand_by_default=True):
            self.session = g.add_dropdown("Session", [NONE], initial_value=NONE)
            with g.add_folder("New session", expand_by_default=False):
                self.s_date = g.add_text("Date", time.strftime("%Y-%m-%d"))
                self.s_operator = g.add_text("Session operator", "")
                self.s_site = g.add_text("Site", "")
                self.s_add = g.add_button("Start session", icon="calendar-plus")
        with g.add_folder("Schedule", expand_by_default=True):
            methods, backgrounds, per = self.study.design
            with g.add_folder("Design", expand_by_default=False):
                self.d_methods = g.add_text("Methods", ",".join(methods),
                                            hint="ours, ablation:<variant>, ACT, DP, teleop")
                self.d_backgrounds = g.add_text("Backgrounds", ",".join(backgrounds),
                                                hint=", ".join(BACKGROUNDS))
                self.d_per = g.add_number("Trials per condition", per, min=1, max=50, step=1)
                self.d_apply = g.add_button("Apply schedule", icon="list-numbers")
            self.schedule = g.add_markdown("")
        with g.add_folder("Run", expand_by_default=True):
            self.next = g.add_markdown("")
            self.run = g.add_button("Start trial", icon="player-play", color="green")
            self.finish = g.add_button("Finish teleop trial", icon="player-stop", visible=False)
            self.abandon = g.add_button("Abandon trial (never started)", icon="x", visible=False, color="gray",
                                        hint="the trial stays open in the log and this slot is run again")
            self.marks = g.add_button_group(f"Mark phase ({MARK_KEY} = next)", tuple(MARK_PHASES))
            self.marks_text = g.add_markdown("")
        with g.add_folder("Outcome", expand_by_default=True, visible=False) as self.outcome_folder:
            self.o_title = g.add_markdown("")
            self.o_insert = g.add_checkbox("Insert success", False)
            self.o_dress = g.add_checkbox("Dress success", False)
            self.o_failure = g.add_dropdown("Failure mode", FAILURE_MODES, initial_value="none")
            self.o_note = g.add_text("Failure note", "")
            self.o_aborted = g.add_checkbox("Aborted", False)
            self.o_reason = g.add_text("Abort reason", "")
            self.o_tactile = [g.add_text(f"Max tactile {p.replace('_', ' ')} (N)", "") for p in TACTILE_PHASES]
            self.o_confirm = g.add_button("Confirm outcome", icon="check", color="green")
        with g.add_folder("Summary", expand_by_default=True):
            self.summary = g.add_markdown("")
            self.download = g.add_button("Download report", icon="download",
                                         hint="tables, statistics, figures and CSV of the whole study log (zip)")
        self._writers = [self.participant, self.p_add, self.session, self.s_add, self.d_apply, self.run,
                         self.finish, self.abandon, self.o_confirm]
        self._controlling = False
        self._version = -1
        self._form_for: int | None = None
        self._setting = False  # True while the server itself sets dropdown values

        self.participant.on_update(self._on_participant)
        self.session.on_update(self._on_session)
        self.p_add.on_click(lambda e: self._guard(e, self.add_participant))
        self.s_add.on_click(lambda e: self._guard(e, self.start_session))
        self.d_apply.on_click(lambda e: self._guard(e, self.apply_design))
        self.run.on_click(lambda e: self._guard(e, lambda: start_run(ctx, e.client, e.client_id, scheduled=True)))
        self.finish.on_click(lambda e: self._guard(e, lambda: self.finish_teleop(e.client_id)))
        self.abandon.on_click(lambda e: self._guard(e, self.abandon_trial))
        self.o_confirm.on_click(lambda e: self._guard(e, self.confirm))
        self.download.on_click(lambda e: self.send_report(e.client_id))
        self.marks.on_click(lambda e: self._guard(e, lambda: self.mark(e.client_id, MARK_PHASES[self.marks.value])))
        g.add_command("Mark next phase", hotkey=MARK_KEY, description="the next dressing phase began now "
                      "(real-robot trials)").on_trigger(lambda e: self._guard(e, lambda: self.mark(e.client_id)))
        self._last_mark = 0.0

    # ---- guarded actions --------------------------------------------------------------------------

    def _guard(self, event, action) -> None:
        """Run a writing action for the controller only; a UserError becomes a notification."""
        if not self.ctx.controls(event.client_id):
            self.ctx.notify(self.client, "Not allowed", "you are observing: request control first", "red")
            return
        try:
            action()
        except UserError as err:
            self.ctx.notify(self.client, "Not done", str(err), "red")

    def _on_participant(self, event) -> None:
        if self._setting or event.client is None or self.participant.value == NONE:
            return
        self._guard(event, lambda: self.study.select_participant(self.participant.value))
        self._version = -1  # redraw: reverts the dropdown if the choice was refused

    def _on_session(self, event) -> None:
        if self._setting or event.client is None or self.session.value == NONE:
            return
        self._guard(event, lambda: self.study.select_session(int(self.session.value.split()[0].lstrip("#"))))
        self._version = -1

    def add_participant(self) -> None:
        width = float(self.p_width.value)
        p = Participant(self.p_id.value.strip(), float(self.p_length.value), width if width > 0 else None,
                        self.p_ankle.value.strip(), "" if self.p_tone.value == NO_TONE else self.p_tone.value,
                        bool(self.p_consent.value), self.p_notes.value.strip())
        self.study.add_participant(p)
        self.p_id.value = ""
        self.ctx.notify(self.client, "Participant added", f"{p.participant_id} ({p.foot_length_cm:g} cm) selected")

    def start_session(self) -> None:
        s = self.study.start_session(self.s_date.value.strip(), self.s_operator.value, self.s_site.value.strip())
        self.ctx.notify(self.client, "Session started", f"#{s.session_id} {s.date} {s.operator}")

    def apply_design(self) -> None:
        self.study.set_design(parse_list("method", self.d_methods.value),
                              parse_list("background", self.d_backgrounds.value), int(self.d_per.value))

    def _why_no_trial(self) -> str:
        try:
            self.study.check_begin()
        except UserError as err:
            return str(err)
        return "a trial is due"

    def finish_teleop(self, client_id: int | None) -> None:
        if self.study.running is None:
            raise UserError("no trial is running")
        self.ctx.post(self.client, I.StopRecording(client_id))

    def abandon_trial(self) -> None:
        snap = self.ctx.latest()
        if snap is not None and (snap.recording.active or snap.autonomy.active):
            raise UserError("the trial is running: STOP it (the outcome form follows) instead of abandoning")
        trial_id = self.study.abandon_trial()
        if trial_id is not None:
            self.ctx.notify(self.client, "Trial abandoned", f"trial {trial_id} stays open in the log")

    def mark(self, client_id: int | None, phase: Phase | None = None) -> None:
        """Mark a phase change now: kept for the outcome's tactile maxima and sent to the loop, which
        labels the recorded frames with it when the robot has no sim truth. ``None``: the next phase."""
        if phase is None:
            if time.monotonic() - self._last_mark < MARK_DEBOUNCE_S:
                return
            last = self.study.marks[-1][1] if self.study.marks else int(Phase.APPROACH)
            phase = Phase(min(last + 1, int(Phase.DONE)))
        self._last_mark = time.monotonic()
        snap = self.ctx.latest()
        frame = snap.recording.ticks if snap is not None and snap.recording.active else 0
        self.study.mark_phase(phase, frame)
        self.ctx.post(self.client, I.MarkPhase(client_id, int(phase)))

    def form_outcome(self) -> TrialOutcome:
        pending = self.study.pending
        if pending is None:
            raise UserError("no trial is waiting for an outcome")
        maxima = tuple(parse_force(p, w.value) for p, w in zip(TACTILE_PHASES, self.o_tactile, strict=True))
        return TrialOutcome(
            insert_success=bool(self.o_insert.value), dress_success=bool(self.o_dress.value),
            failure_mode=str(self.o_failure.value), failure_note=self.o_note.value.strip(),
            aborted=bool(self.o_aborted.value), abort_reason=self.o_reason.value.strip(),
            max_tactile_n=maxima, safety_trips=pending.outcome.safety_trips)

    def confirm(self) -> None:
        trial = self.study.confirm_outcome(self.form_outcome())
        result = "dressed" if trial.outcome.dress_success else f"not dressed ({trial.outcome.failure_mode})"
        self.ctx.notify(self.client, f"Trial {trial.trial_id} logged", result, "green")

    def send_report(self, client_id: int | None) -> None:
        """The report is the controller's (or everyone's with --study-observers), one build per 20 s."""
        if not self.ctx.may_read_study(client_id):
            self.ctx.notify(self.client, "Not allowed", "the report is the controller's: request control first", "red")
            return
        with self.ctx.report_limit.slot() as wait:
            if wait:
                self.ctx.notify(self.client, "Not yet", f"a report was just built: try again in {wait:.0f} s", "red")
                return
            self._send_report()

    def _send_report(self) -> None:
        """Build the report of the whole study log into a temporary folder and send it as one zip."""
        from console.trials.report import build_report

        store = self.study.store
        if store is None:
            self.ctx.notify(self.client, "No report", "the study log is unavailable", "red")
            return
        self.ctx.notify(self.client, "Building report", "tables, statistics and figures…")
        try:
            with tempfile.TemporaryDirectory(prefix="report-") as tmp:
                files = build_report(store, Path(tmp) / "report", data_root=self.study.data_root,
                                     progress=self.ctx.write_log)
                buf = io.BytesIO()
                with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
                    for path in files.all:
                        z.write(path, path.relative_to(files.out_dir))
        except UserError as err:
            self.ctx.notify(self.client, "No report", str(err), "red")
            return
        self.client.send_file_download(f"report_{time.strftime('%Y%m%d_%H%M%S')}.zip", buf.getvalue(),
                                       save_immediately=True)

    # ---- the render thread ------------------------------------------------------------------------

    def set_role(self, controlling: bool) -> None:
        self._controlling = controlling
        self.download.disabled = not (controlling or self.ctx.study_observers)
        self._version = -1  # redraw: participant details are the controller's (or --study-observers)
        for w in self._writers:
            w.disabled = not controlling
        self.marks.visible = controlling  # viser cannot disable a button group

    def update(self, snap: Snapshot) -> None:
        study = self.study
        if study.version == self._version:
            return
        with study.lock:  # one consistent view of the shared state
            self._version = study.version
            self._redraw(study)

    def _redraw(self, study) -> None:
        store = study.store
        if store is None:
            self.header.content = "**study log unavailable** (see System): demos record, trials cannot be logged"
        else:
            self.header.content = study.banner() or "_choose or add a participant, then start a session_"
        self._setting = True
        try:
            ids = [p.participant_id for p in store.participants()] if store else []
            if not (self._controlling or self.ctx.study_observers):  # an observer sees only who is on now
                ids = [study.participant.participant_id] if study.participant else []
            self._set_options(self.participant, [NONE, *ids],
                              study.participant.participant_id if study.participant else NONE)
            sessions = [f"#{s.session_id} {s.date} {s.operator}" + (f" @{s.site}" if s.site else "")
                        for s in (store.sessions() if store else [])]
            current = next((x for x in sessions if study.session and x.startswith(f"#{study.session.session_id} ")),
                           NONE)
            self._set_options(self.session, [NONE, *sessions], current)
        finally:
            self._setting = False
        self.schedule.content = study.schedule_markdown()
        running, pending = study.running, study.pending
        nxt = study.trial_context()
        if running is not None:
            self.next.content = f"**running:** trial {running.trial_id} · {running.slot.label}"
        elif pending is not None:
            self.next.content = f"**confirm the outcome** of trial {pending.trial_id} below"
        elif nxt is not None:
            name = f"{nxt.method}:{nxt.variant}" if nxt.variant else nxt.method
            self.next.content = f"**next:** {name} / {nxt.background} #{nxt.trial_index}"
        else:
            self.next.content = f"_{self._why_no_trial()}_"
        teleop = (running.slot.method if running else nxt.method if nxt else "") == "teleop"
        self.run.label = "Start teleop trial" if teleop else "Start autonomous trial"
        self.run.visible = running is None and pending is None
        self.finish.visible = running is not None and running.slot.method == "teleop"
        self.abandon.visible = running is not None
        self.marks_text.content = ("marks: " + ", ".join(f"{Phase(p).name.lower()} @ {f}" for f, p in study.marks)
                                   if study.marks else "")
        self.outcome_folder.visible = pending is not None
        if pending is not None and pending.trial_id != self._form_for:
            self._form_for = pending.trial_id
            o = pending.outcome
            self.o_title.content = (f"**Trial {pending.trial_id}** · {pending.slot.label} · {pending.frames} ticks · "
                                    f"pre-filled from the {pending.source}: confirm or correct")
            self.o_insert.value, self.o_dress.value = o.insert_success, o.dress_success
            self.o_failure.value, self.o_note.value = o.failure_mode, o.failure_note
            self.o_aborted.value, self.o_reason.value = o.aborted, o.abort_reason
            for w, v in zip(self.o_tactile, o.max_tactile_n, strict=True):
                w.value = "" if v is None else f"{v:.1f}"
        elif pending is None:
            self._form_for = None
        self.summary.content = (study.summary() if self._controlling or self.ctx.study_observers
                                else "_participant details are the controller's_")

    @staticmethod
    def _set_options(dropdown, options: list[str], value: str) -> None:
        if tuple(dropdown.options) != tuple(options):
            dropdown.options = options
        if dropdown.value != value:
            dropdown.value = value
