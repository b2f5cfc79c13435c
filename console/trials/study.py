"""The study state every browser shares: participant, study session, schedule, the trial in progress.

One ``StudyContext`` per console (the app's ``study``). The Trials panels of all clients read it and the
controller's panel changes it; the UI render thread hands it every finished recording
(``recording_finished``), which turns a demo into a row of the demo index and a trial into an outcome
form pre-filled from what the console knows: the sim judge's verdict stored in the episode meta, or, on
the real robot, the operator's live phase marks. The operator confirms or corrects it
(``confirm_outcome``), and only then is the trial finished in the store and the schedule advanced.

Starting a trial is two steps so that a refused start writes nothing: ``check_begin`` says whether
(and which) trial may begin without touching the store, ``begin_trial`` opens it. A trial logs the
checkpoint it runs (``PolicyIdentity``: file name and content hash).

Thread-safe: viser runs callbacks on a thread pool and the render thread calls ``recording_finished``,
so every method holds one lock. ``version`` grows on every change, so panels redraw only when needed.
Trials layer: no viser, nothing from ``ui/`` or ``control/``; tested without a browser.
"""

from __future__ import annotations

import threading
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from console.data.episodes import open_episode
from console.data.frame import EpisodeMeta
from console.errors import UserError
from console.robot.state import Phase
from console.trials.schedule import ScheduledTrial, TrialSchedule, make_schedule
from console.trials.store import (
    BACKGROUNDS,
    FAILURE_MODES,
    TACTILE_PHASES,
    Participant,
    StudySession,
    Trial,
    TrialOutcome,
    TrialStore,
)

TRIAL_PHASES: tuple[Phase, ...] = (Phase.TOE_INSERTION, Phase.TOE_TO_HEEL, Phase.HEEL_TO_ANKLE)
"""The phases whose maximum thumb force a trial records, in TACTILE_PHASES order."""


class FinishedRecording(Protocol):
    """What the recorder hands back for one recording (``console.control.recorder.RecordingResult``)."""

    path: Path | None  # the committed file, None when discarded or failed
    frames: int
    error: str | None
    meta: EpisodeMeta | None


@dataclass(frozen=True)
class PolicyIdentity:
    """The checkpoint a trial runs: its file name and the sha256 (hex) of the file's bytes.

    ``sha256`` is "" for a policy that was not loaded from a file the console hashed."""

    name: str
    sha256: str = ""


@dataclass(frozen=True)
class TrialContext:
    """Which trial of which participant a run or recording is (recorded with its episode)."""

    participant: str
    session_id: int
    method: str  # "ours", "ACT", "teleop", ...
    variant: str
    background: str  # "known" or an unknown background's name
    trial_index: int  # 1-based within its condition
    foot_length_cm: float
    checkpoint: str = ""  # the file name of the policy the loop runs (empty for teleop)
    checkpoint_sha256: str = ""  # its content hash
    trial_id: int | None = None  # the store's row, once begun

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RunningTrial:
    """A trial begun in the store whose run (and recording) has not come back yet."""

    trial_id: int
    slot: ScheduledTrial
    context: TrialContext  # what was passed to StartAutonomous.trial / StartRecording.context


@dataclass(frozen=True)
class PendingOutcome:
    """A finished run waiting for the operator to confirm (or correct) its outcome."""

    trial_id: int
    slot: ScheduledTrial
    episode_path: str  # relative to the data root; "" when the recording failed
    outcome: TrialOutcome  # the pre-filled values
    source: str  # where the pre-fill came from: "sim judge", "phase marks", "recording"
    frames: int


def phase_maxima(phase: np.ndarray, tactile: np.ndarray) -> tuple[float | None, ...]:
    """Max thumb force (N, the larger of both thumbs) in each of TRIAL_PHASES; None where never reached.

    ``phase``: (T,) Phase values per frame; ``tactile``: (T, 2) N."""
    force = np.asarray(tactile, float).reshape(len(phase), -1).max(axis=1)
    out = []
    for p in TRIAL_PHASES:
        sel = np.asarray(phase) == int(p)
        out.append(float(force[sel].max()) if sel.any() else None)
    return tuple(out)


def phases_from_marks(n: int, marks: list[tuple[int, int]]) -> np.ndarray:
    """Per-frame phase labels from live marks ``(frame_index, phase)``: each mark holds until the next."""
    labels = np.full(n, int(Phase.APPROACH), np.int8)
    for frame, phase in sorted(marks):
        labels[max(0, frame):] = phase
    return labels


