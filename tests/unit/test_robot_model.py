"""RobotModel: joint order, poses, FK checks from notes/airec.md, Jacobians, dynamics, bad URDFs."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from console.errors import UserError
from console.robot.model import DEFAULT_URDF, DressingHome, RobotModel
from console.robot.state import ARM_JOINTS, CAMERA_FRAME, THUMB_TIP_FRAMES
from console.robot.transforms import matrix_from_wxyz, wxyz_from_matrix


def hands_open(m: RobotModel, q: np.ndarray) -> np.ndarray:
    q = q.copy()
    q[[m.index(n) for n in m.joint_names if "_hand" in n]] = 0.0
    return q


def test_joint_order_and_limits(robot_model):
    m = robot_model
    assert m.n == 32 and len(m.joint_names) == 32
    assert m.joint_names[:6] == ("torso/joint_1", "torso/joint_2", "torso/joint_3",
                                 "head/joint_1", "head/joint_2", "head/joint_3")
    assert [m.joint_names[i] for i in m.arm_indices] == list(ARM_JOINTS)
    assert m.index("left_hand_thumb/joint_3") == m.joint_names.index("left_hand_thumb/joint_3")
    assert not any("joint_4" in n and "thumb" in n for n in m.joint_names)  # mimic joints are not in q
    assert m.lower[m.index("left_arm/joint_1")] == pytest.approx(np.radians(-70))
    assert m.velocity_limit[m.index("head/joint_1")] == pytest.approx(np.radians(320))
    assert m.effort_limit[m.index("torso/joint_2")] == pytest.approx(700)
    with pytest.raises(UserError, match="unknown joint"):
        m.index("left_arm/joint_9")


def test_pin_mapping_roundtrip_and_urdf_cfg(robot_model):
    m = robot_model
    q = np.arange(m.n) * 0.01
    qp = m.to_pin_q(q)
    assert qp.shape == (m.model.nq,)
    assert m.from_pin_v(qp) == pytest.approx(q)
    for name in ("right_arm/joint_4", "left_hand_third_finger/joint_1", "head/joint_2"):
        jid = m.model.getJointId(name)
        assert qp[m.model.idx_qs[jid]] == q[m.index(name)]
    cfg = m.urdf_cfg(q)
    assert cfg == pytest.approx([q[m.index(n)] for n in m.urdf.actuated_joint_names])
    with pytest.raises(ValueError, match="shape"):
        m.to_pin_q(np.zeros(5))


def test_zero_pose_thumb_tip_matches_the_notes(robot_model):
    tips = robot_model.thumb_tips(robot_model.pose("zero"))
    # notes/airec.md: left thumb-tip FSR at (0.1635, 0.1770, 0.5186) in the zero pose, relative to the floor
    assert tips[0] == pytest.approx([0.1635, 0.1770, 0.5186], abs=2e-4)
    assert tips[1] == pytest.approx([0.1635, -0.1770, 0.5186], abs=2e-4)


def test_dressing_home_fk_matches_the_notes(robot_model):
    m = robot_model
    h = m.pose("dressing_home")
    assert h[m.index("torso/joint_1")] == pytest.approx(np.radians(-45))
    assert h[m.index("torso/joint_2")] == pytest.approx(np.radians(100))
    assert m.frame_pose(h, "left_arm/link_1")[:3, 3] == pytest.approx([0, 0.25, 1.00], abs=5e-3)
    assert m.frame_pose(h, "right_arm/link_1")[:3, 3] == pytest.approx([0, -0.25, 1.00], abs=5e-3)
    assert m.frame_pose(h, "torso/link_2")[:3, 3] == pytest.approx([-0.329, 0, 0.774], abs=1e-3)  # waist
    assert m.frame_pose(h, "head/link_1")[:3, 3] == pytest.approx([0.118, 0, 1.086], abs=1e-3)  # neck
    # thumb tips with open hands (the notes' number), mirror symmetric
    tips = m.thumb_tips(hands_open(m, h))
    assert tips[0] == pytest.approx([0.22, 0.26, 0.68], abs=5e-3)
    assert tips[1] == pytest.approx(tips[0] * [1, -1, 1], abs=1e-9)
    # camera: head 0 looks 55 deg down from (0.258, -0.042, 1.062); head +37 deg from (0.203, -0.042, 0.979), 88 down
    for head_deg, pos, pitch in ((0.0, (0.258, -0.042, 1.062), 55.0), (37.0, (0.203, -0.042, 0.979), 88.0)):
        q = h.copy()
        q[m.index("head/joint_2")] = np.radians(head_deg)
        T = m.camera_pose(q)
        assert T[:3, 3] == pytest.approx(pos, abs=1e-3)
        assert np.degrees(np.arcsin(-T[2, 2])) == pytest.approx(pitch, abs=0.5)


def test_camera_optical_frame_convention(robot_model):
    T = robot_model.camera_pose(robot_model.pose("zero"))
    # zero pose: z forward = world +x, x right = world -y, y down = world -z
    assert T[:3, :3] == pytest.approx(np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]]), abs=1e-9)
    assert T[:3, 3] == pytest.approx([0.025 + 0.12 - 0.02, -0.042, 0.4201 + 0.5 + 0.545 + 0.041 + 0.06])
    K = robot_model.camera_intrinsics(128, 96)
    assert K == pytest.approx(np.array([[46.3, 0, 64], [0, 46.3, 48], [0, 0, 1]]))
    with pytest.raises(UserError):
        robot_model.camera_intrinsics(0, 96)


def test_frame_poses_link_poses_and_primitives(robot_model):
    m = robot_model
    q = m.pose("dressing_home")
    P = m.frame_poses(q, [*THUMB_TIP_FRAMES, CAMERA_FRAME])
    assert P[0] == pytest.approx(m.frame_pose(q, THUMB_TIP_FRAMES[0]))
    assert P[2] == pytest.approx(m.camera_pose(q))
    links = m.link_poses(q)
    assert {"base_link", "torso/link_3", "left_hand/palm_link", "right_arm/link_7"} <= set(links)
    prims = m.link_primitives()
    assert {p.kind for p in prims} == {"box", "cylinder", "sphere"}
    assert all(p.link in links for p in prims)
    chest = [p for p in prims if p.link == "torso/link_3"][0]
    assert chest.kind == "box" and chest.size == pytest.approx((0.36, 0.355, 0.44))
    assert chest.T_link_shape[:3, 3] == pytest.approx([-0.043, 0, 0.31])
    assert len(chest.rgba) == 4 and all(0 <= c <= 1 for c in chest.rgba)
    # every right-side shape is the mirror image of its left counterpart at a symmetric pose
    S = np.diag([1.0, -1.0, 1.0])
    by_link: dict[str, list] = {}
    for p in prims:
        by_link.setdefault(p.link, []).append(p)
    pairs = 0
    for link, shapes in by_link.items():
        if not link.startswith("left_"):
            continue
        twins = by_link[link.replace("left_", "right_", 1)]
        assert len(twins) == len(shapes)
        for a, b in zip(shapes, twins, strict=True):
            Ta, Tb = links[link] @ a.T_link_shape, links[b.link] @ b.T_link_shape
            assert a.kind == b.kind and a.size == b.size
            assert Tb[:3, 3] == pytest.approx(S @ Ta[:3, 3], abs=1e-9)
            if a.kind == "cylinder":  # the axis (shape z) mirrors, up to its sign
                assert abs(Tb[:3, 2] @ (S @ Ta[:3, 2])) == pytest.approx(1.0)
            pairs += 1
    assert pairs == 7 + 1 + 4 * 2 + 3 * 2 * 2  # arm links, hand base, thumb and finger capsules


def test_frame_jacobian_matches_finite_differences(robot_model):
    m = robot_model
    rng = np.random.default_rng(0)
    q = np.clip(m.pose("dressing_home") + rng.normal(0, 0.2, m.n), m.lower, m.upper)
    eps = 1e-6
    for frame in (THUMB_TIP_FRAMES[0], THUMB_TIP_FRAMES[1], CAMERA_FRAME):
        J = m.frame_jacobian(q, frame)
        assert J.shape == (6, m.n)
        p0 = m.frame_pose(q, frame)
        num = np.zeros((3, m.n))
        for i in range(m.n):
            dq = np.zeros(m.n)
            dq[i] = eps
            num[:, i] = (m.frame_pose(q + dq, frame)[:3, 3] - p0[:3, 3]) / eps
        assert J[:3] == pytest.approx(num, abs=1e-5)  # includes the mimic thumb joint_4 through joint_3
    Jt = m.thumb_jacobians(q)
    assert Jt.shape == (2, 3, m.n)
    assert Jt[0] == pytest.approx(m.frame_jacobian(q, THUMB_TIP_FRAMES[0])[:3])
    # the left thumb does not depend on right-arm joints
    assert np.abs(Jt[0][:, [m.index(f"right_arm/joint_{i}") for i in range(1, 8)]]).max() == 0.0


def test_gravity_torque_sign_and_inverse_dynamics(robot_model):
    m = robot_model
    q = m.pose("zero")
    # arm held straight forward (shoulder pitch about -y by +90 deg): gravity pulls it back down toward
    # smaller angles, so the holding torque (what gravity_torque returns) is positive
    q[m.index("left_arm/joint_1")] = np.radians(90)
    fwd = m.frame_pose(q, "left_hand/palm_link")[:3, 3]
    assert fwd[0] > 0.7  # the arm points forward
    g = m.gravity_torque(q)
    i1 = m.index("left_arm/joint_1")
    arm_mass = 4.97 + 3.88 + 3.17 + 2.37 + 1.61 + 0.36 + 1.9  # links 2-7 and hand beyond the shoulder axis
    assert g[i1] == pytest.approx(9.81 * arm_mass * 0.45, rel=0.35)  # about half the arm length lever
    assert abs(g[m.index("right_arm/joint_1")]) < 0.05 * g[i1]  # right arm hangs: only COM offsets of cm
    dq = np.zeros(m.n)
    assert m.inverse_dynamics(q, dq, dq) == pytest.approx(g)
    a = np.zeros(m.n)
    a[i1] = 1.0
    extra = m.inverse_dynamics(q, dq, a) - g
    assert extra[i1] > 0.5  # accelerating the arm needs inertia torque in the same direction


def test_gravity_torque_is_the_gradient_of_potential_energy(robot_model):
    import pinocchio as pin

    m = robot_model
    q = m.pose("dressing_home")

    def energy(qq):  # sum of m g z over the bodies (pinocchio's own energy has no mimic support)
        d = m.new_data()
        pin.forwardKinematics(m.model, d, m.to_pin_q(qq))
        return sum(9.81 * m.model.inertias[j].mass * (d.oMi[j] * m.model.inertias[j].lever)[2]
                   for j in range(1, m.model.njoints))

    eps = 1e-6
    num = np.array([(energy(q + eps * e) - energy(q - eps * e)) / (2 * eps) for e in np.eye(m.n)])
    assert m.gravity_torque(q) == pytest.approx(num, abs=1e-4)


def test_named_poses_and_custom_home(robot_model):
    assert robot_model.named_poses == ("zero", "dressing_home")
    with pytest.raises(UserError, match="unknown pose"):
        robot_model.pose("sleep")
    m = RobotModel.load(home=DressingHome(head_deg=(0.0, 0.0, 0.0)))
    assert m.pose("dressing_home")[m.index("head/joint_2")] == 0.0
    q = robot_model.pose("dressing_home")
    assert np.all(q >= robot_model.lower) and np.all(q <= robot_model.upper)
    with pytest.raises(UserError):
        DressingHome(arm_deg=(1.0, 2.0))


def test_per_thread_data_gives_the_same_answers(robot_model):
    m = robot_model
    rng = np.random.default_rng(1)
    qs = [np.clip(rng.normal(0, 0.5, m.n), m.lower, m.upper) for _ in range(20)]
    want = [m.thumb_tips(q) for q in qs]
    got: dict[int, list] = {}

    def work(k):
        got[k] = [m.thumb_tips(q) for q in qs for _ in range(5)][::5]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    for k in range(3):
        assert all(np.array_equal(a, b) for a, b in zip(got[k], want, strict=True))


def test_wxyz_conversion():
    rng = np.random.default_rng(2)
    for _ in range(50):
        wxyz = rng.normal(size=4)
        wxyz /= np.linalg.norm(wxyz)
        R = matrix_from_wxyz(wxyz)
        got = wxyz_from_matrix(R)
        assert got == pytest.approx(wxyz * np.sign(wxyz[0]))
    # 90 deg about z: w = cos 45, z = sin 45, in (w, x, y, z) order
    Rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)
    assert wxyz_from_matrix(Rz) == pytest.approx([np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    # 180 deg about x (trace -1 branch)
    assert wxyz_from_matrix(np.diag([1.0, -1.0, -1.0])) == pytest.approx([0, 1, 0, 0])


# ------------------------------------------------------------------ bad inputs

def test_missing_file(tmp_path):
    with pytest.raises(UserError, match="URDF not found") as e:
        RobotModel.load(tmp_path / "nope.urdf")
    assert "\n" not in str(e.value)


def test_malformed_xml(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(UserError, match="malformed URDF") as e:
        RobotModel.load(p)
    assert "\n" not in str(e.value) and "bad.urdf" in str(e.value)


def test_missing_joint(tmp_path):
    text = DEFAULT_URDF.read_text().replace('name="right_arm/joint_4"', 'name="right_arm/joint_four"')
    p = tmp_path / "nojoint.urdf"
    p.write_text(text)
    with pytest.raises(UserError, match="lacks required joint right_arm/joint_4"):
        RobotModel.load(p)


def test_missing_thumb_joint(tmp_path):
    text = DEFAULT_URDF.read_text().replace('name="left_hand_thumb/joint_2"', 'name="left_hand_thumb/j2"')
    p = tmp_path / "nothumb.urdf"
    p.write_text(text)
    with pytest.raises(UserError, match="left_hand_thumb/joint_2"):
        RobotModel.load(p)


def test_fixed_required_joint(tmp_path):
    text = DEFAULT_URDF.read_text().replace('<joint name="head/joint_2" type="revolute">',
                                            '<joint name="head/joint_2" type="fixed">')
    p = tmp_path / "fixedhead.urdf"
    p.write_text(text)
    with pytest.raises(UserError, match="head/joint_2 is fixed"):
        RobotModel.load(p)


def test_extra_joints_of_a_manufacturer_urdf_are_locked(tmp_path):
    """A URDF with the mobile-base joints loads; our q stays the same 32 joints."""
    text = DEFAULT_URDF.read_text().replace(
        '<joint name="base_joint" type="fixed">',
        '<joint name="base_joint_rot_yaw" type="revolute"><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" velocity="1" effort="10"/>',
    )
    p = tmp_path / "withbase.urdf"
    p.write_text(text)
    m = RobotModel.load(p)
    assert m.joint_names == RobotModel.load().joint_names
    assert m.thumb_tips(m.pose("zero")) == pytest.approx(RobotModel.load().thumb_tips(m.pose("zero")))
    assert Path(m.urdf_path) == p


def test_mesh_visuals_become_their_bounding_box(tmp_path):
    """A manufacturer URDF with meshes: the ray caster gets each mesh as a box (scale applied)."""
    import trimesh

    part = trimesh.creation.box(extents=(0.2, 0.1, 0.4))
    part.apply_translation((0.05, 0.0, 0.1))
    part.export(tmp_path / "chest.stl")
    text = DEFAULT_URDF.read_text()
    old = '<visual><origin xyz="-0.043 0 0.31" rpy="0 0 0"/><geometry><box size="0.36 0.355 0.44"/></geometry>'
    assert old in text
    text = text.replace(old, '<visual><origin xyz="0 0 0.3" rpy="0 0 1.5707963267948966"/><geometry>'
                             '<mesh filename="chest.stl" scale="2 1 1"/></geometry>')
    p = tmp_path / "meshy.urdf"
    p.write_text(text)
    m = RobotModel.load(p)
    chest = [s for s in m.link_primitives() if s.link == "torso/link_3"]
    assert len(chest) == 1 and chest[0].kind == "box"
    assert chest[0].size == pytest.approx((0.4, 0.1, 0.4))
    # box centre (0.1, 0, 0.1) in the mesh frame, turned 90 deg about z, then lifted 0.3
    assert chest[0].T_link_shape[:3, 3] == pytest.approx([0.0, 0.1, 0.4], abs=1e-6)


def test_yourdfpy_and_pinocchio_agree_on_every_link():
    m = RobotModel.load()  # its own instance: update_cfg changes the yourdfpy scene
    rng = np.random.default_rng(4)
    q = np.clip(m.pose("dressing_home") + rng.normal(0, 0.3, m.n), m.lower, m.upper)
    m.urdf.update_cfg(m.urdf_cfg(q))
    poses = m.link_poses(q)
    assert len(poses) == len(m.urdf.link_map)
    for name, T in poses.items():
        assert m.urdf.get_transform(name, "world") == pytest.approx(T, abs=1e-9), name
