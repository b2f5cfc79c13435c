"""Our URDF view (console/ui/robot_view.py) against a real viser server: the nodes it makes, the poses
it sends (checked against pinocchio's forward kinematics and yourdfpy's), and that only moved joints
are re-sent."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from console.robot.transforms import make_transform, matrix_from_wxyz


@pytest.fixture
def server():
    import viser

    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def local(handle) -> np.ndarray:
    return make_transform(matrix_from_wxyz(np.asarray(handle.wxyz)), np.asarray(handle.position))


def world_poses(view) -> dict[str, np.ndarray]:
    """T_root_link of every link, composed down the scene-node names the way the browser does."""
    by_name = {h.name: h for h in view.frames.values()}
    root = view.root.name

    def pose(name: str) -> np.ndarray:
        parent = name.rsplit("/", 1)[0]
        return local(by_name[name]) if parent == root else pose(parent) @ local(by_name[name])

    return {link: pose(h.name) for link, h in view.frames.items()}


def random_q(model, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return model.lower + rng.random(model.n) * (model.upper - model.lower)


def test_every_link_gets_a_frame_and_every_visual_a_node_of_its_shape(server, robot_model):
    from console.ui.robot_view import RobotView

    view = RobotView(server, robot_model, root="/r")
    links = robot_model.urdf.robot.links
    assert set(view.frames) == {link.name for link in links}
    assert set(view.shapes) == {link.name for link in links if link.visuals}
    theirs: dict[str, list] = {}
    for p in robot_model.link_primitives():  # console/robot/model.py's own parse, for the ray caster
        theirs.setdefault(p.link, []).append(p)
    for link, handles in view.shapes.items():
        assert len(handles) == len(theirs[link]), link
        for h, p in zip(handles, theirs[link], strict=True):
            assert h.name.startswith(view.frames[link].name + "/"), "a visual hangs under its link's frame"
            assert np.allclose(local(h), p.T_link_shape, atol=1e-6), h.name
            kind = type(h).__name__
            if p.kind == "box":
                assert kind == "BoxHandle" and h.dimensions == pytest.approx(p.size)
            elif p.kind == "cylinder":
                assert kind == "CylinderHandle" and (h.radius, h.height) == pytest.approx(p.size)
            else:
                assert kind == "IcosphereHandle" and h.radius == pytest.approx(p.size[0])
            assert h.color == tuple(int(c * 255) for c in p.rgba[:3]) and h.opacity is None
    assert all(name.startswith("/r/world") for name in (h.name for h in view.frames.values()))


def test_update_places_every_link_where_pinocchio_does(server, robot_model):
    from console.ui.robot_view import RobotView

    view = RobotView(server, robot_model, root="/r")
    for q in (robot_model.pose("dressing_home"), random_q(robot_model, 0), random_q(robot_model, 1)):
        view.update(q)
        expected = robot_model.link_poses(q)
        got = world_poses(view)
        for link, T in expected.items():
            assert np.allclose(got[link], T, atol=1e-6), link


def test_only_moved_joints_are_sent(server, robot_model):
    from console.ui.robot_view import RobotView

    view = RobotView(server, robot_model, root="/r")
    q = robot_model.pose("dressing_home")
    assert view.update(q) == 0, "built at dressing_home: nothing moved, nothing is sent"

    def moved_links(q_new) -> tuple[int, set[str]]:
        before = {link: local(h) for link, h in view.frames.items()}
        sent = view.update(q_new)
        return sent, {link for link, h in view.frames.items() if not np.allclose(local(h), before[link])}

    q2 = q.copy()
    q2[robot_model.index("left_arm/joint_4")] += 0.3
    assert moved_links(q2) == (1, {"left_arm/link_4"})
    q3 = q2.copy()
    q3[robot_model.index("right_hand_thumb/joint_3")] -= 0.2  # its mimic, thumb joint_4, follows
    assert moved_links(q3) == (2, {"right_hand_thumb/link_3", "right_hand_thumb/link_4"})
    q4 = q3.copy()
    q4[robot_model.index("torso/joint_1")] += 0.5e-4  # under eps
    assert moved_links(q4) == (0, set())
    with pytest.raises(ValueError, match="shape"):
        view.update(q[:5])


def test_a_client_view_reaches_only_that_client_painted_in_the_ghost_colour(robot_model):
    import viser

    from benchmarks.stream import ViewerClient
    from console.ui.robot_view import RobotView

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    seen: dict[str, list[dict]] = {"a": [], "b": []}
    lock = threading.Lock()

    def recorder(key):
        def on_message(m, lengths, t):
            with lock:
                seen[key].append(m)
        return on_message

    viewers = []
    try:
        for key in ("a", "b"):
            before = set(server.get_clients())
            viewers.append(ViewerClient(server.get_port(), recorder(key)))
            deadline = time.monotonic() + 10
            while not (new := set(server.get_clients()) - before):
                assert time.monotonic() < deadline, "the fake viewer never registered"
                time.sleep(0.01)
            if key == "a":
                client = server.get_clients()[new.pop()]
        view = RobotView(client, robot_model, root="/replay", color=(0.35, 0.75, 1.0, 0.45))
        assert all(h.opacity == pytest.approx(0.45) and h.color == (89, 191, 255)
                   for hs in view.shapes.values() for h in hs)
        n_shapes = sum(len(hs) for hs in view.shapes.values())
        client.flush()

        def added(key):
            with lock:
                return [m for m in seen[key] if m.get("type") in ("BoxMessage", "CylinderMessage", "IcosphereMessage")
                        and str(m.get("name", "")).startswith("/replay/")]

        deadline = time.monotonic() + 10
        while len(added("a")) < n_shapes:
            assert time.monotonic() < deadline, f"client a got {len(added('a'))} of {n_shapes} shapes"
            time.sleep(0.02)
        assert added("b") == [], "a per-client view reaches no other client"
    finally:
        for v in viewers:
            v.close()
        server.stop()


URDF = """<?xml version="1.0"?>
<robot name="slider">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0.1 0 0.2" rpy="0 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.5" velocity="1" effort="10"/>
  </joint>
  <link name="carriage">
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><mesh filename="cube.stl" scale="2 1 0.5"/></geometry><material name="red"/></visual>
    <visual><geometry><mesh filename="cube.stl"/></geometry></visual>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="carriage"/><child link="hand"/>
    <origin xyz="0 0.1 0" rpy="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="10"/>
  </joint>
  <link name="hand"><visual><geometry><sphere radius="0.02"/></geometry></visual></link>
  <joint name="finger" type="revolute">
    <parent link="hand"/><child link="tip"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1" effort="10"/>
    <mimic joint="wrist" multiplier="-2" offset="0.1"/>
  </joint>
  <link name="tip"/>
