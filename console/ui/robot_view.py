"""The robot drawn live in the 3D view: our own small URDF view, built on viser's public scene API.

viser's ``ViserUrdf`` (viser/extras/_urdf.py) calls itself "a self-contained example that uses only basic
Viser features. It can be copied and modified": this is that copy, cut to what the console needs.

- One scene frame per URDF link, nested like the kinematic tree under ``root``
  (``/robot/world/base_footprint/...``; a ``/`` inside a link name becomes ``.``). A link frame's pose
  is its joint's pose in the parent link: ``T_parent_child = origin @ motion(value)``, with
  ``motion`` a rotation about the joint axis (revolute, continuous) or a translation along it
  (prismatic), the axis normalised as pinocchio does. Fixed joints, and joints the model locks
  (``RobotModel`` fixes a manufacturer URDF's extra joints at zero), are placed once, never sent again.
- Each link's ``<visual>`` elements become children of its frame: boxes, cylinders (axis = local z,
  as in URDF and in viser's ``add_cylinder``) and spheres as viser primitives (a few bytes each, no
  vertices on the wire); mesh files as meshes, loaded with trimesh once per model and shared by every
  view of it, in the material colour or, without one, their own colours (as ``ViserUrdf`` shows them).
- ``update(q)`` sends only the frames whose joint value moved by more than ``eps``, so the 20 Hz
  publish costs a few messages, not a scene rebuild (``ViserUrdf.update_cfg`` redoes a scene-graph
  lookup per joint, ~30 ms, see notes/viser.md).

Threads: a view is built in viser's connect callback and updated by the UI render thread; one view
is used by one thread at a time. The shape cache is shared and locked.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from console.robot.model import RobotModel, primitive_size, urdf_visuals
from console.robot.transforms import wxyz_from_matrix

DEFAULT_RGBA = (0.8, 0.8, 0.8, 1.0)  # a primitive without a material colour


@dataclass(frozen=True)
class Shape:
    """One ``<visual>`` of one link, ready to send.

    kind "box": ``size`` = full edge lengths (x, y, z); "cylinder": (radius, length) along local z;
    "sphere": (radius,); "mesh": ``mesh``, a trimesh.Trimesh in the shape frame with the URDF scale
    applied. Metres. ``T_link_shape`` (4, 4); ``rgba`` in 0..1, None when the URDF gives no colour."""

    link: str
    kind: str
    size: tuple[float, ...]
    T_link_shape: np.ndarray
    rgba: tuple[float, float, float, float] | None
    mesh: object | None = None  # trimesh.Trimesh (imported lazily: heavy)


@dataclass(frozen=True)
class _Joint:
    """A moving joint: the child link's frame handle and how ``q`` drives it."""

    frame: viser.FrameHandle
    kind: str  # "revolute" | "continuous" | "prismatic"
    index: int  # into q (the primary joint's index for a mimic joint)
    multiplier: float
    offset: float
    origin: np.ndarray  # (4, 4) T_parent_joint
    axis: np.ndarray  # (3,) unit, in the joint frame


_MOVING = ("revolute", "continuous", "prismatic")
_shapes_lock = threading.Lock()
_shapes_cache: weakref.WeakKeyDictionary[RobotModel, tuple[Shape, ...]] = weakref.WeakKeyDictionary()


def link_shapes(model: RobotModel) -> tuple[Shape, ...]:
    """Every visual of every link of the model's URDF, parsed once per model (meshes loaded then)."""
    with _shapes_lock:
        shapes = _shapes_cache.get(model)
        if shapes is None:
            shapes = _shapes_cache[model] = tuple(_parse_shapes(model.urdf, model.urdf_path))
        return shapes


def joint_motion(kind: str, axis: np.ndarray, value: float) -> np.ndarray:
    """(4, 4) motion of a joint at ``value`` (rad or m) in its own frame: Rodrigues about, or a shift
    along, the unit ``axis``."""
    T = np.eye(4)
    if kind == "prismatic":
        T[:3, 3] = axis * value
        return T
    x, y, z = axis
    c, s = np.cos(value), np.sin(value)
    C = 1.0 - c
    T[:3, :3] = [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]
    return T


