"""A trained policy in one file: format version, config, normalisation, data summary and weights.

The file is ``torch.save`` of a plain dict (tensors, numbers, strings, lists), read back with
``weights_only=True`` so loading never runs pickled code. Written to a temporary name and renamed, so
a crash never leaves half a checkpoint. torch is imported only when a file is read or written.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from console.errors import UserError
from console.policy.config import PolicyConfig
from console.policy.data import Normalizer

FORMAT = "dressing-console-policy"
FORMAT_VERSION = 1
SHIPPED_CHECKPOINT = Path(__file__).resolve().parent.parent / "assets" / "policy_shipped.pt"
SHIPPED_COMMAND = ("dressing-console demos --count 12 --out demos && "
                   "dressing-console train --demos demos --out console/assets/policy_shipped.pt --seed 1 "
                   "--candidate-every 40 --select-by-rollouts 1 --workers 2")


@dataclass(frozen=True)
class Checkpoint:
    """Everything needed to rebuild and run a policy."""

    config: PolicyConfig
    normalizer: Normalizer
    state_dict: dict  # parameter name -> torch.Tensor
    data_summary: dict = field(default_factory=dict)  # episodes, count, steps, lengths, conditions
    train_summary: dict = field(default_factory=dict)  # preset, train config, epoch, held-out loss
    path: Path | None = None  # the file it was loaded from

    @property
    def variant(self) -> str:
        return self.config.variant

    def build_model(self):
        """A PolicyModel in eval mode with these weights."""
        from console.policy.model import PolicyModel

        model = PolicyModel(self.config)
        try:
            model.load_state_dict(self.state_dict)
        except RuntimeError as err:
            first = str(err).strip().splitlines()[0]
            raise UserError(f"checkpoint weights do not fit its config: {first}") from None
        return model.eval()


def save_checkpoint(path: str | Path, ckpt: Checkpoint) -> Path:
    """Write atomically (temporary file in the same folder, fsync, rename)."""

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, "variant": ckpt.config.variant,
               "config": ckpt.config.to_dict(), "normalizer": ckpt.normalizer.to_dict(),
               "data_summary": ckpt.data_summary, "train_summary": ckpt.train_summary,
               "state_dict": {k: v.detach().cpu().clone() for k, v in ckpt.state_dict.items()}}
    atomic_torch_save(payload, path)
    return path


def atomic_torch_save(obj, path: Path) -> None:
    import torch

    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint; a missing, corrupted, foreign or other-version file is a one-line UserError."""
    import torch

    path = Path(path)
    if path == SHIPPED_CHECKPOINT and not path.exists():
        raise UserError(f"no shipped checkpoint; train one with `{SHIPPED_COMMAND}` (expected at {path})")
    if not path.is_file():
        raise UserError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # zip, pickle and EOF errors all mean the same thing to the user
        raise UserError(f"{path} is not a readable checkpoint (corrupted or truncated?): {type(err).__name__}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise UserError(f"{path} is not a policy checkpoint")
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise UserError(f"{path} has checkpoint format version {version}; this console reads version {FORMAT_VERSION}")
    try:
        config = PolicyConfig.from_dict(payload["config"])
        normalizer = Normalizer.from_dict(payload["normalizer"])
        state = dict(payload["state_dict"])
    except (KeyError, TypeError, ValueError) as err:
        raise UserError(f"{path} is a damaged policy checkpoint: {err}") from None
    return Checkpoint(config, normalizer, state, payload.get("data_summary", {}), payload.get("train_summary", {}),
                      path)


def resolve_checkpoint(name: str | Path) -> Path:
    """``shipped`` -> the packaged checkpoint; anything else is a path."""
    return SHIPPED_CHECKPOINT if str(name) == "shipped" else Path(name)
