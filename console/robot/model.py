"""The robot's kinematic and dynamic model: one URDF loaded once for pinocchio and for yourdfpy.

pinocchio does kinematics, Jacobians and inverse dynamics; yourdfpy keeps the parsed URDF for display.
Joint vectors ``q`` are in **our** order, ``RobotModel.joint_names`` (all actuated non-mimic joints:
torso, head, left arm, left hand, right arm, right hand), never in pinocchio's internal order; the
mapping lives in ``to_pin_q`` / ``from_pin_v`` only. Units: rad, m, Nm; poses are ``T_world_frame``
(4, 4) with the world at the floor under the robot (REP-103: x forward, y left, z up).

Threads: the pinocchio ``model`` is read-only after loading and shared. Each call needs a
``pinocchio.Data`` workspace; every method takes an optional ``data`` (from ``new_data()``) and
otherwise uses one private to the calling thread, so the control thread, the sim and the UI can
call the same ``RobotModel`` at once.
"""

from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from console.errors import UserError
from console.robot.state import ARM_JOINTS, CAMERA_FRAME, THUMB_TIP_FRAMES

DEFAULT_URDF = Path(__file__).resolve().parents[2] / "robot_description" / "airec.urdf"

TORSO_JOINTS = tuple(f"torso/joint_{i}" for i in (1, 2, 3))
HEAD_JOINTS = tuple(f"head/joint_{i}" for i in (1, 2, 3))
FINGERS = ("first", "second", "third")


def hand_joints(side: str) -> tuple[str, ...]:
    """Actuated (non-mimic) hand joints of one side: thumb joint_1..3, then each finger's joint_1."""
    return tuple(f"{side}_hand_thumb/joint_{i}" for i in (1, 2, 3)) + tuple(
        f"{side}_hand_{f}_finger/joint_1" for f in FINGERS
    )


def arm_joints(side: str) -> tuple[str, ...]:
    return tuple(f"{side}_arm/joint_{i}" for i in range(1, 8))


CANONICAL_JOINTS: tuple[str, ...] = (
    TORSO_JOINTS + HEAD_JOINTS + arm_joints("left") + hand_joints("left") + arm_joints("right") + hand_joints("right")
)
"""Our q order, for our URDF and for a manufacturer URDF with the same names (fingers optional)."""

REQUIRED_JOINTS: tuple[str, ...] = (
    TORSO_JOINTS + HEAD_JOINTS + ARM_JOINTS
    + tuple(f"{s}_hand_thumb/joint_{i}" for s in ("left", "right") for i in (1, 2, 3, 4))
)
REQUIRED_LINKS: tuple[str, ...] = THUMB_TIP_FRAMES + (CAMERA_FRAME,)

CAMERA_REF_SIZE = (1280, 960)  # px, the pinhole model of the see3CAM (assumption A in notes/airec.md)
CAMERA_REF_F = 463.0  # px at the reference size
CAMERA_REF_C = (640.0, 480.0)


@dataclass(frozen=True)
class DressingHome:
    """The dressing posture, in degrees (configurable; defaults from the paper and the sim config).

    Torso (-45, 100, 0) is the kinematically sensible reading of the paper's "0, -45, 100" (see
    notes/airec.md); the arm angles are used for both arms, which gives a mirror-symmetric posture.
    Hand angles are a pinch grasp (thumb-tip FSR 3 cm from the first fingertip FSR) of the sock rim;
    with open hands (0) the thumb tips sit at (0.22, +-0.26, 0.68) m, with the pinch at (0.20, +-0.20, 0.75).
    """

    torso_deg: tuple[float, float, float] = (-45.0, 100.0, 0.0)
    # The paper uses head (0, 37, 0) on the real wide-angle lens; with our pinhole camera model that looks
    # 88 deg down and the foot leaves the image (robot_description/README.md), so the default is 0.
    head_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    arm_deg: tuple[float, ...] = (35.0, -85.0, -60.0, 135.0, 150.0, 25.0, 23.0)
    thumb_deg: tuple[float, float, float] = (40.0, 20.0, 30.0)
    finger_deg: float = 70.0

    def __post_init__(self) -> None:
        if len(self.torso_deg) != 3 or len(self.head_deg) != 3 or len(self.arm_deg) != 7 or len(self.thumb_deg) != 3:
            raise UserError("dressing_home needs 3 torso, 3 head, 7 arm and 3 thumb angles (deg)")

    def angles_deg(self) -> dict[str, float]:
        """Joint name -> angle in degrees for every canonical joint."""
        out = dict(zip(TORSO_JOINTS, self.torso_deg, strict=True)) | dict(zip(HEAD_JOINTS, self.head_deg, strict=True))
        for side in ("left", "right"):
            out |= dict(zip(arm_joints(side), self.arm_deg, strict=True))
            out |= dict(zip(hand_joints(side), (*self.thumb_deg, self.finger_deg, self.finger_deg, self.finger_deg), strict=True))
        return out


