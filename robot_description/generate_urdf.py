"""Write ``airec.urdf``: our own primitive-geometry model of Dry-AIREC (run from the repo root).

    .venv/bin/python robot_description/generate_urdf.py

The kinematic numbers are facts taken from notes/airec.md (see README.md beside this file for the
source of every number); the geometry is boxes, cylinders and spheres of our own. No mesh or file of
the manufacturer is copied. Conventions: REP-103 (x forward, y left, z up, floor z = 0); every
joint frame is world-aligned at the zero pose (rpy = 0), so ``xyz`` is the offset from the parent
joint and ``axis`` a world axis. The right side is the mirror of the left: position (x, -y, z),
axis (-ax, ay, -az). Only the camera optical frame is rotated.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

OUT = Path(__file__).with_name("airec.urdf")

Vec = tuple[float, float, float]

MATERIALS = {
    "white": (0.93, 0.93, 0.95, 1.0),
    "grey": (0.62, 0.64, 0.68, 1.0),
    "dark": (0.20, 0.21, 0.24, 1.0),
    "lens": (0.05, 0.05, 0.07, 1.0),
}

HAND_EFFORT, HAND_VEL = 1.5, 75.0  # Nm, deg/s (S)

# (name, parent link, xyz from parent joint, axis, lower deg, upper deg, vel deg/s, effort Nm)   (S)
TORSO_HEAD = [
    ("torso/joint_1", "torso/link_0", (0.025, 0.0, 0.4201), (0, 1, 0), -45, 45, 50, 700),
    ("torso/joint_2", "torso/link_1", (0.0, 0.0, 0.500), (0, 1, 0), -50, 105, 90, 700),
    ("torso/joint_3", "torso/link_2", (0.0, 0.0, 0.0), (0, 0, 1), -100, 100, 90, 700),
    ("head/joint_1", "torso/link_3", (0.0, 0.0, 0.545), (0, 0, 1), -90, 90, 320, 8),
    ("head/joint_2", "head/link_1", (-0.020, 0.0, 0.0), (0, 1, 0), -50, 50, 270, 8),
    ("head/joint_3", "head/link_2", (0.0, 0.0, 0.041), (1, 0, 0), -40, 40, 220, 8),
]

# left arm: (xyz from parent joint, axis left, lower, upper, vel, effort)   (S)
ARM_LEFT = [
    ((0.0, 0.250, 0.400), (0, -1, 0), -70, 240, 150, 220),
    ((0.0, 0.0, -0.010), (-1, 0, 0), -125, 20, 150, 220),
    ((0.0, 0.010, -0.335), (0, 0, 1), -120, 120, 190, 110),
    ((0.020, 0.0, 0.0), (0, -1, 0), -10, 140, 190, 110),
    ((-0.020, 0.0, -0.345), (0, 0, 1), -170, 170, 230, 50),
    ((0.0, 0.0, 0.0), (-1, 0, 0), -90, 90, 230, 50),
    ((-0.010, -0.0635, 0.0), (0, 1, 0), -10, 90, 230, 30),
]

# Masses (S, kg); hand split and finger links (A).
MASS = {
    "base_link": 51.7 + 4 * 1.6,
    "torso/link_0": 11.3, "torso/link_1": 14.1, "torso/link_2": 9.8, "torso/link_3": 19.8,
    "head/link_1": 0.58, "head/link_2": 0.44, "head/link_3": 1.43,
    "arm": (4.40, 4.97, 3.88, 3.17, 2.37, 1.61, 0.36),
    "hand_base": 1.60,  # of "hand about 1.9" (S); the rest sits in the 10 finger/thumb links (A)
    "finger_link": 0.03,
}

HAND_BASE_FROM_J7 = (0.0, 0.0155, 0.0)  # left_hand/base_link from left_arm/link_tip (S)
PALM_FROM_HAND_BASE = (0.0, 0.0, -0.18)  # (S)
THUMB_AXIS_2 = (0.178, 0.684, 0.707)
THUMB_AXIS_3 = (0.178, 0.684, -0.707)
# thumb chain, left: (joint suffix, xyz from parent joint, axis, upper deg, mimic of)  (S)
THUMB = [
    ("joint_1", (0.0400, 0.0215, -0.1020), (0, 0, -1), 76, None),  # from arm j7
    ("joint_2", (0.0086, -0.0052, 0.0), THUMB_AXIS_2, 35, None),
    ("joint_3", (0.0382, -0.0099, 0.0), THUMB_AXIS_3, 50, None),
    ("joint_4", (0.0405, -0.0111, -0.0006), THUMB_AXIS_3, 50, "joint_3"),
]
THUMB_FSR = (0.0212, -0.0147, -0.0090)  # from thumb joint_4 (S)
THUMB_CAPSULE_R, THUMB_CAPSULE_L = 0.024, (0.01, 0.04, 0.042, 0.035)  # (S sizes)
# fingers, left: (name, joint_1 xyz from arm j7, joint_2 xyz from joint_1, axis)  (S)
FINGERS = [
    ("first", (0.0475, 0.0155, -0.1674), (0.0067, 0.0035, -0.0475), (-0.990, 0.0, -0.139)),
    ("second", (0.0100, 0.0155, -0.1800), (0.0, 0.0035, -0.048), (-1.0, 0.0, 0.0)),
    ("third", (-0.0275, 0.0155, -0.1674), (-0.0067, 0.0035, -0.0475), (-0.990, 0.0, 0.139)),
]
FINGER_TIP = 0.055  # fingertip FSR beyond joint_2 along the finger (S length, direction A)
FINGER_CAPSULES = ((0.024, 0.048), (0.023, 0.06))  # (r, l) link_1, link_2 (S)

CAMERAS = {  # from head/link_tip (S/C)
    "head/see3cam_right": (0.120, -0.042, 0.060),
    "head/see3cam_left": (0.120, 0.042, 0.060),
}


def fmt(v) -> str:
    return " ".join(f"{x:.10g}" if abs(x) > 1e-12 else "0" for x in v)


def add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def unit(v) -> Vec:
    n = math.sqrt(sum(x * x for x in v))
    return (v[0] / n, v[1] / n, v[2] / n)


def rpy_z_to(d: Vec) -> Vec:
    """rpy (fixed-axis XYZ) that turns +z onto the unit vector d (for cylinders along d)."""
    dx, dy, dz = unit(d)
    # R = Rz(yaw) Ry(pitch): z -> (cos yaw sin pitch, sin yaw sin pitch, cos pitch)
    pitch = math.acos(max(-1.0, min(1.0, dz)))
    yaw = math.atan2(dy, dx) if abs(math.sin(pitch)) > 1e-9 else 0.0
    return (0.0, pitch, yaw)


AXIS_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


class Shape:
    """One primitive: kind 'box' (size x y z), 'cylinder' (radius, length along local z), 'sphere'."""

    def __init__(self, kind: str, size: tuple, xyz: Vec, rpy: Vec = (0.0, 0.0, 0.0), material="white"):
        self.kind, self.size, self.xyz, self.rpy, self.material = kind, size, xyz, rpy, material

    def geometry(self) -> str:
        if self.kind == "box":
            return f'<box size="{fmt(self.size)}"/>'
        if self.kind == "cylinder":
            return f'<cylinder radius="{self.size[0]:.6g}" length="{self.size[1]:.6g}"/>'
        return f'<sphere radius="{self.size[0]:.6g}"/>'

    def inertia(self, m: float) -> Vec:
        """Principal moments about the shape's own frame (solid body)."""
        if self.kind == "box":
            x, y, z = self.size
            return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)
        if self.kind == "cylinder":
            r, h = self.size
            a = m * (3 * r * r + h * h) / 12
            return (a, a, m * r * r / 2)
        r = self.size[0]
        return (2 * m * r * r / 5,) * 3


