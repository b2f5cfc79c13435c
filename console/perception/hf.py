"""Loading transformers models from a local folder or a hub id, with one-line errors; device choice.

Imported only by the backends that need transformers (``sam2``, ``dam``, ``tiny``), never by the CLI.
The library itself downloads a hub id on the user's machine (cached); tests load saved folders with
``HF_HUB_OFFLINE=1``.
"""

from __future__ import annotations

import json
from pathlib import Path

from console.errors import UserError


def looks_like_path(source: str) -> bool:
    """A folder rather than a hub id ("owner/name"): absolute, relative (./ ../ ~), or existing."""
    return source.startswith(("/", ".", "~")) or source.count("/") > 1 or Path(source).expanduser().exists()


def check_model_type(source: str, expected: tuple[str, ...], what: str) -> None:
    """Fail early, in one line, on a missing folder or a folder holding another kind of model."""
    if not looks_like_path(source):
        return
    folder = Path(source).expanduser()
    if not folder.is_dir():
        raise UserError(f"{what} model folder not found: {source}")
    config = folder / "config.json"
    if not config.is_file():
        raise UserError(f"{what} model folder {source} has no config.json")
    try:
        model_type = json.loads(config.read_text()).get("model_type")
    except (OSError, ValueError) as err:
        raise UserError(f"{what} model folder {source}: unreadable config.json ({err})") from None
    if model_type not in expected:
        raise UserError(f"{source} holds a {model_type!r} model, expected {what} ({' or '.join(expected)})")


def load_pretrained(cls, source: str, expected: tuple[str, ...], what: str, **kwargs):
    """``cls.from_pretrained(source)`` with every loading failure turned into a one-line ``UserError``."""
    check_model_type(source, expected, what)
    from transformers.utils import logging as hf_logging

    hf_logging.disable_progress_bar()  # a progress bar per load is noise in the console's log
    try:
        model = cls.from_pretrained(str(Path(source).expanduser()) if looks_like_path(source) else source,
                                    **kwargs)
    except (OSError, ValueError, KeyError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise UserError(f"cannot load {what} model {source!r}: {first}") from None
    model_type = getattr(model.config, "model_type", None)
    if model_type not in expected:
        raise UserError(f"{source} holds a {model_type!r} model, expected {what} ({' or '.join(expected)})")
    return model


def pick_device(device: str = "auto"):
    """("cuda", bfloat16) when CUDA is present and ``device`` is "auto", else ("cpu", float32)."""
    import torch

    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"device {device!r} asked for, but CUDA is not available")
    dtype = torch.bfloat16 if device.startswith("cuda") else torch.float32
    return torch.device(device), dtype
