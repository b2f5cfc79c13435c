"""``dressing-console report``: the paper's tables, statistics and figures from the logged trials.

Reads ``<data>/console.sqlite`` (read-only) and writes into ``--out``: ``report.md`` (all tables and the
statistics), one CSV per table, ``participants.csv`` and ``trials.csv``, ``report.json`` (every number)
and PNG figures. Files are written in a hidden folder inside ``--out`` and moved into place at the end,
so a failed run never leaves a half-written report.

Conventions: a success is a dressing success of a finished trial; aborted trials count as failures
(their number is reported); open trials (never finished) are listed but not counted. The method x
background, foot-size, tactile and per-participant tables cover every method except ``ablation``; the
ablation table compares ``ours`` with each ablated variant on the participants (e.g. the mannequin)
who ran ablation trials. The paired test compares the per-participant success counts summed over
backgrounds (``ours`` vs ``ACT`` by default).
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from console.errors import UserError
from console.trials.stats import PairedComparison, Rate, paired_comparison, wilson
from console.trials.store import BACKGROUNDS, METHODS, TACTILE_PHASES, Participant, Trial, TrialStore

FOOT_BINS: tuple[tuple[str, float, float], ...] = (
    ("23-24 cm", 23.0, 24.0),
    ("24-25 cm", 24.0, 25.0),
    ("25-26 cm", 25.0, 26.0),
    ("26-27 cm", 26.0, 27.0),
)
"""Half-open [lo, hi) bins, the last one closed at 27 cm; feet outside go to "<23 cm" / ">27 cm"."""

DB_NAME = "console.sqlite"


def foot_bin(length_cm: float) -> str:
    for label, lo, hi in FOOT_BINS:
        if lo <= length_cm < hi or (hi == FOOT_BINS[-1][2] and length_cm == hi):
            return label
    return f"<{FOOT_BINS[0][1]:g} cm" if length_cm < FOOT_BINS[0][1] else f">{FOOT_BINS[-1][2]:g} cm"


@dataclass(frozen=True)
class ReportFiles:
    out_dir: Path
    markdown: Path
    json: Path
    csv: tuple[Path, ...]
    figures: tuple[Path, ...]

    @property
    def all(self) -> tuple[Path, ...]:
        return (self.markdown, self.json, *self.csv, *self.figures)


# -- table building (pure functions of participants and trials) ---------------------------------
def _rate_row(trials: list[Trial]) -> Rate:
    return wilson(sum(t.outcome.dress_success for t in trials), len(trials))


def rate_json(r: Rate) -> dict:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(r).items()}


def _rate_from(row: dict) -> Rate:
    return Rate(
        **{
            k: math.nan if row[k] is None else row[k]
            for k in ("successes", "trials", "rate", "ci_low", "ci_high")
        }
    )


def rate_cell(r: Rate) -> str:
    if r.trials == 0:
        return "-"
    return f"{r.successes}/{r.trials} ({100 * r.rate:.0f}%, {100 * r.ci_low:.0f}-{100 * r.ci_high:.0f})"


def _methods_in(trials: list[Trial]) -> list[str]:
    present = {t.method for t in trials}
    return [m for m in METHODS if m in present and m != "ablation"]


def success_by_method_background(trials: list[Trial]) -> list[dict]:
    rows = []
    for method in _methods_in(trials):
        for bg in BACKGROUNDS:
            sel = [t for t in trials if t.method == method and t.background == bg]
            if sel:
                r = _rate_row(sel)
                ins = wilson(sum(t.outcome.insert_success for t in sel), len(sel))
                rows.append(
                    {
                        "method": method,
                        "background": bg,
                        **rate_json(r),
                        "insert_successes": ins.successes,
                        "insert_rate": ins.rate,
                    }
                )
    return rows


def success_by_foot_size(trials: list[Trial], feet: dict[str, float]) -> list[dict]:
    labels = [b[0] for b in FOOT_BINS]
    extra = sorted({foot_bin(feet[t.participant_id]) for t in trials} - set(labels))
    rows = []
    for label in [*labels, *extra]:
        for method in _methods_in(trials):
            sel = [t for t in trials if t.method == method and foot_bin(feet[t.participant_id]) == label]
            rows.append(
                {
                    "foot_bin": label,
                    "method": method,
                    **rate_json(_rate_row(sel)),
                    "participants": len({t.participant_id for t in sel}),
                }
            )
    return rows


def tactile_by_foot_size(trials: list[Trial], feet: dict[str, float]) -> list[dict]:
    """Mean (and n) over trials of each trial's max thumb force per phase, by participant foot length."""
    rows = []
    for length in sorted({round(feet[t.participant_id], 1) for t in trials}):
        for method in _methods_in(trials):
            sel = [t for t in trials if t.method == method and round(feet[t.participant_id], 1) == length]
            if not sel:
                continue
            row = {"foot_length_cm": length, "method": method}
            for k, phase in enumerate(TACTILE_PHASES):
                values = [t.outcome.max_tactile_n[k] for t in sel if t.outcome.max_tactile_n[k] is not None]
                row[f"{phase}_mean_n"] = sum(values) / len(values) if values else None
                row[f"{phase}_trials"] = len(values)
            rows.append(row)
    return rows


