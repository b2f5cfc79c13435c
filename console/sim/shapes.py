"""Analytic shapes of the sim scene, shared by the scene, the renderer and the console's 3D view.

Every shape is a unit shape (sphere, cylinder, box) mapped into the world by ``T_world_shape`` and a
per-axis scale ``size``; the renderer intersects rays in that unit space, so one affine map serves
ellipsoids, elliptic cylinders and boxes alike. Metres, world frame (x forward, y left, z up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("ellipsoid", "ellipsoid_open", "cylinder", "tube", "box")
"""ellipsoid: x'^2+y'^2+z'^2 <= 1; ellipsoid_open: the same with the cap z' > 0 cut away (a bag whose
inside shows); cylinder: x'^2+y'^2 <= 1, |z'| <= 1, capped; tube: the cylinder's side only, two-sided;
box: |x'|, |y'|, |z'| <= 1."""


@dataclass(frozen=True)
class Shape:
    """One primitive. ``size`` (3,) m: semi-axes (ellipsoid), (radius x, radius y, half length) for
    cylinder/tube (axis z of the shape frame), half extents for a box. ``rgb`` 0..1, ``object_id`` an
    ObjectId value, ``name`` for debugging and the 3D view."""

    kind: str
    T_world_shape: np.ndarray  # (4, 4)
    size: tuple[float, float, float]
    rgb: tuple[float, float, float]
    object_id: int
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown shape kind {self.kind!r}")

    @property
    def centre(self) -> np.ndarray:
        return self.T_world_shape[:3, 3]

    @property
    def bounding_radius(self) -> float:
        """Radius (m) of a sphere around ``centre`` that contains the shape."""
        return float(np.linalg.norm(self.size))


def frame_from_axis(origin: np.ndarray, axis: np.ndarray, up_hint: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) frame at ``origin`` whose z axis is ``axis`` (normalised); x is as close to ``up_hint`` as allowed."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    hint = np.array([0.0, 0.0, 1.0]) if up_hint is None else np.asarray(up_hint, dtype=float)
    if abs(float(hint @ z)) > 0.95:
        hint = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = hint - (hint @ z) * z
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, origin
    return T
