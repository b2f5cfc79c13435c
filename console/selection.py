"""``dressing-console train``: training, then, with ``--select-by-rollouts N``, the checkpoint chosen by
closed-loop rollouts instead of by held-out loss.

Why: the teacher-forced held-out loss does not rank checkpoints by closed-loop success (docs/policy.md:
the lower-loss seed dressed 0/60, the other 60/60). Training saves a candidate every K epochs
(``--candidate-every``, ``<out stem>.candidates/``) besides the best held-out one; each candidate runs
N rollouts per training condition (19 cm foot, 30/40/50 deg, known background) on VALIDATION seeds
(from ``VALIDATION_SEED``, disjoint from the evaluation's seeds 0, 1, ...; never the evaluation feet)
through the console's perception path with the segmenter the recipe targets (builtin by default).

Rule: the highest dress rate; ties -> the highest insert rate (with few rollouts most candidates tie
at 0 dressed, and inserting is the step before dressing); ties -> the lower held-out loss; ties -> the
later epoch. A fine-tune's input competes as epoch 0 when training saved it (``train --init CKPT
--candidate-init``), so a round that makes nothing better keeps it. The winner is copied to ``--out``
(with the selection in its train summary) and every candidate's results are written beside it:
``<out>.selection.json`` and ``<out>.selection.md``.

Wiring lives here, above console/policy (which never imports the sim or the evaluation) and beside
console/evaluate.py, whose ``run_specs`` runs the rollouts (``--workers``).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from console.demos import DEMO_ANGLES, DEMO_FOOT_CM
from console.errors import UserError

VALIDATION_SEED = 10_000  # evaluation runs use seeds 0, 1, ... (--seed 0 --trials 20): never these
VALIDATION_BACKGROUND = "known"
SEGMENTERS = ("builtin", "oracle")
RULE = "highest dress rate, then highest insert rate, then lower held-out loss, then later epoch"


@dataclass(frozen=True)
class CandidateResult:
    """One candidate checkpoint's validation rollouts."""

    path: str
    epoch: int
    held_out_loss: float
    trials: int
    dressed: int
    inserted: int
    failures: dict = field(default_factory=dict)  # failure mode -> count (as evaluate counts them)
    by_angle: dict = field(default_factory=dict)  # "30" -> [dressed, inserted, trials]

    @property
    def dress_rate(self) -> float:
        return self.dressed / self.trials if self.trials else 0.0

    @property
    def insert_rate(self) -> float:
        return self.inserted / self.trials if self.trials else 0.0


def rank_key(r: CandidateResult) -> tuple:
    """Larger is better: the documented rule (module docstring)."""
    return (r.dress_rate, r.insert_rate, -r.held_out_loss, r.epoch)


def choose(results: Sequence[CandidateResult]) -> CandidateResult:
    if not results:
        raise UserError("no candidate checkpoints to select from")
    return max(results, key=rank_key)


def validation_specs(trials: int) -> list:
    """``trials`` validation seeds per training condition, from VALIDATION_SEED."""
    from console.sim.evaluate import conditions_grid, specs_grid

    conditions = conditions_grid([DEMO_FOOT_CM], DEMO_ANGLES, [VALIDATION_BACKGROUND])
    return specs_grid(conditions, trials, VALIDATION_SEED)


def rollout_candidate(path: Path, trials: int, segmenter: str, ticks: int, workers: int,
                      show_progress: bool = True) -> CandidateResult:
    """Run one candidate on the validation specs and summarise its results."""
    from console.evaluate import EvaluationSetup, record_of, run_specs
    from console.policy.checkpoint import load_checkpoint
    from console.trials.evaluation import failure_modes

    summary = load_checkpoint(path).train_summary
    setup = EvaluationSetup(str(Path(path).resolve()), segmenter, ticks)
    results = run_specs(setup, validation_specs(trials), workers, show_progress=show_progress)
    by_angle: dict[str, list[int]] = {}
    for r in results:
        row = by_angle.setdefault(f"{r.condition.foot_angle_deg:g}", [0, 0, 0])
        row[0] += bool(r.judge.dress_success)
        row[1] += bool(r.judge.insert_success)
        row[2] += 1
    return CandidateResult(str(path), int(summary.get("epoch", 0)), float(summary.get("held_out_loss", float("inf"))),
                           len(results), sum(bool(r.judge.dress_success) for r in results),
                           sum(bool(r.judge.insert_success) for r in results),
                           failure_modes([record_of(r) for r in results]), by_angle)


def selection_paths(out: Path) -> tuple[Path, Path]:
    """The rollout tables beside the checkpoint: ``<out>.selection.json`` and ``<out>.selection.md``."""
    return out.with_name(out.name + ".selection.json"), out.with_name(out.name + ".selection.md")


def gather_candidates(out: Path) -> list[Path]:
    """Every candidate of the run that wrote ``out``; the best held-out checkpoint (``out``) joins them
    as ``epoch_NNNNN.pt`` unless a candidate of that epoch exists, so selection can overwrite ``out``."""
    from console.policy.checkpoint import load_checkpoint, save_checkpoint
    from console.policy.train import candidates_dir, list_candidates

    best = load_checkpoint(out)
    own = candidates_dir(out) / f"epoch_{int(best.train_summary.get('epoch', 0)):05d}.pt"
    if not own.exists():
        save_checkpoint(own, best)
    return list_candidates(out)


