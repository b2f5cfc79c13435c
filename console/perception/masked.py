"""Masked depth as the paper defines it: D_masked = (M / 255) ⊙ D per object, zero outside the mask.

M is the object's mask as an 8-bit image (0 or 255), D the relative inverse depth; the policy sees
one masked depth image per object, in ``OBJECTS`` order. The NaN variant marks "not this object"
as NaN instead of 0, for displays and statistics that must not mix "outside" with "far".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.errors import UserError
from console.robot.state import OBJECTS


@dataclass(frozen=True)
class MaskedDepth:
    """One masked depth image per object."""

    values: np.ndarray  # (len(objects), H, W) float32; depth inside the mask, 0 (or NaN) outside
    objects: tuple[str, ...] = OBJECTS  # which object each row belongs to


def masked_depth(masks: np.ndarray, depth: np.ndarray, outside: str = "zero") -> MaskedDepth:
    """(2, H, W) masks (bool, or uint8 0/255) and (H, W) depth -> ``MaskedDepth``.

    ``outside`` is "zero" (the paper) or "nan".
    """
    masks = np.asarray(masks)
    depth = np.asarray(depth, np.float32)
    if masks.ndim != 3 or masks.shape[1:] != depth.shape:
        raise UserError(f"masks {masks.shape} do not match depth {depth.shape}")
    if masks.shape[0] != len(OBJECTS):
        raise UserError(f"expected {len(OBJECTS)} masks ({', '.join(OBJECTS)}), got {masks.shape[0]}")
    m255 = masks.astype(np.float32) * 255.0 if masks.dtype == bool else masks.astype(np.float32)
    values = (m255 / 255.0) * depth[None]
    if outside == "nan":
        values[m255 == 0] = np.nan
    elif outside != "zero":
        raise UserError(f"outside must be 'zero' or 'nan', got {outside!r}")
    return MaskedDepth(values.astype(np.float32, copy=False), OBJECTS)
