"""``evaluate --out DIR``: the paper's tables from a simulated evaluation, as markdown, CSV and PNG.

Reads the summary of ``console.trials.evaluation.summarize`` and writes, in a temporary folder beside
``DIR`` that is renamed into place at the end (a crash never leaves a half-written ``DIR``):
``tables.md`` (every table and, for a cohort, the statistics), one CSV per table, ``episodes.csv``,
``evaluation.json`` (every number; it also marks ``DIR`` as an evaluate output, which a later run may
replace) and PNG figures. Any other non-empty ``DIR`` is refused.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from console.errors import UserError
from console.trials.evaluation import PHASES
from console.trials.report import fmt_number, md_table, successes_boxplot, write_csv

MARKER = "evaluation.json"
GENERATOR = "dressing-console evaluate"


def check_out_dir(out_dir: Path) -> None:
    """UserError unless ``out_dir`` is new, empty, or an earlier evaluate output (checked before running)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"--out {out_dir} is a file, not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not _is_evaluate_output(out_dir):
        raise UserError(f"--out {out_dir} is a non-empty folder that is not an earlier evaluate output")
    if not out_dir.exists() and out_dir.parent.exists() and not out_dir.parent.is_dir():
        raise UserError(f"--out {out_dir}: {out_dir.parent} is not a folder")


def _is_evaluate_output(folder: Path) -> bool:
    try:
        return json.loads((folder / MARKER).read_text()).get("generator") == GENERATOR
    except (OSError, ValueError, AttributeError):
        return False


def _cell(successes: int, trials: int, ci: list) -> str:
    if not trials:
        return "-"
    return f"{successes}/{trials} ({100 * successes / trials:.0f}%, {100 * ci[0]:.0f}-{100 * ci[1]:.0f})"


def _dress_insert(row: dict) -> list[str]:
    return [_cell(row["dress_successes"], row["trials"], row["dress_ci95"]),
            _cell(row["insert_successes"], row["trials"], row["insert_ci95"])]


def _flat(row: dict) -> dict:
    """CSV columns: [lo, hi] intervals become two columns."""
    out = {}
    for k, v in row.items():
        if isinstance(v, list) and k.endswith("ci95"):
            out[f"{k}_low"], out[f"{k}_high"] = v
        elif isinstance(v, dict):
            out.update({f"{k}_{kk}": vv for kk, vv in v.items()})
        else:
            out[k] = v
    return out


