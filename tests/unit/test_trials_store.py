"""The study log: schema and migrations, participants, two-step trials, and bad input refused whole."""

from __future__ import annotations

import sqlite3

import pytest

from console.errors import UserError
from console.trials.store import MIGRATIONS, Participant, TrialOutcome, TrialStore
from tests.fixtures.fs import readonly_folder

OK = TrialOutcome(insert_success=True, dress_success=True, max_tactile_n=(19.0, 21.0, 22.0))
FAIL = TrialOutcome(
    insert_success=True, dress_success=False, failure_mode="heel_catch", failure_note="lifted early"
)


@pytest.fixture
def store(tmp_path):
    s = TrialStore(tmp_path / "console.sqlite")
    s.add_participant(Participant("P01", 24.5, 9.5, "normal", "III", consent=True))
    yield s
    s.close()


def counts(store):
    db = store._db
    return tuple(
        db.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in ("participants", "trials", "demos")
    )


def test_schema_is_migrated_once_in_wal_with_foreign_keys(tmp_path):
    path = tmp_path / "console.sqlite"
    with TrialStore(path) as s:
        assert s.schema_version == len(MIGRATIONS)
        assert s._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert s._db.execute("PRAGMA foreign_keys").fetchone()[0] == 1
        s.add_participant(Participant("P09", 25.0, consent=True))
    with TrialStore(path) as s:  # reopening keeps the data and does not migrate again
        assert s.schema_version == len(MIGRATIONS)
        assert [p.participant_id for p in s.participants()] == ["P09"]
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {len(MIGRATIONS) + 1}")
    db.close()
    with pytest.raises(UserError, match="newer console"):
        TrialStore(path)
    (tmp_path / "junk.sqlite").write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(UserError, match="not a usable study database"):
        TrialStore(tmp_path / "junk.sqlite")


def test_participants_round_trip_and_bad_ones_change_nothing(store):
    assert store.participant("P01") == Participant("P01", 24.5, 9.5, "normal", "III", True, "")
    before = counts(store)
    for bad, message in [
        (Participant("P01", 25.0, consent=True), "participant P01 already exists"),
        (Participant("P02", 14.9, consent=True), "foot length 14.9 cm is outside 15-35 cm"),
        (Participant("P02", 35.5, consent=True), "foot length 35.5 cm is outside 15-35 cm"),
        (Participant("Alice Smith", 24.0, consent=True), "must be a pseudonym"),
        (Participant("P02", 24.0, skin_tone="pale"), "skin tone 'pale' is not one of"),
        (Participant("P02", float("nan")), "must be a finite number"),
    ]:
        with pytest.raises(UserError, match=message) as err:
            store.add_participant(bad)
        assert "\n" not in str(err.value)
    assert counts(store) == before
    assert store.participant("P01").foot_length_cm == 24.5
    store.update_participant(Participant("P01", 24.0, consent=True))
    assert store.participant("P01").foot_length_cm == 24.0
    with pytest.raises(UserError, match="no participant P77"):
        store.participant("P77")


def test_two_step_trial_is_visibly_open_until_finished(store):
    sess = store.add_session("2026-12-13", "op1", "lab A")
    t = store.begin_trial("P01", sess.session_id, "ours", "known", 1, checkpoint="m.pt", started_unix=100.0)
    assert t.is_open and t.outcome is None and t.ended_unix is None
    assert store.open_trials() == [t]
    assert store.trials() == []
    assert store.trials(include_open=True) == [t]
    # The schema itself refuses a half-written outcome, whatever code tries it.
    with pytest.raises(sqlite3.IntegrityError):
        store._db.execute("UPDATE trials SET dress_success = 1 WHERE trial_id = ?", (t.trial_id,))
    done = store.finish_trial(t.trial_id, FAIL, ended_unix=130.0, episode_path="trials/P01/t1.h5")
    assert not done.is_open and done.outcome == FAIL and done.ended_unix == 130.0
    assert done.episode_path == "trials/P01/t1.h5"
    assert store.open_trials() == [] and store.trials() == [done]
    with pytest.raises(UserError, match="already has an outcome"):
        store.finish_trial(t.trial_id, OK)
    fixed = store.amend_outcome(t.trial_id, OK)
    assert fixed.outcome == OK
    one = store.log_trial(
        "P01", sess.session_id, "ACT", "unknown", 1, FAIL, started_unix=200.0, ended_unix=230.0
    )
    assert [x.trial_id for x in store.trials(method="ACT")] == [one.trial_id]
    assert store.trials(participant_id="P01", session_id=sess.session_id) == [fixed, one]