@dataclass(frozen=True)
class LinkPrimitive:
    """One primitive shape of the robot for the ray caster (from the URDF visuals).

    kind "box": size = (x, y, z) full edge lengths; "cylinder": (radius, length) with its axis the
    shape frame's z; "sphere": (radius,). Metres. ``T_link_shape`` (4, 4) places the shape in the
    link frame; the world pose is ``link_poses(q)[link] @ T_link_shape``. ``rgba`` in 0..1.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    T_link_shape: np.ndarray
    rgba: tuple[float, float, float, float]


class RobotModel:
    """Kinematics, Jacobians and dynamics of the AIREC (or a manufacturer URDF with the same names)."""

    def __init__(self, urdf_path: Path, model: pin.Model, urdf, home: DressingHome) -> None:
        self.urdf_path = urdf_path
        self.model = model  # pinocchio model, read-only after load
        self.urdf = urdf  # yourdfpy.URDF (with the scene graph), for display
        self.home = home
        self._local = threading.local()

        names = [n for n in CANONICAL_JOINTS if model.existJointName(n)]
        self.joint_names: tuple[str, ...] = tuple(names)
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        jids = [model.getJointId(n) for n in names]
        for n, j in zip(names, jids, strict=True):
            if model.nqs[j] != 1 or model.nvs[j] != 1:
                raise UserError(f"URDF {urdf_path}: joint {n} must be revolute or prismatic (1 DOF)")
        self._pin_q = np.array([model.idx_qs[j] for j in jids], dtype=int)
        self._pin_v = np.array([model.idx_vs[j] for j in jids], dtype=int)
        if model.nq != len(names) or model.nv != len(names):
            raise UserError(f"URDF {urdf_path}: {model.nq} pinocchio DOF, expected {len(names)} actuated joints")
        self.n = len(names)
        self.lower = model.lowerPositionLimit[self._pin_q].copy()
        self.upper = model.upperPositionLimit[self._pin_q].copy()
        self.velocity_limit = model.velocityLimit[self._pin_v].copy()
        self.effort_limit = model.effortLimit[self._pin_v].copy()
        self.arm_indices = np.array([self._index[n] for n in ARM_JOINTS], dtype=int)
        self._frame_ids: dict[str, int] = {}
        self._link_names = tuple(
            f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name != "universe"
        )
        self._primitives: list[LinkPrimitive] | None = None

    # ---------------------------------------------------------------- loading
    @classmethod
    def load(cls, urdf_path: str | Path | None = None, home: DressingHome | None = None) -> RobotModel:
        """Load a URDF (None: ours, robot_description/airec.urdf). Bad files raise a one-line UserError."""
        path = Path(urdf_path) if urdf_path is not None else DEFAULT_URDF
        if not path.is_file():
            raise UserError(f"URDF not found: {path}")
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as e:
            raise UserError(f"malformed URDF {path}: {e}") from None
        if root.tag != "robot":
            raise UserError(f"malformed URDF {path}: root element is <{root.tag}>, not <robot>")
        joints = {j.get("name"): j.get("type") for j in root.iter("joint")}
        links = {link.get("name") for link in root.iter("link")}
        for name in REQUIRED_JOINTS:
            if name not in joints:
                raise UserError(f"URDF {path} lacks required joint {name}")
            if joints[name] not in ("revolute", "prismatic"):
                raise UserError(f"URDF {path}: joint {name} is {joints[name]}, it must be revolute")
        for name in REQUIRED_LINKS:
            if name not in links:
                raise UserError(f"URDF {path} lacks required link {name}")

        try:
            model = pin.buildModelFromUrdf(str(path), mimic=True)
        except (RuntimeError, ValueError) as e:
            raise UserError(f"URDF {path}: pinocchio cannot load it: {str(e).splitlines()[0]}") from None
        model = _lock_extra_joints(model)

        import yourdfpy  # heavy (trimesh); only needed here

        try:
            urdf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=True,
                                      build_collision_scene_graph=False, load_collision_meshes=False)
        except Exception as e:  # yourdfpy raises many kinds on bad content
            raise UserError(f"URDF {path}: yourdfpy cannot load it: {str(e).splitlines()[0]}") from None
        return cls(path, model, urdf, home or DressingHome())

    def new_data(self) -> pin.Data:
        """A fresh pinocchio workspace for one thread."""
        return self.model.createData()

    def workspace(self, data: pin.Data | None = None) -> pin.Data:
        """``data`` if given, else the calling thread's own pinocchio workspace."""
        if data is not None:
            return data
        d = getattr(self._local, "data", None)
        if d is None:
            d = self._local.data = self.model.createData()
        return d

    # ---------------------------------------------------------------- joint order
    def index(self, name: str) -> int:
        """Position of a joint in our q."""
        try:
            return self._index[name]
        except KeyError:
            raise UserError(f"unknown joint {name!r} (not an actuated joint of {self.urdf_path.name})") from None

    def has_joint(self, name: str) -> bool:
        return name in self._index

    @property
    def pin_v_indices(self) -> np.ndarray:
        """(n,) position of each of our joints in pinocchio's tangent vector (Jacobian columns)."""
        return self._pin_v

    def to_pin_q(self, q: np.ndarray) -> np.ndarray:
        """Our q (n,) -> pinocchio configuration (model.nq,). Mimic joints have no entry (nq 0 with mimic=True)."""
        q = self.check_q(q)
        out = np.empty(self.model.nq)
        out[self._pin_q] = q
        return out

    def from_pin_v(self, v: np.ndarray) -> np.ndarray:
        """A pinocchio tangent vector (model.nv,) or matrix (..., nv) -> our order (..., n)."""
        return np.asarray(v)[..., self._pin_v]

    def urdf_cfg(self, q: np.ndarray) -> np.ndarray:
        """Our q -> the yourdfpy/viser configuration, in ``urdf.actuated_joint_names`` order (locked joints 0)."""
        q = self.check_q(q)
        return np.array([q[self._index[n]] if n in self._index else 0.0 for n in self.urdf.actuated_joint_names])

    def check_q(self, q: np.ndarray) -> np.ndarray:
        """q as a float array of shape (n,); ValueError (a caller bug) otherwise."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"q must have shape ({self.n},), got {q.shape}")
        return q

    # ---------------------------------------------------------------- poses
    @property
    def named_poses(self) -> tuple[str, ...]:
        return ("zero", "dressing_home")

    def pose(self, name: str) -> np.ndarray:
        """A named joint configuration (n,) rad, clipped to the joint limits."""
        if name == "zero":
            q = np.zeros(self.n)
        elif name == "dressing_home":
            deg = self.home.angles_deg()
            q = np.array([math.radians(deg.get(n, 0.0)) for n in self.joint_names])
        else:
            raise UserError(f"unknown pose {name!r}; known: {', '.join(self.named_poses)}")
        return np.clip(q, self.lower, self.upper)

    # ---------------------------------------------------------------- kinematics
    def frame_id(self, frame: str) -> int:
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                raise UserError(f"unknown frame {frame!r} in {self.urdf_path.name}")
            fid = self._frame_ids[frame] = self.model.getFrameId(frame)
        return fid

    def forward(self, q: np.ndarray, data: pin.Data | None = None) -> pin.Data:
        """Run forward kinematics and all frame placements; returns the data (``data.oMf``)."""
        d = self.workspace(data)
        pin.framesForwardKinematics(self.model, d, self.to_pin_q(q))
        return d

    def frame_pose(self, q: np.ndarray, frame: str, data: pin.Data | None = None) -> np.ndarray:
        """T_world_frame (4, 4)."""
        d = self.workspace(data)
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, d, self.to_pin_q(q))
        return pin.updateFramePlacement(self.model, d, fid).homogeneous.copy()

    def frame_poses(self, q: np.ndarray, frames, data: pin.Data | None = None) -> np.ndarray:
        """(k, 4, 4) T_world_frame of each frame, one FK pass."""
        d = self.workspace(data)
        ids = [self.frame_id(f) for f in frames]
        pin.forwardKinematics(self.model, d, self.to_pin_q(q))
        return np.stack([pin.updateFramePlacement(self.model, d, i).homogeneous for i in ids])

    def thumb_tips(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """(2, 3) world positions (m) of the thumb-tip FSRs, left then right."""
        return self.frame_poses(q, THUMB_TIP_FRAMES, data)[:, :3, 3]

    def camera_pose(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """T_world_camera (4, 4) of the head camera's optical frame (z forward, x right, y down)."""
        return self.frame_pose(q, CAMERA_FRAME, data)

    @staticmethod
    def camera_intrinsics(width: int, height: int) -> np.ndarray:
        """(3, 3) pinhole K of the head camera at an image size (px); the 1280x960 model scaled."""
        if width <= 0 or height <= 0:
            raise UserError(f"camera size must be positive, got {width}x{height}")
        sx, sy = width / CAMERA_REF_SIZE[0], height / CAMERA_REF_SIZE[1]
        return np.array([
            [CAMERA_REF_F * sx, 0.0, CAMERA_REF_C[0] * sx],
            [0.0, CAMERA_REF_F * sy, CAMERA_REF_C[1] * sy],
            [0.0, 0.0, 1.0],
        ])

    @property
    def link_names(self) -> tuple[str, ...]:
        return self._link_names

    def link_poses(self, q: np.ndarray, data: pin.Data | None = None) -> dict[str, np.ndarray]:
        """T_world_link (4, 4) of every URDF link."""
        d = self.forward(q, data)
        return {n: d.oMf[self.frame_id(n)].homogeneous.copy() for n in self._link_names}

    def link_primitives(self) -> list[LinkPrimitive]:
        """The robot as primitives, parsed once from the URDF visuals (meshes become their bounding box)."""
        if self._primitives is None:
            self._primitives = _primitives(self.urdf, self.urdf_path, set(self._link_names))
        return list(self._primitives)

    # ---------------------------------------------------------------- Jacobians and dynamics
    def frame_jacobian(self, q: np.ndarray, frame: str, data: pin.Data | None = None) -> np.ndarray:
        """(6, n) Jacobian of the frame, LOCAL_WORLD_ALIGNED (linear rows first), columns in our q order."""
        d = self.workspace(data)
        J = pin.computeFrameJacobian(self.model, d, self.to_pin_q(q), self.frame_id(frame),
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return self.from_pin_v(J)

    def thumb_jacobians(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """(2, 3, n) translational Jacobians of the left and right thumb-tip FSRs (world axes)."""
        d = self.workspace(data)
        pin.computeJointJacobians(self.model, d, self.to_pin_q(q))
        pin.updateFramePlacements(self.model, d)
        out = np.empty((2, 3, self.n))
        for k, f in enumerate(THUMB_TIP_FRAMES):
            J = pin.getFrameJacobian(self.model, d, self.frame_id(f), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[k] = self.from_pin_v(J[:3])
        return out

    def gravity_torque(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """(n,) Nm joint torques that hold the robot still against gravity."""
        d = self.workspace(data)
        return self.from_pin_v(pin.computeGeneralizedGravity(self.model, d, self.to_pin_q(q))).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                         data: pin.Data | None = None) -> np.ndarray:
        """(n,) Nm torques for the motion (q, dq rad/s, ddq rad/s^2) by RNEA (gravity included)."""
        d = self.workspace(data)
        v = np.zeros(self.model.nv)
        a = np.zeros(self.model.nv)
        v[self._pin_v] = self.check_q(dq)
        a[self._pin_v] = self.check_q(ddq)
        return self.from_pin_v(pin.rnea(self.model, d, self.to_pin_q(q), v, a)).copy()


def _lock_extra_joints(model: pin.Model) -> pin.Model:
    """Fix every moving joint that is not ours (a manufacturer URDF's mobile base, wheels) at zero."""
    keep = set(CANONICAL_JOINTS)
    extra = []
    for j in range(1, model.njoints):
        name = model.names[j]
        if name in keep or model.nqs[j] == 0:  # ours, or a mimic joint (no configuration of its own)
            continue
        extra.append(j)
    if not extra:
        return model
    return pin.buildReducedModel(model, extra, pin.neutral(model))


def urdf_visuals(urdf):
    """Every ``<visual>`` of the URDF as (link name, T_link_visual (4, 4), rgba or None, geometry).

    Named materials are resolved; ``rgba`` is None when the visual has no colour (a mesh may carry its
    own). ``geometry`` is yourdfpy's: see ``primitive_size`` for boxes, cylinders and spheres."""
    materials = {m.name: m for m in (urdf.robot.materials or []) if m.name}
    for link in urdf.robot.links:
        for vis in link.visuals:
            T = np.array(vis.origin, dtype=float) if vis.origin is not None else np.eye(4)
            rgba = None
            mat = vis.material
            if mat is not None:
                color = mat.color if mat.color is not None else getattr(materials.get(mat.name), "color", None)
                if color is not None:
                    rgba = tuple(float(c) for c in color.rgba)
            yield link.name, T, rgba, vis.geometry


def primitive_size(geometry) -> tuple[str, tuple[float, ...]] | None:
    """(kind, size) of a box (full edges), cylinder (radius, length along z) or sphere (radius); None else."""
    if geometry.box is not None:
        return "box", tuple(float(s) for s in geometry.box.size)
    if geometry.cylinder is not None:
        return "cylinder", (float(geometry.cylinder.radius), float(geometry.cylinder.length))
    if geometry.sphere is not None:
        return "sphere", (float(geometry.sphere.radius),)
    return None


def _primitives(urdf, urdf_path: Path, links: set[str]) -> list[LinkPrimitive]:
    out: list[LinkPrimitive] = []
    for link, T, rgba, g in urdf_visuals(urdf):
        if link not in links:
            continue
        rgba = rgba or (0.8, 0.8, 0.8, 1.0)
        if (primitive := primitive_size(g)) is not None:
            out.append(LinkPrimitive(link, *primitive, T, rgba))
        elif g.mesh is not None:
            box = _mesh_box(urdf_path, g.mesh, T, link, rgba)
            if box is not None:
                out.append(box)
    return out


def _mesh_box(urdf_path: Path, mesh, T_link_visual: np.ndarray, link: str, rgba) -> LinkPrimitive | None:
    """A mesh visual as its axis-aligned bounding box in the visual frame (scaled); None if unreadable."""
    import trimesh
    import yourdfpy

    try:
        loaded = trimesh.load(yourdfpy.filename_handler_magic(mesh.filename, dir=str(urdf_path.parent)),
                              force="mesh")
        lo, hi = np.asarray(loaded.bounds, dtype=float)
    except Exception:  # missing or unreadable mesh file: the display logs it; the ray caster skips it
        return None
    scale = np.asarray(mesh.scale if mesh.scale is not None else 1.0, dtype=float) * np.ones(3)
    lo, hi = np.minimum(lo * scale, hi * scale), np.maximum(lo * scale, hi * scale)
    T = T_link_visual.copy()
    T[:3, 3] = T_link_visual[:3, 3] + T_link_visual[:3, :3] @ ((lo + hi) / 2)
    return LinkPrimitive(link, "box", tuple(float(v) for v in hi - lo), T, rgba)