def ablation_table(trials: list[Trial]) -> list[dict]:
    abl = [t for t in trials if t.method == "ablation"]
    if not abl:
        return []
    who = {t.participant_id for t in abl}
    groups = [("ours", [t for t in trials if t.method == "ours" and t.participant_id in who])]
    for variant in sorted({t.variant for t in abl}):
        groups.append((variant or "ablation", [t for t in abl if t.variant == variant]))
    rows = []
    for name, sel in groups:
        dress = _rate_row(sel)
        ins = wilson(sum(t.outcome.insert_success for t in sel), len(sel))
        rows.append({"variant": name, "dress": rate_json(dress), "insert": rate_json(ins)})
    return rows


def per_participant(trials: list[Trial], participants: list[Participant]) -> list[dict]:
    rows = []
    methods = _methods_in(trials)
    for p in participants:
        mine = [t for t in trials if t.participant_id == p.participant_id and t.method != "ablation"]
        if not mine:
            continue
        row = {"participant_id": p.participant_id, "foot_length_cm": p.foot_length_cm}
        for m in methods:
            for bg in BACKGROUNDS:
                sel = [t for t in mine if t.method == m and t.background == bg]
                row[f"{m}_{bg}_successes"] = sum(t.outcome.dress_success for t in sel)
                row[f"{m}_{bg}_trials"] = len(sel)
            sel = [t for t in mine if t.method == m]
            row[f"{m}_successes"] = sum(t.outcome.dress_success for t in sel)
            row[f"{m}_trials"] = len(sel)
        rows.append(row)
    return rows


def compare_methods(trials: list[Trial], participants: list[Participant], a: str, b: str) -> PairedComparison:
    """Per-participant dress-success counts (all backgrounds) of ``a`` and ``b``, paired."""
    ids, ca, cb = [], [], []
    for p in participants:
        ta = [t for t in trials if t.participant_id == p.participant_id and t.method == a]
        tb = [t for t in trials if t.participant_id == p.participant_id and t.method == b]
        if ta and tb:
            ids.append(p.participant_id)
            ca.append(sum(t.outcome.dress_success for t in ta))
            cb.append(sum(t.outcome.dress_success for t in tb))
    return paired_comparison(a, b, ids, ca, cb)


# -- output --------------------------------------------------------------------------------------
def md_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def fmt_number(v: float | None, digits: int = 2) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def write_csv(path: Path, rows: list[dict]) -> Path:
    with path.open("w", newline="") as f:
        if rows:
            flat = [_flatten(r) for r in rows]
            w = csv.DictWriter(f, fieldnames=list(flat[0]))
            w.writeheader()
            w.writerows(flat)
    return path


def _flatten(row: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}_"))
        else:
            out[f"{prefix}{k}"] = "" if v is None else v
    return out