class RobotView:
    """One robot in the scene (the live one, or a ghost for replay), moved by joint vectors.

    ``target`` is the server (everyone sees it) or one client (only that browser does). ``color``
    (RGB or RGBA in 0..1) paints every shape, e.g. a translucent ghost; None keeps the URDF colours.
    ``frames`` maps each URDF link to its scene frame, ``shapes`` each link with visuals to its nodes.
    """

    def __init__(self, target: viser.ViserServer | viser.ClientHandle, model: RobotModel, root: str = "/robot",
                 color: tuple[float, ...] | None = None, eps: float = 1e-4):
        if not root.startswith("/") or root.endswith("/"):
            raise ValueError(f"root must look like /name, got {root!r}")
        self.model = model
        self.root = target.scene.add_frame(root, show_axes=False)
        self._eps = eps
        urdf = model.urdf
        names = {n: i for i, n in enumerate(model.joint_names)}
        joint_of = {j.child: j for j in urdf.robot.joints}
        children: dict[str, list] = {}
        for j in urdf.robot.joints:
            children.setdefault(j.parent, []).append(j)

        self.frames: dict[str, viser.FrameHandle] = {}
        self._joints: list[_Joint] = []
        node_of = {}
        order = [urdf.base_link]  # parents before children, so every frame's parent exists when it is added
        for link in order:
            joint = joint_of.get(link)
            parent = root if joint is None else node_of[joint.parent]
            node_of[link] = f"{parent}/{link.replace('/', '.')}"
            origin = np.eye(4) if joint is None or joint.origin is None else np.asarray(joint.origin, float)
            self.frames[link] = target.scene.add_frame(node_of[link], show_axes=False,
                                                       wxyz=wxyz_from_matrix(origin[:3, :3]), position=origin[:3, 3])
            moving = self._moving(joint, names, self.frames[link], origin)
            if moving is not None:
                self._joints.append(moving)
            order.extend(j.child for j in children.get(link, ()))

        self.shapes: dict[str, list[viser.SceneNodeHandle]] = {}
        for k, shape in enumerate(link_shapes(model)):
            if shape.link in node_of:
                handle = _add_shape(target, f"{node_of[shape.link]}/visual_{k}", shape, color)
                self.shapes.setdefault(shape.link, []).append(handle)
        self._last = np.full(len(self._joints), np.nan)
        self.update(model.pose("dressing_home"))

    @staticmethod
    def _moving(joint, names: dict[str, int], frame: viser.FrameHandle, origin: np.ndarray) -> _Joint | None:
        if joint is None or joint.type not in _MOVING:
            return None  # fixed (or floating/planar, which the model locks at zero): placed once
        source, multiplier, offset = joint.name, 1.0, 0.0
        if joint.mimic is not None:
            source = joint.mimic.joint
            multiplier = 1.0 if joint.mimic.multiplier is None else float(joint.mimic.multiplier)
            offset = 0.0 if joint.mimic.offset is None else float(joint.mimic.offset)
        if source not in names:
            return None  # a joint the model locks at zero
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
        return _Joint(frame, joint.type, names[source], multiplier, offset, origin, axis / np.linalg.norm(axis))

    def update(self, q: np.ndarray) -> int:
        """Send the frames whose joint value changed by more than eps; return how many were sent.

        ``q`` (n,) rad/m in ``RobotModel.joint_names`` order."""
        q = self.model.check_q(q)
        sent = 0
        for i, j in enumerate(self._joints):
            value = j.multiplier * q[j.index] + j.offset
            if abs(value - self._last[i]) <= self._eps:
                continue
            self._last[i] = value
            T = j.origin @ joint_motion(j.kind, j.axis, value)
            if j.kind == "prismatic":  # a shift along the axis: the rotation stays the origin's
                j.frame.position = T[:3, 3]
            else:  # a rotation about an axis through the origin: the position stays the origin's
                j.frame.wxyz = wxyz_from_matrix(T[:3, :3])
            sent += 1
        return sent

    @property
    def visible(self) -> bool:
        return self.root.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = value

    def remove(self) -> None:
        """Take the robot out of the scene (its frames and shapes go with the root)."""
        self.root.remove()


def _add_shape(target, name: str, shape: Shape, color: tuple[float, ...] | None) -> viser.SceneNodeHandle:
    pose = dict(wxyz=wxyz_from_matrix(shape.T_link_shape[:3, :3]), position=shape.T_link_shape[:3, 3])
    scene = target.scene
    rgba = tuple(color) + (1.0,) * (4 - len(color)) if color is not None else shape.rgba
    if rgba is None and shape.kind == "mesh":
        return scene.add_mesh_trimesh(name, shape.mesh, **pose)  # the mesh file's own colours
    rgba = rgba or DEFAULT_RGBA
    rgb, opacity = tuple(float(c) for c in rgba[:3]), (None if rgba[3] >= 1.0 else float(rgba[3]))
    if shape.kind == "box":
        return scene.add_box(name, color=rgb, dimensions=shape.size, opacity=opacity, **pose)
    if shape.kind == "cylinder":
        radius, length = shape.size
        return scene.add_cylinder(name, radius=radius, height=length, color=rgb, opacity=opacity, **pose)
    if shape.kind == "sphere":
        return scene.add_icosphere(name, radius=shape.size[0], color=rgb, opacity=opacity, **pose)
    return scene.add_mesh_simple(name, shape.mesh.vertices, shape.mesh.faces, color=rgb, opacity=opacity, **pose)


def _parse_shapes(urdf, urdf_path: Path) -> list[Shape]:
    out: list[Shape] = []
    for link, T, rgba, g in urdf_visuals(urdf):
        if (primitive := primitive_size(g)) is not None:
            out.append(Shape(link, *primitive, T, rgba))
        elif g.mesh is not None and (mesh := _load_mesh(urdf_path, g.mesh)) is not None:
            out.append(Shape(link, "mesh", (), T, rgba, mesh))
    return out


def _load_mesh(urdf_path: Path, mesh):
    """A URDF mesh file as one trimesh.Trimesh with its scale applied; None if it cannot be read."""
    import trimesh
    import yourdfpy

    try:
        loaded = trimesh.load(yourdfpy.filename_handler_magic(mesh.filename, dir=str(urdf_path.parent)),
                              force="mesh")
    except Exception:  # a missing or unreadable file: yourdfpy already warned when the model loaded
        return None
    if mesh.scale is not None:
        S = np.eye(4)
        S[:3, :3] = np.diag(np.asarray(mesh.scale, float) * np.ones(3))
        loaded.apply_transform(S)  # trimesh flips the winding for a mirroring scale
    return loaded