def select_checkpoint(out: Path, trials: int, segmenter: str = "builtin", ticks: int = 300, workers: int = 1,
                      show_progress: bool = True) -> tuple[CandidateResult, list[CandidateResult]]:
    """Roll out every candidate of ``out``'s run, copy the winner to ``out``, write the tables."""
    from console.policy.checkpoint import load_checkpoint, save_checkpoint

    out = Path(out)
    start = time.monotonic()
    results = []
    candidates = gather_candidates(out)
    for i, path in enumerate(candidates):
        if show_progress:
            print(f"selection: candidate {i + 1}/{len(candidates)} {path.name}", file=sys.stderr)
        results.append(rollout_candidate(path, trials, segmenter, ticks, workers, show_progress))
    best = choose(results)
    record = {"rule": RULE, "segmenter": segmenter, "ticks": ticks, "trials_per_angle": trials,
              "validation": {"foot_length_cm": DEMO_FOOT_CM, "angles": list(DEMO_ANGLES),
                             "background": VALIDATION_BACKGROUND,
                             "seeds": [VALIDATION_SEED, VALIDATION_SEED + trials - 1]},
              "chosen": Path(best.path).name, "chosen_epoch": best.epoch,
              "seconds": round(time.monotonic() - start, 1),
              "candidates": [asdict(r) | {"path": Path(r.path).name, "dress_rate": r.dress_rate,
                                          "insert_rate": r.insert_rate} for r in results]}
    chosen = load_checkpoint(best.path)
    summary = dict(chosen.train_summary) | {"selection": {k: v for k, v in record.items() if k != "candidates"}}
    save_checkpoint(out, replace(chosen, train_summary=summary))
    json_path, md_path = selection_paths(out)
    _write_atomic(json_path, json.dumps(record, indent=2) + "\n")
    _write_atomic(md_path, selection_table(record))
    return best, results


def selection_table(record: dict) -> str:
    """The candidates' rollouts as a markdown table, the chosen one marked."""
    v = record["validation"]
    lines = [f"# Checkpoint selection by closed-loop rollouts ({record['segmenter']} masks)", "",
             f"{v['foot_length_cm']:g} cm foot, {'/'.join(f'{a:g}' for a in v['angles'])} deg, {v['background']} "
             f"background, {record['trials_per_angle']} validation seeds per angle from {v['seeds'][0]}, "
             f"{record['ticks']} ticks. Rule: {record['rule']}.", "",
             "| candidate | epoch | held-out loss | dress | insert | failures | chosen |",
             "|---|---|---|---|---|---|---|"]
    for c in record["candidates"]:
        fails = ", ".join(f"{k} {n}" for k, n in c["failures"].items())
        lines.append(f"| {c['path']} | {c['epoch']} | {c['held_out_loss']:.5f} | {c['dressed']}/{c['trials']} | "
                     f"{c['inserted']}/{c['trials']} | {fails} | {'**yes**' if c['path'] == record['chosen'] else ''} |")
    return "\n".join(lines) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_selection_args(args, candidate_every: int, epochs: int) -> None:
    """Every selection flag checked before training starts (a typo must not cost a training run)."""
    n = args.select_by_rollouts
    if n is None:
        return
    if n < 1:
        raise UserError(f"--select-by-rollouts must be at least 1 rollout per angle, got {n}")
    if args.select_ticks < 1:
        raise UserError(f"--select-ticks must be at least 1, got {args.select_ticks}")
    if args.workers < 1:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    if candidate_every <= 0 or candidate_every >= epochs:
        raise UserError(f"--select-by-rollouts needs candidates: give --candidate-every K with 0 < K < {epochs} epochs "
                        f"(now {candidate_every})")


def run_cli(args) -> int:
    from console.policy.train import preset_configs, train_from_args

    if args.average is not None:
        from console.policy.soup import average_from_args

        return average_from_args(args)
    if args.demos is None:
        raise UserError("train needs --demos DIR (or --average CKPT,CKPT,... to average trained checkpoints)")
    _, tc = preset_configs(args.preset, args.variant, args.epochs, args.seed, not args.no_augment,
                           args.candidate_every)
    check_selection_args(args, tc.candidate_every, tc.epochs)
    res = train_from_args(args)
    if args.select_by_rollouts is None:
        return 0
    best, results = select_checkpoint(Path(args.out), args.select_by_rollouts, args.select_segmenter,
                                      args.select_ticks, args.workers)
    json_path, md_path = selection_paths(Path(args.out))
    print(f"selected epoch {best.epoch} ({Path(best.path).name}) of {len(results)} candidates: dress "
          f"{best.dressed}/{best.trials}, insert {best.inserted}/{best.trials}, held-out loss {best.held_out_loss:.5f} "
          f"(best held-out epoch {res.best_epoch}); copied to {args.out}; rollouts in {json_path.name}, {md_path.name}")
    return 0