def _iso(t: float | None) -> str:
    return "" if t is None else time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def _trial_rows(trials: list[Trial]) -> list[dict]:
    rows = []
    for t in trials:
        o = t.outcome
        row = {
            "trial_id": t.trial_id,
            "participant_id": t.participant_id,
            "session_id": t.session_id,
            "method": t.method,
            "variant": t.variant,
            "checkpoint": t.checkpoint,
            "checkpoint_sha256": t.checkpoint_sha256,
            "background": t.background,
            "trial_index": t.trial_index,
            "status": "open" if o is None else "finished",
            "started": _iso(t.started_unix),
            "ended": _iso(t.ended_unix),
            "insert_success": "" if o is None else int(o.insert_success),
            "dress_success": "" if o is None else int(o.dress_success),
            "failure_mode": "" if o is None else o.failure_mode,
            "failure_note": "" if o is None else o.failure_note,
            "aborted": "" if o is None else int(o.aborted),
            "abort_reason": "" if o is None else o.abort_reason,
        }
        for k, phase in enumerate(TACTILE_PHASES):
            row[f"max_tactile_{phase}_n"] = (
                "" if o is None or o.max_tactile_n[k] is None else o.max_tactile_n[k]
            )
        row["safety_trips"] = "" if o is None else "; ".join(o.safety_trips)
        row["episode_path"] = t.episode_path
        rows.append(row)
    return rows


def checkpoints_used(trials: list[Trial]) -> list[dict]:
    """Which checkpoint each method ran: one row per (method, variant, checkpoint name, sha256), with
    the number of finished trials and their dress successes, in the order first logged."""
    rows: dict[tuple[str, str, str, str], dict] = {}
    for t in trials:
        if t.method == "teleop":
            continue
        key = (t.method, t.variant, t.checkpoint, t.checkpoint_sha256)
        row = rows.setdefault(key, {"method": t.method, "variant": t.variant, "checkpoint": t.checkpoint,
                                    "checkpoint_sha256": t.checkpoint_sha256, "trials": 0, "dress_successes": 0})
        row["trials"] += 1
        row["dress_successes"] += int(t.outcome.dress_success)
    return list(rows.values())


