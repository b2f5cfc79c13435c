"""SIGKILL during a recording and during trial logging: everything committed before survives intact."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from console.data.episodes import FIELDS, EpisodeWriter, list_episodes, open_episode, partial_path
from console.trials.store import TrialOutcome, TrialStore
from tests.fixtures.crash_recorder import FRAMES_PER_EPISODE, outcome
from tests.fixtures.synthetic import make_frame, make_meta

ROOT = Path(__file__).resolve().parents[2]


def run_until(data: Path, mode: str, marker: str) -> None:
    """Start the recorder, wait for ``marker`` on its stdout, then SIGKILL it."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "tests.fixtures.crash_recorder", str(data), mode],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        line = proc.stdout.readline()
        assert line.strip() == marker, f"recorder said {line!r}; stderr: {proc.stderr.read()}"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def assert_episode_is(path: Path, seed: int) -> None:
    with open_episode(path) as ep:
        assert ep.num_frames == FRAMES_PER_EPISODE
        for i in range(FRAMES_PER_EPISODE):
            got, want = ep.frame(i), make_frame(i, seed=seed)
            for name in FIELDS:
                np.testing.assert_array_equal(
                    getattr(got, name), getattr(want, name), err_msg=f"{path} {name}"
                )


@pytest.mark.timeout(120)
def test_kill_mid_episode_keeps_every_earlier_episode_and_trial(tmp_path):
    data = tmp_path / "sessions"
    run_until(data, "episode", "RECORDING")

    demos = list_episodes(data / "demos")
    assert [p.name for p in demos.complete] == ["demo_0.h5", "demo_1.h5"]
    assert demos.unfinished == [] and demos.corrupted == []
    for d, path in enumerate(demos.complete):
        assert_episode_is(path, seed=100 + d)
    trials = list_episodes(data / "trials", recursive=True)
    assert [p.name for p in trials.complete] == ["trial_0.h5", "trial_1.h5", "trial_2.h5"]
    assert trials.unfinished == [partial_path(data / "trials" / "P01" / "trial_3.h5")]
    assert trials.corrupted == []
    assert not (data / "trials" / "P01" / "trial_3.h5").exists()
    for k, path in enumerate(trials.complete):
        assert_episode_is(path, seed=k)

    assert sqlite3.connect(data / "console.sqlite").execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with TrialStore(data / "console.sqlite") as store:
        done = store.trials()
        assert [(t.trial_index, t.outcome) for t in done] == [(k, outcome(k)) for k in range(3)]
        assert [t.episode_path for t in done] == [f"trials/P01/trial_{k}.h5" for k in range(3)]
        (open_trial,) = store.open_trials()
        assert open_trial.trial_index == 3 and open_trial.outcome is None and open_trial.ended_unix is None
        assert [p for p, _, _, _ in store.demos()] == ["demos/demo_0.h5", "demos/demo_1.h5"]
        # After the restart the console works normally: the open trial gets an outcome, a new one records.
        aborted = TrialOutcome(False, False, "other", aborted=True, abort_reason="console was killed")
        assert store.finish_trial(open_trial.trial_id, aborted).outcome == aborted
        assert store.open_trials() == []
    with EpisodeWriter(data / "trials" / "P01" / "trial_3b.h5", make_meta("trial")) as wr:
        wr.append(make_frame(0))
    assert len(list_episodes(data / "trials", recursive=True).complete) == 4


@pytest.mark.timeout(120)
def test_kill_while_logging_trials_leaves_no_half_written_trial(tmp_path):
    data = tmp_path / "sessions"
    run_until(data, "hammer", "LOGGING")
    assert sqlite3.connect(data / "console.sqlite").execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with TrialStore(data / "console.sqlite") as store:
        everything = store.trials(include_open=True)
        done = store.trials()
        assert len(done) >= 20
        # At most the one two-step trial in flight is open; every finished one is exactly what was logged.
        assert len(everything) - len(done) <= 1
        assert all(t.outcome == outcome(t.trial_index) for t in done)
        assert sorted(t.trial_index for t in everything) == list(range(len(everything)))
