"""The ``oracle`` segmenter: the simulator's per-pixel object ids as masks (reference, data generation).

It needs no clicks (``needs_prompts = False``: the pipeline calls ``track`` from the first frame) and
reads only ``SceneTruth.object_ids``; a real robot has no truth, so it fails with a ``UserError``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.errors import UserError
from console.perception.prompts import PromptSet
from console.perception.segmenter import Masks, Segmenter, check_frame
from console.robot.state import OBJECTS, ObjectId, SceneTruth

OBJECT_IDS: tuple[int, ...] = tuple(int(ObjectId[o.upper()]) for o in OBJECTS)
"""Renderer id of each object of ``OBJECTS``, in order."""


def oracle_masks(object_ids: np.ndarray) -> np.ndarray:
    """(H, W) ObjectId image -> (2, H, W) bool masks in ``OBJECTS`` order."""
    return np.stack([object_ids == i for i in OBJECT_IDS])


@dataclass(frozen=True, kw_only=True)
class OracleConfig:
    """No options: the truth is the truth."""


class OracleSegmenter(Segmenter):
    name = "oracle"
    Config = OracleConfig
    needs_prompts = False

    def __init__(self, config: OracleConfig | None = None) -> None:
        self.config = config or OracleConfig()

    def set_prompts(self, frame_rgb: np.ndarray, prompts: PromptSet, truth: SceneTruth | None = None) -> Masks:
        return self.track(frame_rgb, truth)

    def track(self, frame_rgb: np.ndarray, truth: SceneTruth | None = None) -> Masks:
        size = check_frame(frame_rgb)
        if truth is None or truth.object_ids is None:
            raise UserError("the oracle segmenter needs the simulator's object ids (use builtin or sam2)")
        if truth.object_ids.shape != size:
            raise UserError(f"object ids are {truth.object_ids.shape}, the frame is {size}")
        return Masks.from_bool(oracle_masks(truth.object_ids))

    def reset(self) -> None:
        pass
