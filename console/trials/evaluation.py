"""Summaries of a simulated evaluation: rates with Wilson intervals, generalization, foot sizes, forces,
failure modes and, for a cohort, per-participant counts with the study's paired statistics.

The wiring turns each simulated episode into an ``EpisodeRecord`` (plain values: this layer never sees
the simulator), and everything here is a pure function of those records, so ``evaluate``'s JSON and
its tables (``console/trials/evaluation_tables.py``) are computed once, the same way.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from console.errors import UserError
from console.trials.report import FOOT_BINS, foot_bin, json_safe, rate_json
from console.trials.stats import Rate, paired_comparison, wilson

PHASES = ("toe", "toe_heel", "heel_ankle")  # the judge's tactile phases, in order
GROUPS = ("known", "unknown")


@dataclass(frozen=True)
class EpisodeRecord:
    """One judged episode. ``max_tactile_n``: the largest thumb force per phase (toe, toe-heel,
    heel-ankle; 0 where the phase was never reached); ``ticks_to_dress``: the first tick at the ankle."""

    foot_length_cm: float
    foot_angle_deg: float
    background: str
    background_group: str  # "known" | "unknown"
    seed: int
    dressed: bool
    inserted: bool
    failure: str | None
    ticks_to_dress: int | None
    max_tactile_n: tuple[float, float, float]
    participant_id: str | None = None

    def condition(self) -> dict:
        return {"foot_length_cm": self.foot_length_cm, "foot_angle_deg": self.foot_angle_deg,
                "background": self.background}

    def to_json(self) -> dict:
        out = {"condition": self.condition(), "seed": self.seed, "dressed": self.dressed,
               "inserted": self.inserted, "failure": self.failure, "ticks_to_dress": self.ticks_to_dress,
               "max_tactile_n": [round(v, 3) for v in self.max_tactile_n]}
        if self.participant_id is not None:
            out["participant_id"] = self.participant_id
            out["background_group"] = self.background_group
        return out


def group_of(background: str) -> str:
    """The background group of a background name (every ``unknown_*`` is "unknown")."""
    return "known" if background == "known" else "unknown"


def _rates(records: Sequence[EpisodeRecord]) -> tuple[Rate, Rate]:
    n = len(records)
    return wilson(sum(r.dressed for r in records), n), wilson(sum(r.inserted for r in records), n)


def rate_fields(records: Sequence[EpisodeRecord]) -> dict:
    """trials, dress/insert successes, rates and [lo, hi] Wilson 95 % intervals (None for no trials)."""
    dress, insert = _rates(records)
    d, i = rate_json(dress), rate_json(insert)
    return {"trials": len(records), "dress_successes": dress.successes, "dress_success_rate": d["rate"],
            "dress_ci95": [d["ci_low"], d["ci_high"]], "insert_successes": insert.successes,
            "insert_success_rate": i["rate"], "insert_ci95": [i["ci_low"], i["ci_high"]]}


def _grouped(records: Sequence[EpisodeRecord], key: Callable[[EpisodeRecord], object]) -> dict:
    out: dict = {}
    for r in records:
        out.setdefault(key(r), []).append(r)
    return out


def by_condition(records: Sequence[EpisodeRecord]) -> list[dict]:
    groups = _grouped(records, lambda r: tuple(r.condition().items()))
    return [sel[0].condition() | rate_fields(sel) for sel in groups.values()]


def by_background_group(records: Sequence[EpisodeRecord]) -> list[dict]:
    """Generalization: known against unknown backgrounds."""
    groups = _grouped(records, lambda r: r.background_group)
    return [{"background_group": g} | rate_fields(groups[g]) for g in GROUPS if g in groups]


def by_foot_bin(records: Sequence[EpisodeRecord]) -> list[dict]:
    """The paper's foot-size bins (every bin listed, empty ones too), then any feet outside them."""
    groups = _grouped(records, lambda r: foot_bin(r.foot_length_cm))
    labels = [b[0] for b in FOOT_BINS] + sorted(set(groups) - {b[0] for b in FOOT_BINS})
    return [{"foot_bin": label} | rate_fields(groups.get(label, [])) for label in labels]