def mirror(v: Vec) -> Vec:
    return (v[0], -v[1], v[2])


def mirror_axis(a: Vec) -> Vec:
    return (-a[0], a[1], -a[2])


def mirror_rpy(rpy: Vec) -> Vec:
    """Mirror a shape orientation in the xz-plane: for our symmetric primitives R -> S R S, S = diag(1,-1,1)
    equals rpy (-r, p, -y)."""
    return (-rpy[0], rpy[1], -rpy[2])


class Writer:
    def __init__(self) -> None:
        self.lines: list[str] = ['<?xml version="1.0"?>', '<robot name="airec">']
        for name, rgba in MATERIALS.items():
            self.lines.append(f'  <material name="{name}"><color rgba="{fmt(rgba)}"/></material>')

    def link(self, name: str, shapes: list[Shape] = (), mass: float | None = None) -> None:
        out = [f"  <link name={quoteattr(name)}>"]
        if mass is not None:
            out += self._inertial(shapes, mass)
        for s in shapes:
            origin = f'<origin xyz="{fmt(s.xyz)}" rpy="{fmt(s.rpy)}"/>'
            out.append(f"    <visual>{origin}<geometry>{s.geometry()}</geometry>"
                       f'<material name="{s.material}"/></visual>')
            out.append(f"    <collision>{origin}<geometry>{s.geometry()}</geometry></collision>")
        out.append("  </link>")
        self.lines += out

    @staticmethod
    def _inertial(shapes: list[Shape], mass: float) -> list[str]:
        """Mass at the first (main) shape's centre with its solid-body inertia; a small sphere if none."""
        main = shapes[0] if shapes else Shape("sphere", (0.02,), (0.0, 0.0, 0.0))
        ixx, iyy, izz = main.inertia(mass)
        return [
            f'    <inertial><origin xyz="{fmt(main.xyz)}" rpy="{fmt(main.rpy)}"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>'
        ]

    def joint(self, name, kind, parent, child, xyz: Vec, axis: Vec | None = None, limits=None,
              mimic: str | None = None, rpy: Vec = (0.0, 0.0, 0.0)) -> None:
        out = [f"  <joint name={quoteattr(name)} type=\"{kind}\">",
               f"    <parent link={quoteattr(parent)}/><child link={quoteattr(child)}/>",
               f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>']
        if axis is not None:
            out.append(f'    <axis xyz="{fmt(axis)}"/>')
        if limits is not None:
            lo, hi, vel, eff = limits
            out.append(f'    <limit lower="{math.radians(lo):.9g}" upper="{math.radians(hi):.9g}" '
                       f'velocity="{math.radians(vel):.9g}" effort="{eff:.6g}"/>')
        if mimic is not None:
            out.append(f'    <mimic joint={quoteattr(mimic)} multiplier="1" offset="0"/>')
        out.append("  </joint>")
        self.lines += out

    def text(self) -> str:
        return "\n".join(self.lines + ["</robot>", ""])


def capsule(a: Vec, b: Vec, r: float, length: float, material: str) -> list[Shape]:
    """A capsule from a along (b - a) of the given straight length: cylinder + end sphere (A)."""
    d = unit(sub(b, a))
    mid = tuple(a[i] + d[i] * length / 2 for i in range(3))
    end = tuple(a[i] + d[i] * length for i in range(3))
    return [Shape("cylinder", (r, length), mid, rpy_z_to(d), material), Shape("sphere", (r,), end, material=material)]


def build() -> str:
    w = Writer()
    w.link("world")
    w.joint("world_joint", "fixed", "world", "base_footprint", (0.0, 0.0, 0.0))
    w.link("base_footprint")
    w.joint("base_joint", "fixed", "base_footprint", "base_link", (0.0, 0.0, 0.0))
    wheels = []
    for sx in (1, -1):
        for sy in (1, -1):
            # omni wheels in an X layout: axle at 45 deg in the xy-plane
            wheels.append(Shape("cylinder", (0.10, 0.05), (0.2015 * sx, 0.2015 * sy, 0.1016),
                                (math.pi / 2, 0.0, math.atan2(sy, sx) - math.pi / 2), "dark"))
    w.link("base_link", [Shape("box", (0.64, 0.64, 0.265), (0.0, 0.0, 0.1625), material="grey")] + wheels,
           MASS["base_link"])
    w.joint("base/joint_tip", "fixed", "base_link", "base/link_tip", (0.0, 0.0, 0.2951))
    w.link("base/link_tip")
    w.joint("torso/joint_0", "fixed", "base/link_tip", "torso/link_0", (0.0, 0.0, 0.0))
    w.link("torso/link_0", [Shape("box", (0.30, 0.30, 0.21), (0.025, 0.0, 0.40 - 0.2951), material="dark")],
           MASS["torso/link_0"])

    torso_shapes = {
        "torso/link_1": [Shape("box", (0.18, 0.23, 0.66), (0.02, 0.0, 0.25))],
        "torso/link_2": [Shape("cylinder", (0.092, 0.22), (0.0, 0.0, 0.026), material="dark")],
        "torso/link_3": [Shape("box", (0.36, 0.355, 0.44), (-0.043, 0.0, 0.31))],
        "head/link_1": [Shape("box", (0.098, 0.078, 0.089), (-0.01, 0.0, -0.005), material="dark")],
        "head/link_2": [Shape("box", (0.083, 0.09, 0.12), (0.0, 0.0, 0.02), material="dark")],
        # face box 0.23 deep (S) trimmed to 0.205 so its front (x 0.110) sits behind the lenses at x 0.120 (A)
        "head/link_3": [Shape("box", (0.205, 0.225, 0.195), (0.0075, 0.0, 0.05))],
    }
    # torso/joint_1 is given from the floor; torso/link_0 hangs at base/link_tip (z 0.2951)
    for name, parent, xyz, axis, lo, hi, vel, eff in TORSO_HEAD:
        if name == "torso/joint_1":
            xyz = (xyz[0], xyz[1], xyz[2] - 0.2951)
        child = name.replace("joint", "link")
        w.joint(name, "revolute", parent, child, xyz, axis, (lo, hi, vel, eff))
        w.link(child, torso_shapes[child], MASS[child])

    w.joint("head/joint_tip", "fixed", "head/link_3", "head/link_tip", (0.0, 0.0, 0.0))
    w.link("head/link_tip")
    for cam, xyz in CAMERAS.items():
        w.joint(f"{cam}_joint", "fixed", "head/link_tip", cam, xyz)
        w.link(cam, [Shape("cylinder", (0.012, 0.012), (0.0, 0.0, 0.0), AXIS_RPY["x"], "lens")])
        # ROS optical frame: z forward (= +x of the head), x right (-y), y down (-z)
        w.joint(f"{cam}_optical_joint", "fixed", cam, f"{cam}_optical", (0.0, 0.0, 0.0),
                rpy=(-math.pi / 2, 0.0, -math.pi / 2))
        w.link(f"{cam}_optical")

    for side in ("left", "right"):
        arm(w, side)
    return w.text()


def arm(w: Writer, side: str) -> None:
    left = side == "left"
    P = (lambda v: v) if left else mirror  # noqa: E731 - position mirror
    A = (lambda v: v) if left else mirror_axis  # noqa: E731 - axis mirror
    R = (lambda v: v) if left else mirror_rpy  # noqa: E731 - shape orientation mirror
    out = 1.0 if left else -1.0  # +y is outboard on the left

    arm_shapes = [
        [Shape("cylinder", (0.078, 0.22), (0.0, -0.023 * out, -0.01), AXIS_RPY["y"])],
        [Shape("box", (0.20, 0.18, 0.22), (0.0, 0.005 * out, -0.027), material="dark")],
        [Shape("cylinder", (0.076, 0.30), (0.01, 0.0, 0.07))],
        [Shape("cylinder", (0.085, 0.27), (-0.01, 0.0, -0.064), material="dark")],
        [Shape("cylinder", (0.07, 0.23), (0.02, 0.0, 0.05))],
        [Shape("sphere", (0.068,), (0.0, 0.0, 0.0), material="dark")],
        [Shape("cylinder", (0.047, 0.045), (0.0, 0.011 * out, 0.0), AXIS_RPY["y"], "grey")],
    ]
    parent = "torso/link_3"
    for i, (xyz, axis, lo, hi, vel, eff) in enumerate(ARM_LEFT, start=1):
        child = f"{side}_arm/link_{i}"
        w.joint(f"{side}_arm/joint_{i}", "revolute", parent, child, P(xyz), A(axis), (lo, hi, vel, eff))
        w.link(child, arm_shapes[i - 1], MASS["arm"][i - 1])
        parent = child
    w.joint(f"{side}_arm/joint_tip", "fixed", parent, f"{side}_arm/link_tip", (0.0, 0.0, 0.0))
    w.link(f"{side}_arm/link_tip")

    hand = f"{side}_hand/base_link"
    w.joint(f"{side}_hand/base_joint", "fixed", f"{side}_arm/link_tip", hand, P(HAND_BASE_FROM_J7))
    w.link(hand, [Shape("box", (0.153, 0.124, 0.276), P((0.01, 0.032, -0.085)), material="grey")],
           MASS["hand_base"])
    w.joint(f"{side}_hand/palm_joint", "fixed", hand, f"{side}_hand/palm_link", P(PALM_FROM_HAND_BASE))
    w.link(f"{side}_hand/palm_link")

    # thumb: positions of each joint relative to the previous one; the first is given from arm j7
    parent = hand
    points = []
    acc = sub(THUMB[0][1], HAND_BASE_FROM_J7)
    for _, xyz, _, _, _ in THUMB[1:]:
        points.append(acc)
        acc = add(acc, xyz)
    points.append(acc)
    points.append(add(acc, THUMB_FSR))  # FSR, in hand-base coordinates
    for k, (suffix, xyz, axis, hi, mimic) in enumerate(THUMB):
        rel = sub(THUMB[0][1], HAND_BASE_FROM_J7) if k == 0 else xyz
        child = f"{side}_hand_thumb/link_{k + 1}"
        w.joint(f"{side}_hand_thumb/{suffix}", "revolute", parent, child, P(rel), A(unit(axis)),
                (0, hi, HAND_VEL, HAND_EFFORT), mimic=None if mimic is None else f"{side}_hand_thumb/{mimic}")
        a, b = points[k], points[k + 1]
        shapes = capsule((0.0, 0.0, 0.0), sub(b, a), THUMB_CAPSULE_R, THUMB_CAPSULE_L[k], "dark")
        w.link(child, [Shape(s.kind, s.size, P(s.xyz), R(s.rpy), s.material) for s in shapes],
               MASS["finger_link"])
        parent = child
    w.joint(f"{side}_hand_thumb/joint_tip_fsr_gpai_port", "fixed", parent,
            f"{side}_hand_thumb/link_tip_fsr_gpai_port", P(THUMB_FSR))
    w.link(f"{side}_hand_thumb/link_tip_fsr_gpai_port")

    for name, j1, j2, axis in FINGERS:
        base = f"{side}_hand_{name}_finger"
        tip_dir = unit(j2)
        tip = tuple(tip_dir[i] * FINGER_TIP for i in range(3))
        w.joint(f"{base}/joint_1", "revolute", hand, f"{base}/link_1", P(sub(j1, HAND_BASE_FROM_J7)),
                A(unit(axis)), (0, 90, HAND_VEL, HAND_EFFORT))
        s1 = capsule((0.0, 0.0, 0.0), j2, *FINGER_CAPSULES[0], "dark")
        w.link(f"{base}/link_1", [Shape(s.kind, s.size, P(s.xyz), R(s.rpy), s.material) for s in s1],
               MASS["finger_link"])
        w.joint(f"{base}/joint_2", "revolute", f"{base}/link_1", f"{base}/link_2", P(j2), A(unit(axis)),
                (0, 90, HAND_VEL, HAND_EFFORT), mimic=f"{base}/joint_1")
        s2 = capsule((0.0, 0.0, 0.0), tip, *FINGER_CAPSULES[1], "grey")
        w.link(f"{base}/link_2", [Shape(s.kind, s.size, P(s.xyz), R(s.rpy), s.material) for s in s2],
               MASS["finger_link"])
        w.joint(f"{base}/joint_tip_fsr_gpai_port", "fixed", f"{base}/link_2",
                f"{base}/link_tip_fsr_gpai_port", P(tip))
        w.link(f"{base}/link_tip_fsr_gpai_port")


if __name__ == "__main__":
    OUT.write_text(build())
    print(f"wrote {OUT}")