def prefill(meta_outcome: dict, maxima: tuple[float | None, ...]) -> TrialOutcome:
    """A valid TrialOutcome from the loop's episode outcome (judge verdict, how the run ended).

    The store's rules hold by construction: aborted runs are not dressing successes and carry a
    reason; a failure always has a mode from FAILURE_MODES (unknown names become ``other`` + note)."""
    ended = meta_outcome.get("ended") or {}  # console.control.outcome.RunEnd.to_json()
    trip = ended.get("trip")  # Trip.to_json(): rule, detail, force
    aborted = ended.get("reason", "completed") != "completed"
    trips = (f"{trip['rule']}: {trip['detail']}",) if trip else ()
    reason = trips[0] if trips else (ended.get("detail") or ended.get("reason", ""))
    insert = bool(meta_outcome.get("insert_success", False))
    dress = bool(meta_outcome.get("dress_success", False)) and not aborted
    failure = meta_outcome.get("failure")
    note = ""
    if dress:
        mode = "none"
    elif failure in FAILURE_MODES and failure != "none":
        mode = failure
    elif failure:
        mode, note = "other", str(failure)
    elif trip and trip.get("force"):
        mode = "excessive_force"
    else:
        mode = "other"
        if aborted:
            note = f"aborted: {reason}"
        elif "phase" in meta_outcome:
            note = f"not dressed (ended in phase {Phase(int(meta_outcome['phase'])).name.lower()})"
    return TrialOutcome(insert_success=insert, dress_success=dress, failure_mode=mode, failure_note=note,
                        aborted=aborted, abort_reason=reason if aborted else "",
                        max_tactile_n=tuple(maxima), safety_trips=trips)