</robot>
"""


class SmallModel:
    """The part of RobotModel the view reads, for a URDF with what the AIREC lacks: a prismatic joint,
    a mimic with multiplier and offset, mesh files."""

    joint_names = ("lift", "wrist")
    n = 2

    def __init__(self, tmp_path):
        import trimesh
        import yourdfpy

        trimesh.creation.box((0.1, 0.1, 0.1)).export(tmp_path / "cube.stl")
        self.urdf_path = tmp_path / "slider.urdf"
        self.urdf_path.write_text(URDF)
        self.urdf = yourdfpy.URDF.load(str(self.urdf_path))

    def check_q(self, q):
        return np.asarray(q, float)

    def pose(self, name):
        return np.zeros(2)


def test_prismatic_mimic_and_mesh_joints_follow_yourdfpy(server, tmp_path):
    from console.ui.robot_view import RobotView

    model = SmallModel(tmp_path)
    view = RobotView(server, model, root="/s")
    mesh, own_colours = view.shapes["carriage"]
    assert type(mesh).__name__ == "MeshHandle" and mesh.color == (255, 0, 0)
    assert type(own_colours).__name__ == "GlbHandle", "a mesh without a URDF colour keeps its own"
    lo, hi = np.asarray(mesh.vertices).min(axis=0), np.asarray(mesh.vertices).max(axis=0)
    assert hi - lo == pytest.approx([0.2, 0.1, 0.05], abs=1e-6), "the URDF scale is applied to the mesh"
    assert np.allclose(local(mesh), make_transform(p=np.array([0, 0, 0.05])))
    for q in ([0.3, 0.4], [0.1, -0.7]):
        view.update(np.array(q))
        model.urdf.update_cfg(np.array(q))  # yourdfpy's own FK: the mimic joint follows by itself
        got = world_poses(view)
        for link in ("carriage", "hand", "tip"):
            assert np.allclose(got[link], model.urdf.get_transform(link, "base"), atol=1e-9), link
