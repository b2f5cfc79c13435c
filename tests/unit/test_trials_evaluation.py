"""The evaluation summary from hand-made episode records: intervals, bins, groups, participants, stats."""

from __future__ import annotations

import pytest

from console.errors import UserError
from console.trials.evaluation import EpisodeRecord, summarize
from console.trials.stats import paired_comparison, wilson


def rec(length, dressed, group="known", pid=None, failure=None, forces=(19.0, 21.0, 22.0), seed=0):
    background = "known" if group == "known" else "unknown_2"
    return EpisodeRecord(length, 40.0, background, group, seed, dressed, dressed or failure == "heel_catch",
                         failure, 200 if dressed else None, forces if dressed else (18.0, 0.0, 0.0), pid)


def test_rates_intervals_bins_and_failures():
    records = [rec(23.5, True), rec(23.5, False, failure="toe_snag", seed=1), rec(25.2, True, "unknown"),
               rec(26.9, False, "unknown"), rec(19.0, True)]
    s = summarize(records)
    w = wilson(3, 5)
    assert s["trials"] == 5 and s["dress_success_rate"] == 0.6 and s["dress_ci95"] == [w.ci_low, w.ci_high]
    bins = {r["foot_bin"]: r for r in s["by_foot_bin"]}
    assert list(bins) == ["23-24 cm", "24-25 cm", "25-26 cm", "26-27 cm", "<23 cm"]
    assert (bins["23-24 cm"]["trials"], bins["23-24 cm"]["dress_successes"]) == (2, 1)
    assert bins["24-25 cm"]["trials"] == 0 and bins["24-25 cm"]["dress_ci95"] == [None, None]
    assert bins["26-27 cm"]["trials"] == 1
    gen = {r["background_group"]: r for r in s["by_background_group"]}
    assert (gen["known"]["trials"], gen["unknown"]["dress_successes"]) == (3, 1)
    assert s["failure_modes"] == {"none": 3, "toe_snag": 1, "not_finished": 1}
    # a phase never reached (0 N) does not pull the mean down
    t235 = next(r for r in s["tactile_by_foot_size"] if r["foot_length_cm"] == 23.5)
    assert t235["toe_mean_n"] == pytest.approx(18.5) and t235["toe_heel_mean_n"] == 21.0
    assert t235["toe_heel_trials"] == 1
    assert "by_participant" not in s and len(s["episodes"]) == 5


def test_participants_and_the_paired_statistics():
    known = [3, 5, 4, 2, 5, 4]
    unknown = [1, 4, 4, 0, 2, 3]
    records = []
    for i, (k, u) in enumerate(zip(known, unknown, strict=True)):
        pid = f"S{i + 1:02d}"
        records += [rec(23.0 + 0.5 * i, j < k, "known", pid, seed=j) for j in range(5)]
        records += [rec(23.0 + 0.5 * i, j < u, "unknown", pid, seed=10 + j) for j in range(5)]
    s = summarize(records)
    rows = s["by_participant"]
    assert [r["known_successes"] for r in rows] == known and [r["unknown_successes"] for r in rows] == unknown
    assert rows[2]["foot_length_cm"] == 24.0 and rows[2]["unknown_dress_rate"] == 0.8
    c = s["statistics"]["known_vs_unknown"]
    ref = paired_comparison("known", "unknown", [r["participant_id"] for r in rows], known, unknown)
    assert c["wilcoxon_pvalue"] == ref.wilcoxon_pvalue and c["effect"]["dz"] == ref.effect.dz
    assert c["shapiro_pvalue"] == ref.shapiro_pvalue and c["nonzero_pairs"] == 5
    # every success here is also an insert: the insert comparison sees the same counts
    assert s["statistics"]["known_vs_unknown_insert"]["counts_a"] == c["counts_a"] == list(ref.counts_a)
    assert s["episodes"][0]["participant_id"] == "S01" and s["episodes"][5]["background_group"] == "unknown"


def test_one_participant_gives_a_note_not_a_test():
    s = summarize([rec(24.0, True, "known", "S01"), rec(24.0, False, "unknown", "S01")])
    assert s["statistics"]["known_vs_unknown"] is None and "at least 2" in s["statistics"]["note"]


def test_no_records_is_a_user_error():
    with pytest.raises(UserError):
        summarize([])
