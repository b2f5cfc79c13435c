"""The simulated cohort: ten people like the paper's, drawn from a seed, five known and five unknown trials each."""

from __future__ import annotations

from collections import Counter

import pytest

from console.errors import UserError
from console.sim.cohort import PAPER_FOOT_LENGTH_CM, make_cohort
from console.sim.scene import UNKNOWN_BACKGROUNDS, FootModel
from console.sim.variation import draw_variation


def test_the_paper_cohort_has_ten_people_from_23_to_26_5_cm():
    cohort = make_cohort("paper")
    people = cohort.participants
    assert cohort.name == "paper" and [p.participant_id for p in people] == [f"S{i:02d}" for i in range(1, 11)]
    lengths = sorted(p.foot_length_cm for p in people)
    assert lengths[0] == PAPER_FOOT_LENGTH_CM[0] == 23.0 and lengths[-1] == PAPER_FOOT_LENGTH_CM[1] == 26.5
    assert len(set(lengths)) == 10
    for p in people:  # each person's own foot, and it reaches the scene
        cond = p.condition("known")
        assert cond.foot_length_cm == p.foot_length_cm and cond.foot_angle_deg == 40.0
        assert cond.foot_breadth_ratio == p.foot_breadth_ratio and cond.skin_rgb == p.skin_rgb
        assert cond.ankle_stiffness == p.ankle_stiffness and cond.foot_height_scale == p.foot_height_scale
        assert FootModel.of(cond, draw_variation(cond, 1)).breadth == pytest.approx(
            p.foot_breadth_ratio * p.foot_length_cm / 100)
    for attr in ("foot_breadth_ratio", "foot_height_scale", "skin_rgb", "ankle_stiffness"):
        assert len({getattr(p, attr) for p in people}) == 10, attr  # people differ in every property


def test_the_cohort_is_deterministic_for_a_seed_and_differs_for_another():
    assert make_cohort("paper", 3) == make_cohort("paper", 3)
    assert make_cohort("paper", 3).trials(seed=2) == make_cohort("paper", 3).trials(seed=2)
    other = make_cohort("paper", 4)
    assert other != make_cohort("paper", 3)
    assert [p.foot_breadth_ratio for p in other.participants] != [p.foot_breadth_ratio for p in make_cohort(
        "paper", 3).participants]


def test_five_known_and_five_unknown_trials_each_with_their_own_seeds():
    cohort = make_cohort("paper")
    trials = cohort.trials()
    assert len(trials) == 100
    per = Counter((t.participant_id, t.background_group) for t in trials)
    assert set(per.values()) == {5} and len(per) == 20
    for t in trials:
        person = next(p for p in cohort.participants if p.participant_id == t.participant_id)
        assert t.condition.foot_length_cm == person.foot_length_cm
        if t.background_group == "known":
            assert t.condition.background == "known"
        else:
            assert t.condition.background in UNKNOWN_BACKGROUNDS
    used = Counter(t.condition.background for t in trials if t.background_group == "unknown")
    assert set(used) == set(UNKNOWN_BACKGROUNDS) and max(used.values()) - min(used.values()) <= 1
    seeds = [t.seed for t in trials]
    assert len(set(seeds)) == 100  # differ between people and between trials
    assert {t.seed for t in cohort.trials(seed=1)}.isdisjoint(seeds)
    assert len(cohort.trials(per_background=2)) == 40


def test_bad_cohort_requests_are_user_errors():
    with pytest.raises(UserError, match="unknown cohort 'lab'; known: paper"):
        make_cohort("lab")
    with pytest.raises(UserError, match="at least 1"):
        make_cohort("paper").trials(per_background=0)