def tactile_by_foot_size(records: Sequence[EpisodeRecord]) -> list[dict]:
    """Mean over episodes of each episode's maximum thumb force per phase (episodes that reached it)."""
    rows = []
    for length, sel in sorted(_grouped(records, lambda r: round(r.foot_length_cm, 1)).items()):
        row: dict = {"foot_length_cm": length, "trials": len(sel)}
        for k, phase in enumerate(PHASES):
            values = [r.max_tactile_n[k] for r in sel if r.max_tactile_n[k] > 0]
            row[f"{phase}_mean_n"] = float(np.mean(values)) if values else None
            row[f"{phase}_max_n"] = float(np.max(values)) if values else None
            row[f"{phase}_trials"] = len(values)
        rows.append(row)
    return rows


def failure_modes(records: Sequence[EpisodeRecord]) -> dict[str, int]:
    """Episodes per failure rule; without one, "none" (dressed) or "not_finished" (not at the ankle in time)."""
    return dict(sorted(Counter(r.failure or ("none" if r.dressed else "not_finished") for r in records).items()))


def by_participant(records: Sequence[EpisodeRecord]) -> list[dict]:
    """Per participant (in first-seen order): foot length and dress/insert counts and rates per group.
    ``known_successes`` / ``known_trials`` (and unknown) are dress counts, as the study's box plot reads."""
    rows = []
    for pid, sel in _grouped([r for r in records if r.participant_id is not None],
                             lambda r: r.participant_id).items():
        row: dict = {"participant_id": pid, "foot_length_cm": sel[0].foot_length_cm}
        for g in GROUPS:
            mine = [r for r in sel if r.background_group == g]
            dress, insert = _rates(mine)
            row |= {f"{g}_trials": len(mine), f"{g}_successes": dress.successes,
                    f"{g}_dress_rate": rate_json(dress)["rate"], f"{g}_insert_successes": insert.successes,
                    f"{g}_insert_rate": rate_json(insert)["rate"]}
        rows.append(row)
    return rows


def participant_statistics(rows: list[dict]) -> dict:
    """Known vs unknown backgrounds, paired over participants, on dress successes (the paper's test) and
    on insert successes: Wilcoxon signed-rank, Shapiro-Wilk on the differences, Cohen's d_z with its
    noncentral-t 95 % interval (``console.trials.stats``)."""
    both = [r for r in rows if r["known_trials"] and r["unknown_trials"]]
    out: dict = {"note": ""}
    for key, column in (("known_vs_unknown", "successes"), ("known_vs_unknown_insert", "insert_successes")):
        try:
            c = paired_comparison("known", "unknown", [r["participant_id"] for r in both],
                                  [r[f"known_{column}"] for r in both], [r[f"unknown_{column}"] for r in both])
        except UserError as err:
            out[key], out["note"] = None, str(err)
        else:
            out[key] = json_safe(asdict(c))
    return out


def summarize(records: Sequence[EpisodeRecord]) -> dict:
    """``evaluate``'s JSON (ARCHITECTURE.md): overall and per-condition rates with ``dress_ci95``,
    generalization, foot bins, forces, failure modes, the episodes and, for a cohort, participants."""
    if not records:
        raise UserError("no episodes to summarize")
    out = rate_fields(records)
    out["by_condition"] = by_condition(records)
    out["by_background_group"] = by_background_group(records)
    out["by_foot_bin"] = by_foot_bin(records)
    out["tactile_by_foot_size"] = tactile_by_foot_size(records)
    out["failure_modes"] = failure_modes(records)
    for k, phase in enumerate(PHASES):
        values = [r.max_tactile_n[k] for r in records if r.max_tactile_n[k] > 0]
        out[f"max_tactile_{phase}_mean_n"] = float(np.mean(values)) if values else 0.0
    dressed = [r.ticks_to_dress for r in records if r.ticks_to_dress is not None and r.dressed]
    out["ticks_to_dress_median"] = float(np.median(dressed)) if dressed else None
    if any(r.participant_id is not None for r in records):
        rows = by_participant(records)
        out["by_participant"] = rows
        out["statistics"] = participant_statistics(rows)
    out["episodes"] = [r.to_json() for r in records]
    return json_safe(out)