class StudyContext:
    """The one shared study state of a console (see the module docstring)."""

    def __init__(self, store: TrialStore | None, data_root: Path, *, methods: tuple[str, ...] = ("ours", "ACT"),
                 backgrounds: tuple[str, ...] = BACKGROUNDS, trials_per_condition: int = 5):
        self.store = store
        self.data_root = Path(data_root)
        self.lock = threading.RLock()
        self.version = 0
        self.participant: Participant | None = None
        self.session: StudySession | None = None
        self.schedule: TrialSchedule | None = None
        self.design = (tuple(methods), tuple(backgrounds), int(trials_per_condition))
        self.running: RunningTrial | None = None
        self.pending: PendingOutcome | None = None
        self.marks: list[tuple[int, int]] = []  # (frame index in the trial's recording, Phase) live marks
        self.demos_indexed = 0

    # ---- setup ------------------------------------------------------------------------------------

    def _need_store(self) -> TrialStore:
        if self.store is None:
            raise UserError("the study log is unavailable (see System): trials cannot be logged")
        return self.store

    def _changed(self) -> None:
        self.version += 1

    def add_participant(self, p: Participant) -> Participant:
        """Enrol a participant (store rules: unique pseudonym, foot length in range) and select them."""
        with self.lock:
            self._need_store().add_participant(p)
            return self.select_participant(p.participant_id)

    def select_participant(self, participant_id: str) -> Participant:
        """Make ``participant_id`` current; the schedule is rebuilt and resumed from their logged trials."""
        with self.lock:
            store = self._need_store()
            if self.running is not None or self.pending is not None:
                raise UserError("finish the current trial (confirm its outcome) before changing participant")
            p = store.participant(participant_id)
            self.participant = p
            self._rebuild_schedule()
            self._changed()
            return p

    def start_session(self, date: str, operator: str, site: str = "", notes: str = "") -> StudySession:
        with self.lock:
            self.session = self._need_store().add_session(date, operator, site, notes)
            self._changed()
            return self.session

    def select_session(self, session_id: int) -> StudySession:
        with self.lock:
            self.session = self._need_store().session(session_id)
            self._changed()
            return self.session

    def set_design(self, methods: tuple[str, ...], backgrounds: tuple[str, ...], trials_per_condition: int) -> None:
        """The schedule's conditions; validated by building it (for the current participant, if any)."""
        with self.lock:
            if self.running is not None or self.pending is not None:
                raise UserError("finish the current trial before changing the schedule")
            make_schedule("check", 0, methods, backgrounds, trials_per_condition)
            self.design = (tuple(methods), tuple(backgrounds), int(trials_per_condition))
            if self.participant is not None:
                self._rebuild_schedule()
            self._changed()

    def _rebuild_schedule(self) -> None:
        store, pid = self._need_store(), self.participant.participant_id
        number = [q.participant_id for q in store.participants()].index(pid)
        methods, backgrounds, per = self.design
        self.schedule = make_schedule(pid, number, methods, backgrounds, per).resume(
            store.trials(participant_id=pid))

    # ---- running trials ---------------------------------------------------------------------------

    def trial_context(self) -> TrialContext | None:
        """What the next scheduled trial is, as the episode's trial metadata; None when none is due."""
        with self.lock:
            if self.participant is None or self.session is None or self.schedule is None:
                return None
            slot = self.schedule.current
            if slot is None:
                return None
            return TrialContext(participant=self.participant.participant_id, session_id=self.session.session_id,
                                method=slot.method, variant=slot.variant, background=slot.background,
                                trial_index=slot.trial_index, foot_length_cm=self.participant.foot_length_cm)

    def check_begin(self) -> ScheduledTrial:
        """The slot ``begin_trial`` would open now; a UserError says why none may begin. Writes nothing."""
        with self.lock:
            self._need_store()
            if self.participant is None:
                raise UserError("choose or add a participant first")
            if self.session is None:
                raise UserError("start or choose a study session first")
            if self.running is not None:
                raise UserError(f"trial {self.running.trial_id} is still running")
            if self.pending is not None:
                raise UserError(f"confirm the outcome of trial {self.pending.trial_id} first")
            slot = self.schedule.current if self.schedule is not None else None
            if slot is None:
                raise UserError(f"participant {self.participant.participant_id} has finished the schedule")
            return slot

    def begin_trial(self, policy: PolicyIdentity | None = None) -> TrialContext:
        """Open the next scheduled trial in the store; returns the context for StartAutonomous.trial.

        ``policy``: the checkpoint the loop runs (teleop trials log none). The schedule advances only
        when the outcome is confirmed, so an abandoned trial is run again."""
        policy = policy or PolicyIdentity("")
        with self.lock:
            store = self._need_store()
            slot = self.check_begin()
            context = self.trial_context()
            if slot.method != "teleop":
                context = replace(context, checkpoint=policy.name, checkpoint_sha256=policy.sha256)
            trial = store.begin_trial(context.participant, context.session_id, slot.method,
                                      slot.background, slot.trial_index, variant=slot.variant,
                                      checkpoint=context.checkpoint, checkpoint_sha256=context.checkpoint_sha256)
            context = replace(context, trial_id=trial.trial_id)
            self.running = RunningTrial(trial.trial_id, slot, context)
            self.marks = []
            self._changed()
            return context

    def withdraw_trial(self, trial_id: int) -> None:
        """Undo ``begin_trial`` for a start the loop refused at once: its open row is deleted, nothing stays."""
        with self.lock:
            if self.running is not None and self.running.trial_id == trial_id:
                self.running = None
                self.marks = []
            if self.store is not None:
                self.store.withdraw_trial(trial_id)
            self._changed()

    def abandon_trial(self) -> int | None:
        """Forget a trial whose run never started; it stays open in the store (reports skip open trials)
        and its slot is run again. Returns its id."""
        with self.lock:
            running, self.running = self.running, None
            self.marks = []
            self._changed()
            return running.trial_id if running else None

    def mark_phase(self, phase: Phase, frame_index: int) -> None:
        """The operator saw ``phase`` begin at ``frame_index`` of the running trial's recording."""
        with self.lock:
            if self.running is None:
                raise UserError("no trial is running: phase marks belong to a trial")
            self.marks.append((int(frame_index), int(phase)))
            self._changed()

    # ---- recordings -------------------------------------------------------------------------------

    def _relative(self, path: Path) -> str:
        try:
            return str(Path(path).relative_to(self.data_root))
        except ValueError:
            return str(path)

    def recording_finished(self, result: FinishedRecording) -> PendingOutcome | None:
        """Route one finished recording (UI render thread): index a demo, or pre-fill a trial's outcome.

        A recording that failed without metadata while a trial runs is that trial's: it becomes an
        aborted outcome with the error as its reason. Returns the new pending outcome, if any."""
        with self.lock:
            meta = result.meta
            trial_info = (meta.outcome.get("trial") or {}) if meta is not None else {}
            is_trial = meta is not None and meta.kind == "trial"
            if meta is None and result.error and self.running is not None:
                is_trial = True
            if not is_trial:
                if meta is not None and result.path is not None and self.store is not None:
                    self.store.index_demo(self._relative(result.path), result.frames, {
                        "foot_angle_deg": meta.foot_angle_deg, "motion_pattern": meta.motion_pattern,
                        "operator": meta.operator, "notes": meta.notes, "source": meta.source})
                    self.demos_indexed += 1
                    self._changed()
                return None
            running = self.running
            if running is None or trial_info.get("trial_id", running.trial_id) != running.trial_id:
                return None  # not the trial this console is running (e.g. begun before a restart)
            outcome_meta = dict(meta.outcome) if meta is not None else {}
            source = "sim judge" if "insert_success" in outcome_meta else "recording"
            maxima: tuple[float | None, ...] = (None,) * len(TACTILE_PHASES)
            if result.path is not None:
                maxima, used_marks = self._maxima(Path(result.path), "phase" not in outcome_meta)
                if used_marks:
                    source = "phase marks"
            outcome = prefill(outcome_meta, maxima)
            if result.error:
                outcome = replace(outcome, aborted=True, dress_success=False, abort_reason=result.error,
                                  failure_mode="other" if outcome.failure_mode == "none" else outcome.failure_mode)
            self.pending = PendingOutcome(running.trial_id, running.slot,
                                          self._relative(result.path) if result.path else "", outcome, source,
                                          result.frames)
            self.running = None
            self._changed()
            return self.pending

    def _maxima(self, path: Path, no_truth: bool) -> tuple[tuple[float | None, ...], bool]:
        """Per-phase tactile maxima of an episode: its phase labels, or the live marks without sim truth."""
        try:
            with open_episode(path) as ep:
                phase, tactile = ep.array("phase"), ep.array("tactile")
        except UserError:
            return (None,) * len(TACTILE_PHASES), False
        use_marks = no_truth and bool(self.marks)
        if use_marks:
            phase = phases_from_marks(len(phase), self.marks)
        return phase_maxima(phase, tactile), use_marks

    def confirm_outcome(self, outcome: TrialOutcome) -> Trial:
        """Finish the pending trial in the store with the operator's outcome and advance the schedule."""
        with self.lock:
            store = self._need_store()
            if self.pending is None:
                raise UserError("no trial is waiting for an outcome")
            trial = store.finish_trial(self.pending.trial_id, outcome,
                                       episode_path=self.pending.episode_path or None)
            self.marks = []
            if self.participant is not None:
                self._rebuild_schedule()
            self.pending = None  # last: a reader that sees no pending trial sees the advanced schedule
            self._changed()
            return trial

    def delete_demo(self, path: Path) -> Path:
        """Soft-delete a demo file and drop it from the demo index; returns where it went."""
        from console.data.episodes import soft_delete

        with self.lock:
            moved = soft_delete(Path(path))
            if self.store is not None:
                self.store.unindex_demo(self._relative(Path(path)))
            self._changed()
            return moved

    # ---- what panels show -------------------------------------------------------------------------

    def banner(self) -> str | None:
        """Participant, condition and trial k of n, for the status strip; None with no participant."""
        with self.lock:
            if self.participant is None:
                return None
            parts = [f"participant **{self.participant.participant_id}**"]
            if self.session is None:
                parts.append("no session")
            sched = self.schedule
            slot = self.running.slot if self.running else self.pending.slot if self.pending else (
                sched.current if sched else None)
            if slot is not None and sched is not None:
                k = sched.slots.index(slot) + 1 if slot in sched.slots else sched.position + 1
                parts.append(f"{slot.label} · trial {k} of {len(sched.slots)}")
                if self.running:
                    parts.append("running")
                elif self.pending:
                    parts.append("outcome to confirm")
            elif sched is not None:
                parts.append(f"schedule done ({len(sched.slots)} trials)")
            return " · ".join(parts)

    def summary(self) -> str:
        """Markdown: this participant's finished trials per condition (dress and insert successes)."""
        with self.lock:
            if self.participant is None or self.store is None:
                return "_no participant selected_"
            pid = self.participant.participant_id
            trials = self.store.trials(participant_id=pid)
        if not trials:
            return f"_{pid}: no finished trials yet_"
        rows: dict[tuple[str, str], list[Trial]] = {}
        for t in trials:
            name = f"{t.method}:{t.variant}" if t.variant else t.method
            rows.setdefault((name, t.background), []).append(t)
        lines = ["| method | background | dressed | inserted | aborted |", "|---|---|---|---|---|"]
        for (name, bg), ts in rows.items():
            n = len(ts)
            lines.append(f"| {name} | {bg} | {sum(t.outcome.dress_success for t in ts)}/{n} | "
                         f"{sum(t.outcome.insert_success for t in ts)}/{n} | {sum(t.outcome.aborted for t in ts)} |")
        total = len(trials)
        lines.append(f"\n{total} trials, {sum(t.outcome.dress_success for t in trials)} dressed")
        return "\n".join(lines)

    def schedule_markdown(self) -> str:
        """The order of condition blocks with the current position (✓ done, ▶ now, · to do)."""
        with self.lock:
            sched = self.schedule
            if sched is None:
                return "_choose a participant to see their schedule_"
            blocks: list[tuple[str, list[str]]] = []
            for i, slot in enumerate(sched.slots):
                name = f"{slot.method}:{slot.variant}" if slot.variant else slot.method
                key = f"{name} / {slot.background}"
                mark = "✓" if i < sched.position else ("▶" if i == sched.position else "·")
                if not blocks or blocks[-1][0] != key or slot.trial_index == 1:
                    blocks.append((key, []))
                blocks[-1][1].append(mark)
            lines = [f"{j}. {key} {' '.join(marks)}" for j, (key, marks) in enumerate(blocks, start=1)]
            done = min(sched.position, len(sched.slots))
            return "  \n".join([f"**{done} of {len(sched.slots)} done**", *lines])