def successes_boxplot(path: Path, rows: list[dict], methods: list[str]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(4.5, 3.5), dpi=120)
    data = [[r[f"{m}_successes"] for r in rows if r[f"{m}_trials"]] for m in methods]
    ax.boxplot(data, tick_labels=methods, showfliers=False)  # every point is drawn below
    rng = np.random.default_rng(0)  # fixed jitter: the figure is reproducible
    for i, values in enumerate(data, start=1):
        ax.scatter(i + rng.uniform(-0.08, 0.08, len(values)), values, s=12, color="k", alpha=0.6, zorder=3)
    ax.set_ylabel("dress successes per participant")
    ax.set_title("Successes per participant")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _tactile_plot(path: Path, series: dict[str, list[tuple[float, object, object]]]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(series)
    fig, axes = plt.subplots(
        1, len(methods), figsize=(4.5 * len(methods), 3.2), dpi=120, squeeze=False, sharey=True
    )
    for ax, m in zip(axes[0], methods, strict=True):
        for length, t, force in series[m]:
            ax.plot(t, force, label=f"{length:.1f} cm", lw=1.2)
        ax.set_title(m)
        ax.set_xlabel("time [s]")
        ax.legend(title="foot size", fontsize=7)
    axes[0][0].set_ylabel("thumb tactile, max of both [N]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _tactile_series(
    trials: list[Trial],
    feet: dict[str, float],
    methods: list[str],
    data_root: Path,
    progress: Callable[[str], None],
) -> tuple[dict, list[str]]:
    """One recorded trial per (method, foot length): the first finished one whose episode opens."""
    from console.data.episodes import open_episode  # data layer, read only here

    series: dict[str, list] = {}
    used: list[str] = []
    for m in methods:
        seen: set[float] = set()
        for t in trials:
            length = round(feet[t.participant_id], 1)
            if t.method != m or not t.episode_path or length in seen:
                continue
            path = Path(t.episode_path)
            path = path if path.is_absolute() else data_root / path
            if not path.is_file():
                continue
            try:
                with open_episode(path) as ep:
                    ts, force = ep.array("t"), ep.array("tactile").max(axis=1)
            except UserError as err:
                progress(f"report: skipping {path.name}: {err}")
                continue
            seen.add(length)
            series.setdefault(m, []).append((length, ts - ts[0], force))
            used.append(t.episode_path)
        if m in series:
            series[m].sort(key=lambda s: s[0])
    return series, used


def json_safe(obj):
    if isinstance(obj, float) and (math.isnan(obj) or math.isinf(obj)):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


def build_report(
    source: TrialStore | Path,
    out_dir: Path,
    *,
    compare: tuple[str, str] | None = None,
    data_root: Path | None = None,
    progress: Callable[[str], None] = print,
) -> ReportFiles:
    """Write the report for a store (or a data folder / database file) into ``out_dir``.

    ``compare`` picks the two methods of the paired test (default ``ours`` vs ``ACT`` when both ran,
    else the first two methods present); ``data_root`` resolves relative episode paths (default: the
    database's folder)."""
    own = not isinstance(source, TrialStore)
    if own:
        source = Path(source)
        db = source / DB_NAME if source.is_dir() else source
        if not db.is_file():
            raise UserError(f"no study database at {db}")
        store = TrialStore(db, read_only=True)
    else:
        store = source
    try:
        return _build(store, Path(out_dir), compare, Path(data_root or store.path.parent), progress)
    finally:
        if own:
            store.close()


def _build(store: TrialStore, out_dir: Path, compare, data_root: Path, progress) -> ReportFiles:
    progress(f"report: reading {store.path}")
    participants = store.participants()
    everything = store.trials(include_open=True)
    trials = [t for t in everything if not t.is_open]
    open_trials = [t for t in everything if t.is_open]
    if not trials:
        raise UserError(f"no finished trials in {store.path}; nothing to report")
    feet = {p.participant_id: p.foot_length_cm for p in participants}
    main = [t for t in trials if t.method != "ablation"]
    methods = _methods_in(trials)
    progress(
        f"report: {len(trials)} finished trials ({len(open_trials)} open), {len(participants)} participants"
    )

    by_mb = success_by_method_background(main)
    by_foot = success_by_foot_size(main, feet)
    tactile = tactile_by_foot_size(main, feet)
    ablation = ablation_table(trials)
    per_part = per_participant(main, participants)
    checkpoints = checkpoints_used(trials)

    if compare is None:
        compare = ("ours", "ACT") if {"ours", "ACT"} <= set(methods) else tuple(methods[:2])
    comparison = None
    comparison_note = ""
    if len(compare) == 2 and compare[0] != compare[1]:
        for m in compare:
            if m not in METHODS:
                raise UserError(f"unknown method {m!r} to compare; methods: {', '.join(METHODS)}")
        try:
            comparison = compare_methods(main, participants, compare[0], compare[1])
        except UserError as err:
            comparison_note = str(err)
    else:
        comparison_note = "fewer than two methods ran; no paired test"
    progress("report: statistics done" + (f" ({comparison_note})" if comparison_note else ""))

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=".report-partial-", dir=out_dir))
    except OSError as err:
        raise UserError(f"cannot write the report into {out_dir}: {err.strerror}") from None
    try:
        files = _write_all(
            work,
            out_dir,
            store,
            participants,
            trials,
            open_trials,
            everything,
            feet,
            methods,
            by_mb,
            by_foot,
            tactile,
            ablation,
            per_part,
            comparison,
            comparison_note,
            data_root,
            progress,
            checkpoints,
        )
    except OSError as err:
        shutil.rmtree(work, ignore_errors=True)
        raise UserError(f"cannot write the report into {out_dir}: {err.strerror or err}") from None
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    for f in files:
        os.replace(work / f.name, out_dir / f.name)
    shutil.rmtree(work, ignore_errors=True)
    names = {f.name for f in files}

    def at(name: str) -> Path:
        return out_dir / name

    result = ReportFiles(
        out_dir,
        at("report.md"),
        at("report.json"),
        tuple(at(n) for n in sorted(names) if n.endswith(".csv")),
        tuple(at(n) for n in sorted(names) if n.endswith(".png")),
    )
    progress(f"report: wrote {len(result.all)} files to {out_dir}")
    return result