def test_bad_trials_are_refused_whole(store, tmp_path):
    sess = store.add_session("2026-12-13", "op1")
    store.add_participant(Participant("P02", 25.0, consent=False))
    before = counts(store)
    cases = [
        (dict(participant_id=""), "a trial needs a participant"),
        (dict(participant_id="P99"), "no participant P99; add the participant first"),
        (dict(participant_id="P02"), "participant P02 has no recorded consent"),
        (dict(method="GPT"), "unknown method 'GPT'"),
        (dict(background="beach"), "unknown background 'beach'"),
        (dict(session_id=42), "no study session 42"),
        (dict(trial_index=-1), "trial index must be a non-negative integer"),
    ]
    for change, message in cases:
        args = dict(
            participant_id="P01", session_id=sess.session_id, method="ours", background="known", trial_index=1
        )
        args.update(change)
        with pytest.raises(UserError, match=message):
            store.begin_trial(**args)
        with pytest.raises(UserError, match=message):
            store.log_trial(**args, outcome=OK)
    bad_outcomes = [
        (TrialOutcome(True, True, failure_mode="toe_snag"), "successful dressing cannot have failure mode"),
        (TrialOutcome(True, False), "a failed trial needs a failure mode"),
        (TrialOutcome(True, False, "other", aborted=True), "an aborted trial needs a reason"),
        (TrialOutcome(True, False, "nope"), "failure mode 'nope' is not one of"),
        (TrialOutcome(True, True, max_tactile_n=(1.0, 2.0)), "max tactile needs 3 values"),
        (TrialOutcome(True, True, max_tactile_n=(1.0, -2.0, 3.0)), "cannot be negative"),
    ]
    for outcome, message in bad_outcomes:
        with pytest.raises(UserError, match=message):
            store.log_trial("P01", sess.session_id, "ours", "known", 1, outcome)
    assert counts(store) == before
    t = store.begin_trial("P01", sess.session_id, "ours", "known", 1, started_unix=100.0)
    with pytest.raises(UserError, match="cannot end before it started"):
        store.finish_trial(t.trial_id, OK, ended_unix=50.0)
    assert store.trial(t.trial_id).is_open
    with pytest.raises(UserError, match="no trial 999"):
        store.finish_trial(999, OK)


def test_demo_index(store):
    store.index_demo("demos/demo_1.h5", 210, {"foot_angle_deg": 40})
    store.index_demo("demos/demo_1.h5", 211, {"foot_angle_deg": 40})  # refreshed, not duplicated
    assert [(p, n, s) for p, _, n, s in store.demos()] == [("demos/demo_1.h5", 211, {"foot_angle_deg": 40})]
    assert store.unindex_demo("demos/demo_1.h5") and not store.unindex_demo("demos/demo_1.h5")
    with pytest.raises(UserError, match="not JSON"):
        store.index_demo("demos/x.h5", 1, {"bad": object()})
    assert store.demos() == []