def _foot_bin_plot(path: Path, rows: list[dict], policy: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=120)
    x = np.arange(len(rows))
    for k, what in enumerate(("dress", "insert")):
        rate = np.array([r[f"{what}_success_rate"] if r["trials"] else np.nan for r in rows], float)
        lo = np.array([r[f"{what}_ci95"][0] if r["trials"] else np.nan for r in rows], float)
        hi = np.array([r[f"{what}_ci95"][1] if r["trials"] else np.nan for r in rows], float)
        at = x + (k - 0.5) * 0.38
        ax.bar(at, np.nan_to_num(rate), 0.38, label=what, alpha=0.85)
        ax.errorbar(at, rate, yerr=[rate - lo, hi - rate], fmt="none", color="k", capsize=3)
    ax.set_xticks(x, [f"{r['foot_bin']}\n(n={r['trials']})" for r in rows], fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (95% Wilson)")
    ax.legend(fontsize=7)
    ax.set_title(f"Success by foot size: {policy}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _tactile_plot(path: Path, rows: list[dict]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=120)
    x = np.arange(len(rows))
    width = 0.8 / len(PHASES)
    for k, phase in enumerate(PHASES):
        means = [r[f"{phase}_mean_n"] or 0.0 for r in rows]
        ax.bar(x + (k - 1) * width, means, width, label=phase.replace("_", "-"))
    ax.set_xticks(x, [f"{r['foot_length_cm']:.1f}" for r in rows], fontsize=7)
    ax.set_xlabel("foot length [cm]")
    ax.set_ylabel("max thumb force, mean [N]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _comparison_lines(what: str, c: dict) -> list[str]:
    e = c["effect"]
    lines = [f"Known vs unknown backgrounds, {what} successes per participant, n = {len(c['participants'])} "
             f"({c['nonzero_pairs']} with a nonzero difference):", ""]
    if not c["nonzero_pairs"]:
        return lines + ["every participant did equally well on both: no test or effect size is defined."]
    return lines + [
        f"- Wilcoxon signed-rank: W = {fmt_number(c['wilcoxon_statistic'], 1)}, p = {fmt_number(c['wilcoxon_pvalue'], 4)} "
        f"(zero_method={c['zero_method']!r}, method={c['method']!r}, SciPy {c['scipy_version']})",
        f"- Shapiro-Wilk on the differences: W = {fmt_number(c['shapiro_statistic'], 4)}, "
        f"p = {fmt_number(c['shapiro_pvalue'], 4)}",
        f"- Cohen's d_z = {fmt_number(e['dz'], 3)}, 95% CI [{fmt_number(e['ci_low'], 3)}, "
        f"{fmt_number(e['ci_high'], 3)}] (noncentral t)"]


def _markdown(s: dict) -> str:
    policy = s["policy"]
    out = [f"# Simulated evaluation: {policy}", "",
           f"{s['trials']} episodes of {s['ticks']} ticks, segmenter {s.get('segmenter') or '-'}, seed {s['seed']}. "
           "Cells: successes/trials (rate, 95% Wilson CI).", "",
           "## Dress and insert success", "",
           md_table(["Policy", "Dress-success", "Insert-success"], [[policy, *_dress_insert(s)]]),
           "", "## Generalization (backgrounds)", "",
           md_table(["Condition", "Dress-success", "Insert-success"],
                    [[f"{r['background_group']} background", *_dress_insert(r)] for r in s["by_background_group"]]),
           "", "## Success by foot size", "",
           md_table(["Size of foot", "Dress-success", "Insert-success"],
                    [[r["foot_bin"], *_dress_insert(r)] for r in s["by_foot_bin"]]),
           "", "## Maximum thumb force per phase by foot size [N]", "",
           "Mean (and maximum) over episodes of each episode's largest thumb force in the phase.", ""]
    out.append(md_table(["Foot size [cm]", "Episodes"] + [p.replace("_", "-") + " [N]" for p in PHASES],
                        [[f"{r['foot_length_cm']:.1f}", r["trials"]]
                         + [f"{fmt_number(r[f'{p}_mean_n'])} ({fmt_number(r[f'{p}_max_n'])})" for p in PHASES]
                         for r in s["tactile_by_foot_size"]]))
    out += ["", "## Failure modes", "",
            md_table(["Failure", "Episodes"], [[k, v] for k, v in s["failure_modes"].items()]),
            "", "## By condition", "",
            md_table(["Foot [cm]", "Angle [deg]", "Background", "Dress-success", "Insert-success"],
                     [[f"{r['foot_length_cm']:.1f}", f"{r['foot_angle_deg']:.1f}", r["background"], *_dress_insert(r)]
                      for r in s["by_condition"]])]
    if "by_participant" in s:
        out += ["", "## Per participant", "",
                md_table(["Participant", "Foot [cm]", "Dress known", "Dress unknown", "Insert known",
                          "Insert unknown"],
                         [[r["participant_id"], f"{r['foot_length_cm']:.1f}",
                           f"{r['known_successes']}/{r['known_trials']}",
                           f"{r['unknown_successes']}/{r['unknown_trials']}",
                           f"{r['known_insert_successes']}/{r['known_trials']}",
                           f"{r['unknown_insert_successes']}/{r['unknown_trials']}"] for r in s["by_participant"]]),
                "", "## Statistics over participants", ""]
        stats = s["statistics"]
        if stats["known_vs_unknown"] is None:
            out.append(stats["note"])
        else:
            out += _comparison_lines("dress", stats["known_vs_unknown"])
            out += [""] + _comparison_lines("insert", stats["known_vs_unknown_insert"])
    out += ["", "## Figures", "", "![success by foot size](success_by_foot_size.png)",
            "![thumb force by foot size](tactile_by_foot_size.png)"]
    if "by_participant" in s:
        out.append("![successes per participant](successes_boxplot.png)")
    return "\n".join(out) + "\n"


def _write(work: Path, s: dict) -> None:
    overall = {k: s[k] for k in ("trials", "dress_successes", "dress_success_rate", "dress_ci95",
                                 "insert_successes", "insert_success_rate", "insert_ci95")}
    tables = {"success": [{"policy": s["policy"]} | overall], "generalization": s["by_background_group"],
              "success_by_foot_size": s["by_foot_bin"], "tactile_by_foot_size": s["tactile_by_foot_size"],
              "failure_modes": [{"failure": k, "episodes": v} for k, v in s["failure_modes"].items()],
              "by_condition": s["by_condition"],
              "episodes": [{**e["condition"], **{k: v for k, v in e.items() if k != "condition"}}
                           for e in s["episodes"]]}
    for row in tables["episodes"]:
        row.update({f"max_tactile_{p}_n": v for p, v in zip(PHASES, row.pop("max_tactile_n"), strict=True)})
    if "by_participant" in s:
        tables["per_participant"] = s["by_participant"]
        tables["statistics"] = [
            {"outcome": what} | {k: v for k, v in c.items() if not isinstance(v, list | dict)}
            | {f"effect_{k}": v for k, v in c["effect"].items()}
            for what, c in (("dress", s["statistics"]["known_vs_unknown"]),
                            ("insert", s["statistics"]["known_vs_unknown_insert"])) if c is not None]
    for name, rows in tables.items():
        write_csv(work / f"{name}.csv", [_flat(r) for r in rows])
    _foot_bin_plot(work / "success_by_foot_size.png", s["by_foot_bin"], s["policy"])
    _tactile_plot(work / "tactile_by_foot_size.png", s["tactile_by_foot_size"])
    if "by_participant" in s:
        successes_boxplot(work / "successes_boxplot.png", s["by_participant"], ["known", "unknown"])
    (work / "tables.md").write_text(_markdown(s))
    (work / MARKER).write_text(json.dumps({"generator": GENERATOR} | s, indent=1))


def write_tables(summary: dict, out_dir: Path) -> list[Path]:
    """Write every table of ``summary`` (with ``policy``, ``ticks``, ``seed`` keys) into ``out_dir``,
    replacing an earlier evaluate output there; returns the files written."""
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    except OSError as err:
        raise UserError(f"cannot write into {out_dir}: {err.strerror or err}") from None
    old = moved = None
    try:
        _write(work, summary)
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            moved = old / out_dir.name
            os.replace(out_dir, moved)
        os.replace(work, out_dir)
    except BaseException as err:
        shutil.rmtree(work, ignore_errors=True)
        if moved is not None and moved.exists() and not out_dir.exists():
            os.replace(moved, out_dir)  # the earlier output stays where it was
        if isinstance(err, OSError):
            raise UserError(f"cannot write into {out_dir}: {err.strerror or err}") from None
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return sorted(out_dir.iterdir())
