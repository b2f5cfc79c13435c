"""The uniform average of several checkpoints' weights (a "model soup", Wortsman et al. 2022).

Why: the DAgger chain's rounds swing by tens of points closed loop while their losses barely move; rounds
fine-tuned one from another stay close in weight space, and the average of the last three dressed more than
the last round in every comparison measured (docs/policy.md "Three training seeds"). Only checkpoints of one network with one normaliser
can be averaged, which is what ``train --init`` gives (it keeps the init's normaliser).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from console.errors import UserError
from console.policy.checkpoint import Checkpoint, load_checkpoint, resolve_checkpoint, save_checkpoint
from console.policy.train import flag_names, given_flags


def average_checkpoints(checkpoints: Sequence[Checkpoint]) -> Checkpoint:
    """One checkpoint whose every weight is the mean of the given ones' (computed in float64)."""
    if len(checkpoints) < 2:
        raise UserError(f"averaging needs at least 2 checkpoints, got {len(checkpoints)}")
    first = checkpoints[0]
    for other in checkpoints[1:]:
        if other.config != first.config:
            raise UserError(f"cannot average {other.path} with {first.path}: their networks differ")
        if other.normalizer.to_dict() != first.normalizer.to_dict():
            raise UserError(f"cannot average {other.path} with {first.path}: their normalisers differ "
                            "(average only fine-tunes of one another, trained with --init)")
    state = {name: (sum(c.state_dict[name].double() for c in checkpoints) / len(checkpoints)).to(tensor.dtype)
             for name, tensor in first.state_dict.items()}
    members = [{"path": str(c.path), "epoch": c.train_summary.get("epoch"),
                "held_out_loss": c.train_summary.get("held_out_loss")} for c in checkpoints]
    summary = {k: first.train_summary[k] for k in ("preset", "augmentation") if k in first.train_summary}
    return replace(first, state_dict=state, train_summary=summary | {"averaged_from": members}, path=None)


# What --average replaces: each of these given with it is a mistake (a training run or a selection that would not happen).
TRAINING_ONLY_FLAGS = ("demos", "init", "resume", "select_by_rollouts")


def average_from_args(args) -> int:
    """``dressing-console train --average A.pt,B.pt[,...] --out SOUP.pt``: load, check, average, write atomically."""
    given = given_flags(args, TRAINING_ONLY_FLAGS)
    if given:
        raise UserError(f"--average trains nothing; drop {flag_names(given)}")
    soup = average_checkpoints([load_checkpoint(resolve_checkpoint(p)) for p in args.average])
    path = save_checkpoint(args.out, soup)
    print(f"averaged {len(args.average)} checkpoints ({', '.join(args.average)}) into {path}")
    return 0