def test_read_only_data_folder(tmp_path):
    with readonly_folder(tmp_path) as ro:
        with pytest.raises(UserError, match="not writable") as err:
            TrialStore(ro / "console.sqlite")
        assert "\n" not in str(err.value) and list(ro.iterdir()) == []

    def populate(folder):
        with TrialStore(folder / "console.sqlite") as s:
            s.add_participant(Participant("P01", 24.0, consent=True))

    (tmp_path / "second").mkdir()
    with readonly_folder(tmp_path / "second", populate) as ro:
        db = ro / "console.sqlite"
        before = {p.name: p.read_bytes() for p in ro.iterdir()}
        with pytest.raises(UserError, match="cannot open the study database console.sqlite: .* not writable"):
            TrialStore(db)
        with TrialStore(db, read_only=True) as s:  # reports still read an archived, read-only study
            assert [p.participant_id for p in s.participants()] == ["P01"]
            with pytest.raises(UserError, match="open read-only"):
                s.add_participant(Participant("P02", 24.0, consent=True))
        assert {p.name: p.read_bytes() for p in ro.iterdir()} == before


def test_store_is_usable_from_several_threads(store):
    import threading

    sess = store.add_session("2026-12-13", "op1")
    errors = []

    def log(k0):
        try:
            for k in range(k0, k0 + 10):
                t = store.begin_trial("P01", sess.session_id, "ours", "known", k)
                store.finish_trial(t.trial_id, OK)
        except Exception as err:  # reported below
            errors.append(err)

    threads = [threading.Thread(target=log, args=(10 * i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert errors == []
    assert sorted(t.trial_index for t in store.trials()) == list(range(40)) and store.open_trials() == []


def test_schema_1_databases_gain_the_checkpoint_hash_and_old_archives_still_report(tmp_path):
    """A study log written before trials carried the checkpoint's hash: opened for writing it is
    migrated in place (old rows get ''); opened read-only (reports) it is read through a migrated
    copy and the file is left as it was."""
    old = tmp_path / "old.sqlite"
    db = sqlite3.connect(old)
    db.executescript(MIGRATIONS[0] + "PRAGMA user_version = 1;")
    db.execute("INSERT INTO participants VALUES ('P01', 24.5, NULL, '', '', 1, '', 0)")
    db.execute("INSERT INTO study_sessions VALUES (1, '2026-12-13', 'op1', '', '', 0)")
    db.execute("INSERT INTO trials (participant_id, session_id, method, checkpoint, background, trial_index,"
               " started_unix) VALUES ('P01', 1, 'ours', 'a.pt', 'known', 1, 100.0)")
    db.commit()
    db.close()
    archive = tmp_path / "archive.sqlite"
    archive.write_bytes(old.read_bytes())

    with TrialStore(archive, read_only=True) as ro:
        (t,) = ro.open_trials()
        assert (t.checkpoint, t.checkpoint_sha256) == ("a.pt", "")
    probe = sqlite3.connect(archive)
    assert probe.execute("PRAGMA user_version").fetchone()[0] == 1, "a read-only open never migrates the file"
    probe.close()

    with TrialStore(old) as s:
        assert s.schema_version == len(MIGRATIONS)
        (t,) = s.open_trials()
        assert (t.checkpoint, t.checkpoint_sha256) == ("a.pt", "")
        new = s.begin_trial("P01", 1, "ours", "known", 2, checkpoint="b.pt", checkpoint_sha256="b" * 64)
        assert s.trial(new.trial_id).checkpoint_sha256 == "b" * 64
        with pytest.raises(UserError, match="64 lowercase hex"):
            s.begin_trial("P01", 1, "ours", "known", 3, checkpoint="c.pt", checkpoint_sha256="not-a-hash")


def test_withdraw_deletes_only_an_open_trial_that_never_recorded(store):
    sess = store.add_session("2026-12-13", "op1")
    refused = store.begin_trial("P01", sess.session_id, "ours", "known", 1)
    recorded = store.begin_trial("P01", sess.session_id, "ours", "known", 1, episode_path="trials/P01/t.h5")
    done = store.log_trial("P01", sess.session_id, "ours", "known", 1, OK)
    assert store.withdraw_trial(refused.trial_id) is True
    assert store.withdraw_trial(recorded.trial_id) is False and store.withdraw_trial(done.trial_id) is False
    assert [t.trial_id for t in store.trials(include_open=True)] == [recorded.trial_id, done.trial_id]
