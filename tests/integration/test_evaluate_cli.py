"""``dressing-console evaluate`` as users run it: the JSON, ``--out`` tables, ``--cohort paper``, bad flags."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

EXE = [sys.executable, "-m", "console.cli"]


def evaluate(*args, timeout=300):
    proc = subprocess.run([*EXE, "evaluate", "--policy", "expert", *args], capture_output=True, text=True,
                          timeout=timeout)
    return proc


def last_json(proc):
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def rows(path):
    with path.open() as f:
        return list(csv.DictReader(f))


def one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


GRID = ("--foot-lengths", "23.5,25.5", "--angles", "40", "--backgrounds", "known,unknown_1", "--trials", "2")


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "tables"
    return out, last_json(evaluate(*GRID, "--workers", "2", "--out", str(out), "--json"))


def test_json_has_the_architecture_keys_and_intervals(grid_run):
    _, res = grid_run
    assert res["trials"] == 8 and len(res["episodes"]) == 8 and len(res["by_condition"]) == 4
    lo, hi = res["dress_ci95"]
    assert 0 <= lo <= res["dress_success_rate"] <= hi <= 1
    for row in res["by_condition"]:
        assert row["trials"] == 2 and len(row["dress_ci95"]) == 2
    ep = res["episodes"][0]
    assert set(ep) >= {"condition", "seed", "dressed", "inserted", "failure", "ticks_to_dress", "max_tactile_n"}
    assert ep["condition"] == {"foot_length_cm": 23.5, "foot_angle_deg": 40.0, "background": "known"}
    assert [e["seed"] for e in res["episodes"][:2]] == [0, 1]
    assert sum(res["failure_modes"].values()) == 8
    assert "by_participant" not in res


def test_out_writes_the_papers_tables(grid_run):
    out, res = grid_run
    names = {p.name for p in out.iterdir()}
    assert {"tables.md", "evaluation.json", "success.csv", "generalization.csv", "success_by_foot_size.csv",
            "tactile_by_foot_size.csv", "failure_modes.csv", "by_condition.csv", "episodes.csv",
            "success_by_foot_size.png", "tactile_by_foot_size.png"} <= names
    assert not [n for n in out.parent.iterdir() if n.name.startswith(".")]  # no temporary folder left
    bins = {r["foot_bin"]: r for r in rows(out / "success_by_foot_size.csv")}
    assert [b for b in bins][:4] == ["23-24 cm", "24-25 cm", "25-26 cm", "26-27 cm"]
    assert (bins["23-24 cm"]["trials"], bins["24-25 cm"]["trials"], bins["25-26 cm"]["trials"]) == ("4", "0", "4")
    dressed_small = sum(e["dressed"] for e in res["episodes"] if e["condition"]["foot_length_cm"] == 23.5)
    assert int(bins["23-24 cm"]["dress_successes"]) == dressed_small
    gen = {r["background_group"]: r for r in rows(out / "generalization.csv")}
    assert set(gen) == {"known", "unknown"} and gen["unknown"]["trials"] == "4"
    assert float(gen["known"]["dress_ci95_low"]) <= float(gen["known"]["dress_success_rate"])
    tactile = rows(out / "tactile_by_foot_size.csv")
    assert [r["foot_length_cm"] for r in tactile] == ["23.5", "25.5"]
    assert float(tactile[0]["toe_mean_n"]) > 0
    eps = rows(out / "episodes.csv")
    assert len(eps) == 8 and eps[3]["background"] == "unknown_1" and eps[3]["seed"] == "1"
    (success,) = rows(out / "success.csv")
    assert success["policy"] == "expert" and success["trials"] == "8"
    md = (out / "tables.md").read_text()
    for heading in ("Dress and insert success", "Generalization", "Success by foot size",
                    "Maximum thumb force", "Failure modes"):
        assert heading in md
    assert f"{res['dress_successes']}/8" in md
    assert (out / "success_by_foot_size.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "evaluation.json").read_text())["trials"] == 8


def test_out_replaces_an_earlier_output_and_refuses_anything_else(grid_run, tmp_path):
    out, _ = grid_run
    (out / "stale.txt").write_text("from an older run")
    res = last_json(evaluate("--foot-lengths", "24.5", "--angles", "40", "--trials", "1", "--workers", "1",
                             "--out", str(out), "--json"))
    assert res["trials"] == 1 and not (out / "stale.txt").exists()
    assert len(rows(out / "episodes.csv")) == 1
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep me")
    one_line_error(evaluate("--trials", "1", "--out", str(other)), "not an earlier evaluate output")
    assert (other / "mine.txt").read_text() == "keep me" and len(list(other.iterdir())) == 1
    afile = tmp_path / "afile"
    afile.write_text("x")
    one_line_error(evaluate("--trials", "1", "--out", str(afile)), "is a file")


def test_cohort_paper_reports_participants_and_statistics(tmp_path):
    out = tmp_path / "cohort"
    res = last_json(evaluate("--cohort", "paper", "--trials", "1", "--workers", "2", "--out", str(out), "--json"))
    assert res["trials"] == 20 and res["cohort"] == "paper"
    parts = res["by_participant"]
    assert len(parts) == 10 and len({p["participant_id"] for p in parts}) == 10
    assert all(p["known_trials"] == 1 and p["unknown_trials"] == 1 for p in parts)
    lengths = sorted(p["foot_length_cm"] for p in parts)
    assert lengths[0] == 23.0 and lengths[-1] == 26.5
    groups = [e["background_group"] for e in res["episodes"]]
    assert groups.count("known") == 10 and groups.count("unknown") == 10
    for p in parts:
        mine = [e for e in res["episodes"] if e["participant_id"] == p["participant_id"]]
        assert p["known_successes"] == sum(e["dressed"] for e in mine if e["background_group"] == "known")
    stats = res["statistics"]
    c = stats["known_vs_unknown"]
    assert (c is None and stats["note"]) or len(c["participants"]) == 10
    csv_rows = rows(out / "per_participant.csv")
    assert [r["participant_id"] for r in csv_rows] == [p["participant_id"] for p in parts]
    md = (out / "tables.md").read_text()
    assert "Per participant" in md and "Statistics over participants" in md
    assert (out / "successes_boxplot.png").is_file()


@pytest.mark.parametrize("args, words", [
    (("--workers", "0"), ("--workers", "at least 1")),
    (("--cohort", "nope"), ("nope",)),
    (("--cohort", "paper", "--angles", "30"), ("--cohort", "--angles")),
    (("--trials", "0"), ("--trials",)),
    (("--trials", "1", "--ray", "127.0.0.1:1"), ("--ray", "nothing answers")),
])
def test_bad_flags_are_one_line_errors(args, words):
    one_line_error(evaluate(*args), *words)


def test_ray_without_the_extra_says_how_to_install_it():
    code = ("import sys; sys.modules['ray'] = None; from console.cli import main; "
            "sys.exit(main(['evaluate', '--policy', 'expert', '--trials', '1', '--ray', 'local']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    one_line_error(proc, "pip install", "cluster")
