"""StudyContext (console/trials/study.py): the shared study state, with a real SQLite store and real episode files.

Each recording result is what the loop's recorder hands back: a committed episode file written with
EpisodeWriter and the metadata the loop wrote (the trial context, the judge's verdict, how the run ended).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from console.control.recorder import RecordingResult
from console.data.episodes import EpisodeWriter, list_episodes, open_episode
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.robot.state import Phase
from console.trials.store import Participant, TrialOutcome, TrialStore
from console.trials.study import PolicyIdentity, StudyContext, phase_maxima, phases_from_marks, prefill

JOINTS = ["j1", "j2"]
SHA_A = "a" * 64


def write_episode(path, kind, phases, tactile, outcome=None, **meta):
    """A real episode file: one frame per phase label, tactile (T, 2) N."""
    m = EpisodeMeta(kind=kind, joint_names=JOINTS, outcome=dict(outcome or {}), **meta)
    with EpisodeWriter(path, m, compression=None) as w:
        for i, (p, f) in enumerate(zip(phases, tactile, strict=True)):
            w.append(EpisodeFrame(
                t=0.05 * i, rgb=np.zeros((4, 4, 3), np.uint8), masks=np.zeros((2, 4, 4), bool),
                depth=np.zeros((4, 4), np.float32), q=np.zeros(14, np.float32), tau=np.zeros(14, np.float32),
                tactile=np.asarray(f, np.float32), command=np.zeros(14, np.float32),
                q_all=np.zeros(2, np.float32), phase=int(p), mode="AUTONOMOUS"))
    return path, m


@pytest.fixture
def study(tmp_path):
    store = TrialStore(tmp_path / "console.sqlite")
    s = StudyContext(store, tmp_path, methods=("ours", "ACT"), backgrounds=("known", "unknown"),
                     trials_per_condition=2)
    yield s
    store.close()


def enrol(study, pid="P01", length=24.5):
    study.add_participant(Participant(pid, length, 9.5, consent=True))
    study.start_session("2026-12-13", "op1", "lab")


def trial_result(study, tmp_path, context, phases, tactile, outcome):
    folder = tmp_path / "trials" / context.participant
    folder.mkdir(parents=True, exist_ok=True)
    path, meta = write_episode(folder / f"trial_{context.trial_id}.h5", "trial", phases, tactile,
                               {"trial": context.to_json(), **outcome}, foot_length_cm=context.foot_length_cm,
                               background=context.background, source="policy")
    return RecordingResult(path, len(phases), None, meta)


def test_a_trial_runs_from_schedule_to_confirmed_outcome(study, tmp_path):
    enrol(study)
    ctx = study.trial_context()
    assert ctx.participant == "P01" and ctx.trial_index == 1 and ctx.foot_length_cm == 24.5
    first = study.schedule.current
    assert study.banner() == f"participant **P01** · {first.label} · trial 1 of 8"
    started = study.begin_trial(PolicyIdentity("ckpt_a.pt", SHA_A))
    assert started.trial_id == study.running.trial_id and started.checkpoint == "ckpt_a.pt"
    assert started.checkpoint_sha256 == SHA_A
    (row,) = study.store.open_trials()
    assert (row.method, row.checkpoint, row.checkpoint_sha256) == (first.method, "ckpt_a.pt", SHA_A)
    with pytest.raises(UserError, match="still running"):
        study.begin_trial(PolicyIdentity("ckpt_a.pt"))

    # Judge: inserted, then a heel catch in phase 3; the run ended normally.
    phases = [0, 0, 1, 1, 2, 2, 3, 3]
    tactile = [[1, 0], [2, 1], [5, 7], [6, 3], [9, 12], [4, 4], [15, 2], [3, 14]]
    result = trial_result(study, tmp_path, started, phases, tactile,
                          {"insert_success": True, "dress_success": False, "failure": "heel_catch",
                           "phase": 3, "ended": {"reason": "completed"}})
    pending = study.recording_finished(result)
    assert pending.trial_id == started.trial_id and pending.source == "sim judge"
    assert pending.episode_path == f"trials/P01/trial_{started.trial_id}.h5"
    o = pending.outcome
    assert (o.insert_success, o.dress_success, o.failure_mode, o.aborted) == (True, False, "heel_catch", False)
    assert o.max_tactile_n == (7.0, 12.0, 15.0)
    assert study.running is None and "outcome to confirm" in study.banner()
    with pytest.raises(UserError, match="confirm the outcome"):
        study.begin_trial(PolicyIdentity("ckpt_a.pt"))

    # The operator corrects the note and confirms: the store has it, the schedule moves on.
    trial = study.confirm_outcome(TrialOutcome(**{**o.__dict__, "failure_note": "heel lifted"}))
    assert trial.outcome.failure_note == "heel lifted" and trial.episode_path == pending.episode_path
    assert (trial.checkpoint, trial.checkpoint_sha256) == ("ckpt_a.pt", SHA_A)
    assert study.store.open_trials() == []
    assert study.schedule.position == 1 and study.pending is None
    assert "trial 2 of 8" in study.banner()
    assert "| 0/1 | 1/1 | 0 |" in study.summary()
    assert study.schedule_markdown().startswith("**1 of 8 done**")


def test_an_aborted_run_and_a_force_fault_are_prefilled_as_aborted(study, tmp_path):
    enrol(study)
    started = study.begin_trial(PolicyIdentity("c.pt"))
    result = trial_result(study, tmp_path, started, [0, 1, 1], [[0, 0], [3, 2], [4, 1]],
                          {"insert_success": False, "dress_success": True, "failure": None, "phase": 1,
                           "ended": {"reason": "aborted", "detail": "STOP pressed"}})
    o = study.recording_finished(result).outcome
    assert (o.aborted, o.abort_reason, o.dress_success, o.failure_mode) == (True, "STOP pressed", False, "other")
    assert o.max_tactile_n == (4.0, None, None)
    study.confirm_outcome(o)  # valid as pre-filled

    started = study.begin_trial(PolicyIdentity("c.pt"))
    result = trial_result(study, tmp_path, started, [0, 1], [[0, 0], [31, 2]],
                          {"insert_success": False, "dress_success": False, "failure": None, "phase": 1,
                           "ended": {"reason": "fault", "detail": "", "trip": {
                               "rule": "tactile_limit", "detail": "left thumb 31.0 N > 30 N", "force": True}}})
    o = study.recording_finished(result).outcome
    assert o.failure_mode == "excessive_force" and o.aborted
    assert o.safety_trips == ("tactile_limit: left thumb 31.0 N > 30 N",)
    assert study.confirm_outcome(o).outcome.safety_trips == o.safety_trips
    assert [t.outcome.aborted for t in study.store.trials(participant_id="P01")] == [True, True]


def test_without_sim_truth_the_live_phase_marks_give_the_tactile_maxima(study, tmp_path):
    enrol(study)
    started = study.begin_trial()
    with pytest.raises(UserError, match="no trial is running"):
        StudyContext(study.store, tmp_path).mark_phase(Phase.TOE_INSERTION, 0)
    study.mark_phase(Phase.TOE_INSERTION, 2)
    study.mark_phase(Phase.TOE_TO_HEEL, 4)
    # Real robot: every frame labelled APPROACH, no judge keys in the outcome.
    result = trial_result(study, tmp_path, started, [0] * 6, [[1, 0], [9, 0], [2, 3], [4, 1], [6, 8], [5, 5]],
                          {"ended": {"reason": "completed"}})
    pending = study.recording_finished(result)
    assert pending.source == "phase marks"
    assert pending.outcome.max_tactile_n == (4.0, 8.0, None)
    assert not pending.outcome.insert_success and pending.outcome.failure_mode == "other"


def test_demos_are_indexed_and_soft_deleted_and_unknown_trials_ignored(study, tmp_path):
    path, meta = write_episode(tmp_path / "demos" / "demo_1.h5", "demo", [0, 1], [[0, 0], [1, 1]],
                               foot_angle_deg=40.0, motion_pattern="alternating", operator="op1")
    assert study.recording_finished(RecordingResult(path, 2, None, meta)) is None
    (row,) = study.store.demos()
    assert row[0] == "demos/demo_1.h5" and row[2] == 2
    assert row[3]["foot_angle_deg"] == 40.0 and row[3]["motion_pattern"] == "alternating"
    moved = study.delete_demo(path)
    assert moved.parent.name == ".deleted" and moved.exists() and not path.exists()
    assert study.store.demos() == [] and list_episodes(tmp_path / "demos").complete == []
    with open_episode(moved) as ep:  # nothing destroyed
        assert ep.num_frames == 2

    # A trial recording nobody here is running (e.g. begun before a restart) changes nothing.
    enrol(study)
    stray = trial_result(study, tmp_path, replace(study.trial_context(), trial_id=99), [0], [[0, 0]], {})
    assert study.recording_finished(stray) is None and study.pending is None


def test_failed_recording_of_a_running_trial_becomes_an_aborted_outcome(study):
    enrol(study)
    study.begin_trial(PolicyIdentity("c.pt"))
    pending = study.recording_finished(RecordingResult(None, 17, "recording stopped: disk full"))
    assert pending.outcome.aborted and pending.outcome.abort_reason == "recording stopped: disk full"
    assert pending.episode_path == "" and pending.frames == 17
    assert study.confirm_outcome(pending.outcome).episode_path == ""


def test_bad_input_is_refused_whole(study, tmp_path):
    with pytest.raises(UserError, match="add a participant"):
        study.begin_trial()
    enrol(study)
    with pytest.raises(UserError, match="already exists"):
        study.add_participant(Participant("P01", 25.0, consent=True))
    with pytest.raises(UserError, match="outside 15-35 cm"):
        study.add_participant(Participant("P02", 40.0, consent=True))
    assert [p.participant_id for p in study.store.participants()] == ["P01"]
    with pytest.raises(UserError, match="unknown method"):
        study.set_design(("magic",), ("known",), 2)
    assert study.design == (("ours", "ACT"), ("known", "unknown"), 2)
    with pytest.raises(UserError, match="no trial is waiting"):
        study.confirm_outcome(TrialOutcome(True, True))
    study.begin_trial()
    with pytest.raises(UserError, match="finish the current trial"):
        study.select_participant("P01")
    assert study.abandon_trial() is not None and study.running is None
    assert study.schedule.position == 0, "an abandoned trial is run again"
    assert len(study.store.open_trials()) == 1, "it stays visibly open in the log"
    # No store (read-only data root): demos still record, trials are refused with the reason.
    bare = StudyContext(None, tmp_path)
    with pytest.raises(UserError, match="study log is unavailable"):
        bare.add_participant(Participant("P03", 25.0, consent=True))
    assert bare.banner() is None


def test_design_change_rebuilds_a_teleop_schedule_and_the_second_participant_is_counterbalanced(study):
    enrol(study)
    order_1 = [s.label for s in study.schedule.slots]
    study.add_participant(Participant("P02", 26.0, consent=True))
    order_2 = [s.label for s in study.schedule.slots]
    assert sorted(order_1) == sorted(order_2) and order_1 != order_2
    study.set_design(("teleop",), ("known",), 3)
    ctx = study.begin_trial(PolicyIdentity("ignored.pt"))
    assert ctx.method == "teleop" and ctx.checkpoint == "" and ctx.participant == "P02"
    assert ctx.checkpoint_sha256 == "" and study.store.open_trials()[0].checkpoint_sha256 == ""


def test_check_begin_refuses_with_the_reason_and_writes_nothing(study):
    with pytest.raises(UserError, match="add a participant"):
        study.check_begin()
    enrol(study)
    version = study.version
    slot = study.check_begin()
    assert slot == study.schedule.current and study.running is None and study.version == version
    assert study.store.trials(include_open=True) == [], "a check writes no row"
    started = study.begin_trial(PolicyIdentity("b.pt", SHA_A))
    with pytest.raises(UserError, match="still running"):
        study.check_begin()
    # A start the loop refused at once: the row goes, the slot is due again, nothing stays behind.
    study.withdraw_trial(started.trial_id)
    assert study.running is None and study.store.trials(include_open=True) == []
    assert study.check_begin() == slot


def test_the_trials_layer_imports_no_ui_no_control_and_no_viser():
    import ast
    from pathlib import Path

    import console.trials

    for path in Path(console.trials.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        up = [n for n in names if n.split(".")[0] == "viser" or n.startswith(
            ("console.ui", "console.app", "console.control", "console.policy", "console.perception", "console.sim"))]
        assert up == [], f"{path.name} imports upward: {up}"


def test_pure_helpers():
    assert phases_from_marks(5, [(3, 2), (1, 1)]).tolist() == [0, 1, 1, 2, 2]
    assert phase_maxima(np.array([1, 1, 3]), np.array([[1, 2], [5, 0], [2, 2]])) == (5.0, None, 2.0)
    ok = prefill({"insert_success": True, "dress_success": True, "failure": None, "phase": 4,
                  "ended": {"reason": "completed"}}, (1.0, 2.0, 3.0))
    assert (ok.dress_success, ok.failure_mode, ok.aborted) == (True, "none", False)
    odd = prefill({"failure": "new_rule"}, (None, None, None))
    assert (odd.failure_mode, odd.failure_note) == ("other", "new_rule")


def test_record_panel_lists_only_finished_demos_and_replays_in_the_live_joint_order(tmp_path):
    from console.data.episodes import partial_path
    from console.ui.record import DemoList, load_replay

    demos = tmp_path / "demos"
    write_episode(demos / "demo_a.h5", "demo", [0, 1, 2], [[0, 0], [1, 2], [3, 1]], foot_angle_deg=30.0)
    write_episode(demos / "trial_b.h5", "trial", [0], [[0, 0]])  # a trial recorded into demos/ is no demo
    partial_path(demos / "demo_c.h5").write_bytes(b"interrupted")
    listing = DemoList(demos)
    assert [s.path.name for s in listing.refresh()] == ["demo_a.h5"]
    assert listing.unfinished == 1 and "1 unfinished" in listing.markdown() and "30°" in listing.markdown()

    # The file's joints are j1, j2 (q_all zeros); the live model has j2, j0: j2 maps, j0 keeps home.
    replay = load_replay(demos / "demo_a.h5", ["j2", "j0"], np.array([0.5, 0.7]))
    assert replay.q.shape == (3, 2) and np.all(replay.q[:, 0] == 0.0) and np.all(replay.q[:, 1] == 0.7)
    assert replay.t.tolist() == pytest.approx([0.0, 0.05, 0.1]) and replay.phase.tolist() == [0, 1, 2]
