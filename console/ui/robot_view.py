"""The robot drawn live in the 3D view, cheaply.

``ViserUrdf.update_cfg`` costs ~30 ms per call (a scene-graph lookup per joint, see notes/viser.md).
``RobotView`` computes each joint frame's parent-relative pose straight from the URDF joint data and
only sends frames whose joint moved, which is what makes a 20 Hz publish affordable.
It reads ViserUrdf's private ``_urdf``, ``_joint_frames`` and ``_joint_map_values``: viser is pinned
(1.1.1) and a unit test compares the result with ``update_cfg``.
"""

from __future__ import annotations

import numpy as np
import viser
from viser.extras import ViserUrdf

from console.robot.model import RobotModel
from console.robot.transforms import wxyz_from_matrix


def _axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis / np.linalg.norm(axis)
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.array([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])


class RobotView:
    """One robot in the scene (the live one, or a ghost for replay), updated from joint vectors.

    ``target`` is the server (everyone sees it) or one client (only that browser does)."""

    def __init__(self, target: viser.ViserServer | viser.ClientHandle, model: RobotModel, root: str = "/robot",
                 color: tuple[float, float, float, float] | None = None, eps: float = 1e-4):
        self.model = model
        self.root = target.scene.add_frame(root, show_axes=False)
        # The shared yourdfpy URDF is only read here (update_cfg, which mutates it, is never called).
        self._viser_urdf = ViserUrdf(target, model.urdf, root_node_name=root, load_meshes=True,
                                     load_collision_meshes=False, mesh_color_override=color)
        self._eps = eps
        self._joints = []
        names = list(model.joint_names)
        for joint, frame in zip(self._viser_urdf._joint_map_values, self._viser_urdf._joint_frames, strict=True):
            source = None
            multiplier, offset = 1.0, 0.0
            if joint.mimic is not None:
                source, multiplier, offset = joint.mimic.joint, joint.mimic.multiplier or 1.0, joint.mimic.offset or 0.0
            elif joint.type in ("revolute", "continuous", "prismatic"):
                source = joint.name
            index = names.index(source) if source in names else None
            origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, float)
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
            self._joints.append((frame, joint.type, index, multiplier, offset, origin, axis))
        self._last = np.full(len(self._joints), np.nan)
        self.update(model.pose("dressing_home"))

    def update(self, q: np.ndarray) -> int:
        """Send the frames whose joint value changed by more than eps; return how many were sent."""
        sent = 0
        for i, (frame, kind, index, mult, offset, origin, axis) in enumerate(self._joints):
            value = 0.0 if index is None else mult * float(q[index]) + offset
            if abs(value - self._last[i]) <= self._eps:
                continue
            self._last[i] = value
            T = origin.copy()
            if index is not None and kind == "prismatic":
                T[:3, 3] += origin[:3, :3] @ (axis * value)
            elif index is not None:
                T[:3, :3] = origin[:3, :3] @ _axis_angle_matrix(axis, value)
            frame.wxyz = wxyz_from_matrix(T[:3, :3])
            frame.position = T[:3, 3]
            sent += 1
        return sent

    @property
    def visible(self) -> bool:
        return self.root.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = value

    @property
    def viser_urdf(self) -> ViserUrdf:
        return self._viser_urdf