def _write_all(
    work,
    out_dir,
    store,
    participants,
    trials,
    open_trials,
    everything,
    feet,
    methods,
    by_mb,
    by_foot,
    tactile,
    ablation,
    per_part,
    comparison,
    comparison_note,
    data_root,
    progress,
    checkpoints,
):
    files: list[Path] = []
    files.append(write_csv(work / "success_by_method_background.csv", by_mb))
    files.append(write_csv(work / "success_by_foot_size.csv", by_foot))
    files.append(write_csv(work / "tactile_by_foot_size.csv", tactile))
    files.append(write_csv(work / "ablation.csv", ablation))
    files.append(write_csv(work / "per_participant.csv", per_part))
    files.append(write_csv(work / "checkpoints.csv", checkpoints))
    files.append(write_csv(work / "participants.csv", [asdict(p) for p in participants]))
    files.append(write_csv(work / "trials.csv", _trial_rows(everything)))
    progress("report: tables written")

    figures: dict[str, str] = {}
    if per_part and methods:
        files.append(successes_boxplot(work / "successes_boxplot.png", per_part, methods))
        figures["successes_boxplot"] = "successes_boxplot.png"
    plot_methods = [m for m in ("ours", "ACT") if m in methods] or methods[:2]
    series, used = _tactile_series(
        [t for t in trials if t.method != "ablation"], feet, plot_methods, data_root, progress
    )
    if series:
        files.append(_tactile_plot(work / "tactile_timeseries.png", series))
        figures["tactile_timeseries"] = "tactile_timeseries.png"
    progress(f"report: {len(figures)} figures")

    import scipy

    numbers = {
        "generated_unix": time.time(),
        "database": str(store.path),
        "scipy_version": scipy.__version__,
        "trials_finished": len(trials),
        "trials_open": len(open_trials),
        "trials_aborted": sum(t.outcome.aborted for t in trials),
        "participants": len(participants),
        "success_by_method_background": by_mb,
        "success_by_foot_size": by_foot,
        "tactile_by_foot_size": tactile,
        "ablation": ablation,
        "per_participant": per_part,
        "checkpoints": checkpoints,
        "comparison": None if comparison is None else asdict(comparison),
        "comparison_note": comparison_note,
        "figures": figures,
        "tactile_episodes": used,
        "open_trial_ids": [t.trial_id for t in open_trials],
    }
    (work / "report.json").write_text(json.dumps(json_safe(numbers), indent=2))
    files.append(work / "report.json")
    md = _markdown(
        by_mb,
        by_foot,
        tactile,
        ablation,
        per_part,
        comparison,
        comparison_note,
        methods,
        trials,
        open_trials,
        figures,
        used,
        checkpoints,
    )
    (work / "report.md").write_text(md)
    files.append(work / "report.md")
    return files


