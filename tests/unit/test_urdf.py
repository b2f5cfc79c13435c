"""robot_description/airec.urdf against the numbers of notes/airec.md (this file holds its own copy)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

URDF = Path(__file__).resolve().parents[2] / "robot_description" / "airec.urdf"

# name: (lower deg, upper deg, velocity deg/s, effort Nm), copied from notes/airec.md
TORSO_HEAD = {
    "torso/joint_1": (-45, 45, 50, 700),
    "torso/joint_2": (-50, 105, 90, 700),
    "torso/joint_3": (-100, 100, 90, 700),
    "head/joint_1": (-90, 90, 320, 8),
    "head/joint_2": (-50, 50, 270, 8),
    "head/joint_3": (-40, 40, 220, 8),
}
ARM = [(-70, 240, 150, 220), (-125, 20, 150, 220), (-120, 120, 190, 110), (-10, 140, 190, 110),
       (-170, 170, 230, 50), (-90, 90, 230, 50), (-10, 90, 230, 30)]
HAND = {"thumb/joint_1": 76, "thumb/joint_2": 35, "thumb/joint_3": 50, "thumb/joint_4": 50}
HAND.update({f"{f}_finger/joint_{i}": 90 for f in ("first", "second", "third") for i in (1, 2)})
MIMIC = {"thumb/joint_4": "thumb/joint_3"} | {f"{f}_finger/joint_2": f"{f}_finger/joint_1"
                                             for f in ("first", "second", "third")}

AXES_LEFT = {  # arm axes left, right
    1: ((0, -1, 0), (0, -1, 0)), 2: ((-1, 0, 0), (1, 0, 0)), 3: ((0, 0, 1), (0, 0, -1)), 4: ((0, -1, 0), (0, -1, 0)),
    5: ((0, 0, 1), (0, 0, -1)), 6: ((-1, 0, 0), (1, 0, 0)), 7: ((0, 1, 0), (0, 1, 0)),
}


def table() -> dict[str, tuple[float, float, float, float]]:
    out = dict(TORSO_HEAD)
    for side in ("left", "right"):
        for i, row in enumerate(ARM, start=1):
            out[f"{side}_arm/joint_{i}"] = row
        for j, hi in HAND.items():
            out[f"{side}_hand_{j}"] = (0, hi, 75, 1.5)
    return out


def moving_joints(root: ET.Element) -> dict[str, ET.Element]:
    return {j.get("name"): j for j in root.iter("joint") if j.get("type") != "fixed"}


def test_joint_names_exactly_as_the_notes():
    root = ET.parse(URDF).getroot()
    assert set(moving_joints(root)) == set(table())
    u = yourdfpy.URDF.load(str(URDF), build_scene_graph=True, load_meshes=True)
    mimics = {f"{s}_hand_{j}" for s in ("left", "right") for j in MIMIC}
    assert set(u.actuated_joint_names) == set(table()) - mimics
    m = pin.buildModelFromUrdf(str(URDF), mimic=True)
    assert set(m.names[1:]) == set(table())
    assert m.nq == 32 and m.nv == 32  # 6 torso/head + 14 arm + 12 hand; mimic joints have no DOF


def test_every_limit_velocity_and_effort_matches_the_table():
    joints = moving_joints(ET.parse(URDF).getroot())
    for name, (lo, hi, vel, eff) in table().items():
        lim = joints[name].find("limit")
        got = [float(lim.get(k)) for k in ("lower", "upper", "velocity", "effort")]
        want = [math.radians(lo), math.radians(hi), math.radians(vel), eff]
        assert got == pytest.approx(want, abs=1e-7), name


def test_axes_follow_the_mirror_rule_and_rpy_is_zero():
    root = ET.parse(URDF).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i, (ax_l, ax_r) in AXES_LEFT.items():
        for side, ax in (("left", ax_l), ("right", ax_r)):
            got = [float(x) for x in joints[f"{side}_arm/joint_{i}"].find("axis").get("xyz").split()]
            assert got == pytest.approx(ax)
    for name, j in joints.items():
        rpy = [float(x) for x in j.find("origin").get("rpy").split()]
        if name.endswith("_optical_joint"):
            assert rpy == pytest.approx([-math.pi / 2, 0, -math.pi / 2])
        else:
            assert rpy == [0, 0, 0], name
        if name.startswith("right_"):
            left = joints[name.replace("right_", "left_", 1)]
            xyz_l = np.array(left.find("origin").get("xyz").split(), float)
            xyz_r = np.array(j.find("origin").get("xyz").split(), float)
            assert xyz_r == pytest.approx(xyz_l * [1, -1, 1]), name


def test_mimic_joints_follow_their_primary():
    root = ET.parse(URDF).getroot()
    joints = moving_joints(root)
    for side in ("left", "right"):
        for j, primary in MIMIC.items():
            mimic = joints[f"{side}_hand_{j}"].find("mimic")
            assert mimic.get("joint") == f"{side}_hand_{primary}"
            assert float(mimic.get("multiplier")) == 1.0 and float(mimic.get("offset")) == 0.0
    m = pin.buildModelFromUrdf(str(URDF), mimic=True)
    d = m.createData()
    q = pin.neutral(m)
    j3 = m.getJointId("left_hand_thumb/joint_3")
    q[m.idx_qs[j3]] = 0.4
    pin.forwardKinematics(m, d, q)
    # the mimic joint turns with the same angle: link_4 is rotated 0.8 rad about the shared axis from link_2
    R = d.oMi[m.getJointId("left_hand_thumb/joint_2")].rotation.T @ d.oMi[m.getJointId("left_hand_thumb/joint_4")].rotation
    assert np.degrees(np.arccos((np.trace(R) - 1) / 2)) == pytest.approx(np.degrees(0.8), abs=1e-6)


def test_every_link_has_primitive_geometry_and_positive_mass():
    root = ET.parse(URDF).getroot()
    assert not list(root.iter("mesh"))
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if link.find("visual") is not None and "see3cam" not in link.get("name"):  # lens markers: massless
            assert inertial is not None and float(inertial.find("mass").get("value")) > 0, link.get("name")
    total = sum(float(m.get("value")) for m in root.iter("mass"))
    listed = 51.7 + 4 * 1.6 + 11.3 + 14.1 + 9.8 + 19.8 + 0.58 + 0.44 + 1.43 + 2 * (
        4.40 + 4.97 + 3.88 + 3.17 + 2.37 + 1.61 + 0.36 + 1.9)  # the notes' masses line (the total 164.9 has more)
    assert total == pytest.approx(listed, abs=0.01)


def test_the_committed_urdf_is_what_the_generator_writes():
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate_urdf", URDF.with_name("generate_urdf.py"))
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.build() == URDF.read_text(), "run robot_description/generate_urdf.py after editing it"


def test_collision_geometry_loads_for_distances():
    m = pin.buildModelFromUrdf(str(URDF), mimic=True)
    g = pin.buildGeomFromUrdf(m, str(URDF), pin.GeometryType.COLLISION)
    names = {o.name.rsplit("_", 1)[0] for o in g.geometryObjects}
    assert {"left_arm/link_4", "right_arm/link_4", "torso/link_3", "left_hand/base_link"} <= names
