"""The ``Depth`` interface and its backends: ``sim`` (rendered metric depth) and ``dam`` (Depth Anything V2).

Both give the same signal, the one Depth Anything V2 produces and the policy sees: relative inverse
depth (disparity-like, larger = nearer), min-max normalised per frame to [0, 1], float32 (H, W) at
the frame's resolution. A policy trained on ``sim`` depth thus sees the same kind of image from
``dam`` on the robot. The control thread alone calls ``estimate``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from console.errors import UserError
from console.perception.segmenter import build_backend, check_frame, load_backend


def normalise(x: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Min-max to [0, 1] over ``valid`` pixels (all finite when None); invalid pixels -> 0.

    A frame whose valid pixels all share one value gives 1 on them (same as the sim renderer's).
    """
    x = np.asarray(x, np.float32)
    valid = np.isfinite(x) if valid is None else (valid & np.isfinite(x))
    out = np.zeros(x.shape, np.float32)
    if not valid.any():
        return out
    lo, hi = float(x[valid].min()), float(x[valid].max())
    if hi - lo <= 1e-12:
        out[valid] = 1.0
        return out
    out[valid] = (x[valid] - lo) / (hi - lo)
    return out


def relative_inverse_depth(depth_m: np.ndarray) -> np.ndarray:
    """Metric z-depth (m, 0 = no hit) -> relative inverse depth in [0, 1], larger = nearer.

    1/z normalised per frame over the pixels that hit something; pixels with no hit are 0 (as far
    as can be). This is what Depth Anything's relative output is, up to its unknown scale and shift.
    """
    depth_m = np.asarray(depth_m, np.float32)
    if depth_m.ndim != 2:
        raise UserError(f"expected an (H, W) depth image, got shape {depth_m.shape}")
    valid = np.isfinite(depth_m) & (depth_m > 0)
    inv = np.zeros(depth_m.shape, np.float32)
    np.divide(1.0, depth_m, out=inv, where=valid)
    return normalise(inv, valid)


class Depth(ABC):
    """Monocular (or simulated) depth. Not thread-safe: the control thread alone calls it."""

    name: ClassVar[str]
    Config: ClassVar[type]

    @abstractmethod
    def estimate(self, rgb: np.ndarray, truth_depth: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8 -> (H, W) float32 relative inverse depth in [0, 1] (larger = nearer).

        ``truth_depth`` is the simulator's metric z-depth (m, ``SceneTruth.depth_m``) when there is one;
        only the ``sim`` backend reads it.
        """


@dataclass(frozen=True, kw_only=True)
class SimDepthConfig:
    """No options: the renderer's depth is converted by ``relative_inverse_depth``."""


class SimDepth(Depth):
    """The renderer's metric depth as the signal DAM would give."""

    name = "sim"
    Config = SimDepthConfig

    def __init__(self, config: SimDepthConfig | None = None) -> None:
        self.config = config or SimDepthConfig()

    def estimate(self, rgb: np.ndarray, truth_depth: np.ndarray | None = None) -> np.ndarray:
        size = check_frame(rgb)
        if truth_depth is None:
            raise UserError("the sim depth backend needs the simulator's depth (use --depth dam on a real camera)")
        if truth_depth.shape != size:
            raise UserError(f"rendered depth is {truth_depth.shape}, the frame is {size}")
        return relative_inverse_depth(truth_depth)


DEPTHS: dict[str, str] = {
    "sim": "console.perception.depth:SimDepth",
    "dam": "console.perception.dam:DamDepth",
}


def make_depth(name: str, **config) -> Depth:
    """The depth backend registered as ``name`` built from its config options (``UserError`` when bad)."""
    return build_backend(load_backend(DEPTHS, "depth backend", name), "depth backend", name, config)