def _markdown(
    by_mb,
    by_foot,
    tactile,
    ablation,
    per_part,
    comparison,
    comparison_note,
    methods,
    trials,
    open_trials,
    figures,
    used,
    checkpoints,
) -> str:
    out = ["# Study report", ""]
    out.append(
        f"{len(trials)} finished trials ({sum(t.outcome.aborted for t in trials)} aborted, counted as failures); "
        f"{len(open_trials)} open trials not counted. Cells: dress successes/trials (rate, 95% Wilson CI)."
    )
    out += ["", "## Success by method and background", ""]
    rows = []
    for bg in BACKGROUNDS:
        cells = []
        for m in methods:
            hit = [r for r in by_mb if r["method"] == m and r["background"] == bg]
            cells.append(rate_cell(_rate_from(hit[0])) if hit else "-")
        rows.append([f"{bg} background", *cells])
    out.append(md_table(["Condition", *methods], rows))

    out += ["", "## Success by foot size", ""]
    labels = list(dict.fromkeys(r["foot_bin"] for r in by_foot))
    rows = []
    for label in labels:
        cells = []
        for m in methods:
            r = next(x for x in by_foot if x["foot_bin"] == label and x["method"] == m)
            cells.append(f"{r['successes']}/{r['trials']}" if r["trials"] else "-")
        rows.append([label, *cells])
    out.append(md_table(["Size of foot", *methods], rows))

    out += [
        "",
        "## Maximum tactile force per phase by foot size [N]",
        "",
        "Mean over trials of each trial's maximum thumb force in the phase.",
        "",
    ]
    lengths = sorted({r["foot_length_cm"] for r in tactile})
    header = ["Foot size [cm]"] + [f"{p} {m}" for p in TACTILE_PHASES for m in methods]
    rows = []
    for length in lengths:
        row = [f"{length:.1f}"]
        for p in TACTILE_PHASES:
            for m in methods:
                hit = [r for r in tactile if r["foot_length_cm"] == length and r["method"] == m]
                row.append(fmt_number(hit[0][f"{p}_mean_n"]) if hit else "-")
        rows.append(row)
    out.append(md_table(header, rows))

    out += ["", "## Ablation", ""]
    if ablation:
        out.append(
            md_table(
                ["Model variant", "Dress-success", "Insert-success"],
                [
                    [
                        r["variant"],
                        f"{r['dress']['successes']}/{r['dress']['trials']}",
                        f"{r['insert']['successes']}/{r['insert']['trials']}",
                    ]
                    for r in ablation
                ],
            )
        )
    else:
        out.append("No ablation trials logged.")

    out += ["", "## Successes per participant", ""]
    header = ["Participant", "Foot [cm]"] + [f"{m} {bg}" for m in methods for bg in BACKGROUNDS] + methods
    rows = []
    for r in per_part:
        row = [r["participant_id"], f"{r['foot_length_cm']:.1f}"]
        row += [f"{r[f'{m}_{bg}_successes']}/{r[f'{m}_{bg}_trials']}" for m in methods for bg in BACKGROUNDS]
        row += [f"{r[f'{m}_successes']}/{r[f'{m}_trials']}" for m in methods]
        rows.append(row)
    out.append(md_table(header, rows))

    out += ["", "## Paired comparison", ""]
    if comparison is None:
        out.append(comparison_note)
    else:
        c = comparison
        e = c.effect
        out += [
            f"{c.method_a} vs {c.method_b}, dress successes per participant summed over backgrounds, "
            f"n = {len(c.participants)} participants ({c.nonzero_pairs} with a nonzero difference).",
            "",
            f"- Wilcoxon signed-rank: W = {fmt_number(c.wilcoxon_statistic, 1)}, p = {fmt_number(c.wilcoxon_pvalue, 4)} "
            f"(scipy.stats.wilcoxon, zero_method={c.zero_method!r}, method={c.method!r}, "
            f"alternative={c.alternative!r}, SciPy {c.scipy_version})",
            f"- Shapiro-Wilk on the differences: W = {fmt_number(c.shapiro_statistic, 4)}, "
            f"p = {fmt_number(c.shapiro_pvalue, 4)}",
            f"- Cohen's d_z = {fmt_number(e.dz, 3)}, {100 * e.confidence:.0f}% CI [{fmt_number(e.ci_low, 3)}, "
            f"{fmt_number(e.ci_high, 3)}] (noncentral t)",
        ]
    out += ["", "## Checkpoints", ""]
    if checkpoints:
        out.append(
            md_table(
                ["Method", "Checkpoint", "sha256", "Trials", "Dress-success"],
                [
                    [
                        f"{r['method']}:{r['variant']}" if r["variant"] else r["method"],
                        r["checkpoint"] or "-",
                        f"`{r['checkpoint_sha256']}`" if r["checkpoint_sha256"] else "-",
                        r["trials"],
                        f"{r['dress_successes']}/{r['trials']}",
                    ]
                    for r in checkpoints
                ],
            )
        )
    else:
        out.append("No policy trials logged.")

    out += ["", "## Figures", ""]
    if "successes_boxplot" in figures:
        out.append("![successes per participant](successes_boxplot.png)")
    if "tactile_timeseries" in figures:
        out.append("![thumb tactile by foot size](tactile_timeseries.png)")
        out.append(f"Tactile series from {len(used)} recorded trials.")
    else:
        out.append("No trial episode files found: no tactile time series.")
    return "\n".join(out) + "\n"


def run_cli(args) -> int:
    """``dressing-console report --data DIR --out DIR``."""
    data = Path(args.data)
    if not data.exists():
        raise UserError(f"data folder {data} does not exist")
    files = build_report(data, Path(args.out))
    print(f"report: {files.markdown}")
    return 0
