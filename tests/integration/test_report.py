"""The report on a fixture study: tables equal hand counts, statistics equal SciPy and a by-hand solver."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy
from scipy import stats

from console.cli import main as cli_main
from console.errors import UserError
from console.trials.report import build_report, foot_bin
from console.trials.stats import cohens_dz, wilson
from console.trials.store import TrialStore
from tests.fixtures.fs import readonly_folder
from tests.fixtures.study import SUCCESSES, build_ablation_study, build_study

OURS = [a + b for a, b in zip(SUCCESSES[("ours", "known")], SUCCESSES[("ours", "unknown")], strict=True)]
ACT = [a + b for a, b in zip(SUCCESSES[("ACT", "known")], SUCCESSES[("ACT", "unknown")], strict=True)]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    data = tmp_path_factory.mktemp("study") / "sessions"
    build_study(data)
    out = data / "reports" / "r1"
    files = build_report(data, out, progress=lambda _: None)
    return data, files, json.loads(files.json.read_text())


def read_csv(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def test_tables_match_hand_counts(study):
    data, files, rep = study
    assert rep["trials_finished"] == 200 and rep["trials_open"] == 1 and rep["trials_aborted"] == 0
    by_mb = {
        (r["method"], r["background"]): (r["successes"], r["trials"])
        for r in rep["success_by_method_background"]
    }
    assert by_mb == {
        ("ours", "known"): (40, 50),
        ("ours", "unknown"): (32, 50),
        ("ACT", "known"): (27, 50),
        ("ACT", "unknown"): (1, 50),
    }
    by_foot = {
        (r["foot_bin"], r["method"]): (r["successes"], r["trials"]) for r in rep["success_by_foot_size"]
    }
    assert by_foot == {
        ("23-24 cm", "ours"): (18, 20),
        ("23-24 cm", "ACT"): (7, 20),
        ("24-25 cm", "ours"): (24, 30),
        ("24-25 cm", "ACT"): (11, 30),
        ("25-26 cm", "ours"): (21, 30),
        ("25-26 cm", "ACT"): (7, 30),
        ("26-27 cm", "ours"): (9, 20),
        ("26-27 cm", "ACT"): (3, 20),
    }
    tac = {(r["foot_length_cm"], r["method"]): r for r in rep["tactile_by_foot_size"]}
    assert tac[(24.0, "ours")]["toe_insertion_mean_n"] == pytest.approx(19.0)
    assert tac[(24.0, "ours")]["heel_to_ankle_trials"] == 20  # two 24.0 cm participants x 10 trials
    assert tac[(26.0, "ACT")]["toe_to_heel_mean_n"] == pytest.approx(14.0)
    assert tac[(23.0, "ACT")]["heel_to_ankle_mean_n"] == pytest.approx(12.0)
    per = {r["participant_id"]: r for r in rep["per_participant"]}
    assert [per[f"P{i:02d}"]["ours_successes"] for i in range(1, 11)] == [9, 9, 8, 8, 8, 8, 7, 6, 7, 2]
    assert [per[f"P{i:02d}"]["ACT_successes"] for i in range(1, 11)] == [4, 3, 4, 4, 3, 3, 2, 2, 1, 2]
    assert per["P01"]["ours_known_trials"] == 5
    # The CSVs carry the same numbers; the markdown shows the paper's cells.
    rows = read_csv(files.out_dir / "success_by_method_background.csv")
    assert [(r["method"], r["background"], r["successes"], r["trials"]) for r in rows] == [
        ("ours", "known", "40", "50"),
        ("ours", "unknown", "32", "50"),
        ("ACT", "known", "27", "50"),
        ("ACT", "unknown", "1", "50"),
    ]
    assert len(read_csv(files.out_dir / "trials.csv")) == 201
    assert [r["participant_id"] for r in read_csv(files.out_dir / "participants.csv")] == [
        f"P{i:02d}" for i in range(1, 11)
    ]
    md = files.markdown.read_text()
    assert "| known background | 40/50 (80%," in md and "| 26-27 cm | 9/20 | 3/20 |" in md
    assert rep["ablation"] == [] and "No ablation trials logged." in md
    assert not list(files.out_dir.glob(".report-partial-*"))


def test_statistics_equal_scipy_and_an_independent_solver(study):
    _, files, rep = study
    c = rep["comparison"]
    assert (c["method_a"], c["method_b"]) == ("ours", "ACT")
    assert c["counts_a"] == OURS and c["counts_b"] == ACT and c["nonzero_pairs"] == 9
    ref = stats.wilcoxon(OURS, ACT, zero_method="wilcox", method="auto")
    assert c["wilcoxon_statistic"] == float(ref.statistic) and c["wilcoxon_pvalue"] == float(ref.pvalue)
    assert (c["zero_method"], c["method"], c["scipy_version"]) == ("wilcox", "auto", scipy.__version__)
    d = np.array(OURS) - np.array(ACT)
    sh = stats.shapiro(d)
    assert c["shapiro_statistic"] == float(sh.statistic) and c["shapiro_pvalue"] == float(sh.pvalue)

    n = len(d)
    dz = d.mean() / d.std(ddof=1)
    t = dz * math.sqrt(n)

    def bisect(p):  # nct.cdf(t; df, lam) falls with lam: find lam where it equals p
        lo, hi = -100.0, 100.0
        for _ in range(200):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if stats.nct.cdf(t, n - 1, mid) > p else (lo, mid)
        return (lo + hi) / 2

    e = c["effect"]
    assert e["dz"] == pytest.approx(dz, abs=1e-12)
    assert e["ci_low"] == pytest.approx(bisect(0.975) / math.sqrt(n), abs=1e-6)
    assert e["ci_high"] == pytest.approx(bisect(0.025) / math.sqrt(n), abs=1e-6)
    assert e["ci_low"] < e["dz"] < e["ci_high"]
    md = files.markdown.read_text()
    assert f"zero_method='wilcox', method='auto', alternative='two-sided', SciPy {scipy.__version__}" in md


def test_wilson_intervals_match_the_closed_form(study):
    _, _, rep = study
    z = stats.norm.ppf(0.975)
    for row in rep["success_by_method_background"]:
        k, n = row["successes"], row["trials"]
        p = k / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        assert row["ci_low"] == pytest.approx(centre - half, abs=1e-9)
        assert row["ci_high"] == pytest.approx(centre + half, abs=1e-9)
    assert math.isnan(wilson(0, 0).rate)
    assert cohens_dz([2, 2, 2]).dz is None  # constant differences: no effect size, no crash


def test_figures_and_tactile_series_come_from_the_trial_episodes(study):
    _, files, rep = study
    assert [f.name for f in files.figures] == ["successes_boxplot.png", "tactile_timeseries.png"]
    for f in files.figures:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000
    assert sorted(rep["tactile_episodes"]) == sorted(
        f"trials/P{i:02d}/{m}_known_1.h5" for i in (3, 6, 9) for m in ("ours", "ACT")
    )


def test_ablation_table(tmp_path):
    build_ablation_study(tmp_path)
    files = build_report(tmp_path / "console.sqlite", tmp_path / "out", progress=lambda _: None)
    rep = json.loads(files.json.read_text())
    got = [
        (r["variant"], r["dress"]["successes"], r["insert"]["successes"], r["dress"]["trials"])
        for r in rep["ablation"]
    ]
    assert got == [("ours", 4, 3, 4), ("no_dam", 3, 1, 4), ("no_hlstm", 0, 0, 4), ("no_sknet", 2, 2, 4)]
    assert "| no_dam | 3/4 | 1/4 |" in files.markdown.read_text()
    assert rep["comparison"] is None and "fewer than two methods" in rep["comparison_note"]
    assert foot_bin(19.0) == "<23 cm" and foot_bin(27.0) == "26-27 cm" and foot_bin(27.5) == ">27 cm"


def test_cli_and_bad_inputs(tmp_path, capsys, study):
    data, _, _ = study
    out = tmp_path / "cli"
    assert cli_main(["report", "--data", str(data), "--out", str(out)]) == 0
    assert (out / "report.md").is_file() and "report: wrote" in capsys.readouterr().out

    assert cli_main(["report", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "o1")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("does not exist") and "\n" not in err
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="no study database at"):
        build_report(tmp_path / "empty", tmp_path / "o2")
    TrialStore(tmp_path / "empty" / "console.sqlite").close()
    with pytest.raises(UserError, match="no finished trials"):
        build_report(tmp_path / "empty", tmp_path / "o3", progress=lambda _: None)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "console.sqlite").write_bytes(b"garbage" * 200)
    with pytest.raises(UserError, match="not a usable study database"):
        build_report(tmp_path / "junk", tmp_path / "o4")
    assert not any((tmp_path / n).exists() for n in ("o1", "o2", "o3", "o4"))
    with readonly_folder(tmp_path) as ro, pytest.raises(UserError, match="cannot write the report into"):
        build_report(data, ro / "out", progress=lambda _: None)


def test_the_report_names_each_trials_checkpoint_and_its_hash(tmp_path):
    """Two checkpoints with the same method: trials.csv, checkpoints.csv, report.md and report.json
    each name the checkpoint (file name and sha256) that every trial ran."""
    from console.trials.store import Participant, TrialOutcome

    data = tmp_path / "sessions"
    ok = TrialOutcome(insert_success=True, dress_success=True)
    with TrialStore(data / "console.sqlite") as store:
        store.add_participant(Participant("P01", 24.5, consent=True))
        sid = store.add_session("2026-12-13", "op1").session_id
        store.log_trial("P01", sid, "ours", "known", 1, ok, checkpoint="a.pt", checkpoint_sha256="a" * 64)
        for k in (2, 3):
            store.log_trial("P01", sid, "ours", "known", k, ok, checkpoint="b.pt", checkpoint_sha256="b" * 64)
        store.log_trial("P01", sid, "teleop", "known", 1, ok)
    files = build_report(data, tmp_path / "out", progress=lambda _: None)
    trials = read_csv(files.out_dir / "trials.csv")
    assert [(r["checkpoint"], r["checkpoint_sha256"]) for r in trials] == [
        ("a.pt", "a" * 64), ("b.pt", "b" * 64), ("b.pt", "b" * 64), ("", "")]
    used = read_csv(files.out_dir / "checkpoints.csv")
    assert [(r["checkpoint"], r["checkpoint_sha256"], r["trials"]) for r in used] == [
        ("a.pt", "a" * 64, "1"), ("b.pt", "b" * 64, "2")]
    md = files.markdown.read_text()
    assert f"| ours | b.pt | `{'b' * 64}` | 2 | 2/2 |" in md
    assert [r["checkpoint"] for r in json.loads(files.json.read_text())["checkpoints"]] == ["a.pt", "b.pt"]
