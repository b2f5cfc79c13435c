"""The ``Segmenter`` interface, its output ``Masks`` and the name -> backend registry.

A segmenter tracks the objects of ``OBJECTS`` (sock, foot) over a live stream: ``set_prompts`` starts or
corrects tracking on one frame, ``track`` follows the objects on each later frame. Only the control
thread calls a segmenter (the pipeline hands it prompts from the UI). Backends are imported only when
chosen, so asking for ``builtin`` never imports torch.

Ground truth: every call takes an optional ``truth`` (``console.robot.state.SceneTruth``). Only the
``oracle`` backend reads it; the others ignore it, so the pipeline passes the robot state's truth to
whatever backend it holds without knowing which one it is.
"""

from __future__ import annotations

import dataclasses
import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from console.errors import UserError
from console.perception.prompts import PromptSet
from console.robot.state import OBJECTS, SceneTruth


@dataclass(frozen=True)
class Masks:
    """One frame's segmentation, rows in ``OBJECTS`` order."""

    masks: np.ndarray  # (2, H, W) bool
    scores: np.ndarray  # (2,) float32 confidence in [0, 1] (0 for an object that is not tracked)
    visible: np.ndarray  # (2,) bool, the backend believes the object is in view

    @staticmethod
    def empty(height: int, width: int) -> Masks:
        n = len(OBJECTS)
        return Masks(np.zeros((n, height, width), bool), np.zeros(n, np.float32), np.zeros(n, bool))

    @staticmethod
    def from_bool(masks: np.ndarray, scores: np.ndarray | None = None) -> Masks:
        """Masks whose visibility is "has any pixel"; scores default to 1 where visible."""
        masks = np.ascontiguousarray(masks, dtype=bool)
        visible = masks.reshape(masks.shape[0], -1).any(axis=1)
        if scores is None:
            scores = visible.astype(np.float32)
        return Masks(masks, np.asarray(scores, np.float32), visible)


def check_frame(frame_rgb: np.ndarray) -> tuple[int, int]:
    """Shape check at the public entry points: (H, W, 3) uint8; returns (H, W)."""
    if not (isinstance(frame_rgb, np.ndarray) and frame_rgb.ndim == 3 and frame_rgb.shape[2] == 3):
        raise UserError(f"expected an (H, W, 3) RGB frame, got {getattr(frame_rgb, 'shape', type(frame_rgb))}")
    if frame_rgb.dtype != np.uint8:
        raise UserError(f"expected a uint8 RGB frame, got {frame_rgb.dtype}")
    return frame_rgb.shape[0], frame_rgb.shape[1]


def check_prompts(prompts: PromptSet, size: tuple[int, int]) -> None:
    if tuple(prompts.size) != tuple(size):
        raise UserError(f"prompts were clicked on a {prompts.size[1]}x{prompts.size[0]} image, "
                        f"the frame is {size[1]}x{size[0]}")


class Segmenter(ABC):
    """Click-prompted multi-object tracker. Not thread-safe: the control thread alone calls it."""

    name: ClassVar[str]
    Config: ClassVar[type]  # the backend's kw_only config dataclass
    needs_prompts: ClassVar[bool] = True  # False: masks come without clicks (oracle); track from frame 0

    @abstractmethod
    def set_prompts(self, frame_rgb: np.ndarray, prompts: PromptSet, truth: SceneTruth | None = None) -> Masks:
        """(Re-)prompt on this frame and return its masks.

        ``prompts`` is the whole current set (not a delta): objects whose prompts changed are
        re-seeded on this frame, unchanged ones keep tracking, objects without points are dropped.
        An empty set is the same as ``reset``.
        """

    @abstractmethod
    def track(self, frame_rgb: np.ndarray, truth: SceneTruth | None = None) -> Masks:
        """Masks on the next frame of the stream; all False before any prompt."""

    @abstractmethod
    def reset(self) -> None:
        """Forget prompts and tracking state (a new tracking episode starts at the next prompt)."""


# name -> "module:Class"; the class carries its config dataclass as ``Config``.
SEGMENTERS: dict[str, str] = {
    "builtin": "console.perception.builtin:BuiltinSegmenter",
    "sam2": "console.perception.sam2:Sam2Segmenter",
    "oracle": "console.perception.oracle:OracleSegmenter",
}


def load_backend(registry: dict[str, str], kind: str, name: str) -> type:
    """Import the class registered under ``name`` (only now, so unused backends cost nothing)."""
    if name not in registry:
        raise UserError(f"unknown {kind} {name!r}: expected one of {', '.join(registry)}")
    module, cls = registry[name].split(":")
    return getattr(importlib.import_module(module), cls)


def build_backend(cls: type, kind: str, name: str, config: dict):
    """``cls(cls.Config(**config))`` with unknown or bad options turned into a ``UserError``."""
    known = {f.name for f in dataclasses.fields(cls.Config)}
    unknown = sorted(set(config) - known)
    if unknown:
        raise UserError(f"{kind} {name!r} has no option {unknown[0]!r} (options: {', '.join(sorted(known))})")
    return cls(cls.Config(**config))


def make_segmenter(name: str, **config) -> Segmenter:
    """The segmenter registered as ``name`` built from its config options (``UserError`` when bad)."""
    return build_backend(load_backend(SEGMENTERS, "segmenter", name), "segmenter", name, config)
