"""The ray caster: sizes, ids, depth, and the robot in view."""

from __future__ import annotations

import numpy as np
import pytest

from console.errors import UserError
from console.robot.state import ObjectId
from console.sim.render import Renderer, relative_inverse_depth
from console.sim.scene import SceneCondition
from console.sim.variation import NOMINAL
from console.sim.world import DressingWorld


def test_relative_inverse_depth_normalises_valid_pixels():
    z = np.array([[0.0, 1.0], [2.0, 4.0]], dtype=np.float32)
    d = relative_inverse_depth(z)
    assert d.dtype == np.float32
    assert d[0, 0] == 0.0 and d[0, 1] == pytest.approx(1.0) and d[1, 1] == pytest.approx(0.0)
    assert d[1, 0] == pytest.approx((0.5 - 0.25) / 0.75)
    assert not relative_inverse_depth(np.zeros((3, 3))).any()


def test_width_outside_range_is_a_user_error():
    for w in (32, 481):
        with pytest.raises(UserError, match="width"):
            Renderer(w)


@pytest.mark.parametrize("width", [64, 160, 480])
def test_render_outputs_and_objects(robot_model, width):
    # the nominal trial: at dressing_home the sock is a sliver at the image's bottom edge (5 px at 64 px),
    # which a trial's camera tilt or arm start pose can push out of view (tests/unit/test_sim_variation.py)
    world = DressingWorld(robot_model, SceneCondition(foot_length_cm=25.0, background="unknown_3"),
                          variation=NOMINAL)
    res = world.render(width)
    h = width * 3 // 4
    assert res.rgb.shape == (h, width, 3) and res.rgb.dtype == np.uint8
    assert res.object_ids.shape == (h, width) and res.object_ids.dtype == np.uint8
    assert res.depth_m.dtype == np.float32
    ids = set(np.unique(res.object_ids))
    assert {ObjectId.FOOT, ObjectId.SOCK, ObjectId.ROBOT} <= ids
    foot = res.object_ids == ObjectId.FOOT
    # the foot is about 0.5-0.9 m from the head camera; everything hit is in front of it
    assert 0.3 < float(np.median(res.depth_m[foot])) < 1.2
    assert (res.depth_m[res.object_ids != ObjectId.BACKGROUND] > 0).all()


def test_sock_covers_the_foot_as_it_progresses(robot_model):
    from dataclasses import replace

    world = DressingWorld(robot_model, SceneCondition(foot_length_cm=25.0))
    before = world.render(128)
    s = world.last
    world.last = replace(s, sock=replace(s.sock, contact=True, held=True, progress=world.foot.s_heel))
    after = world.render(128)
    assert (after.object_ids == ObjectId.SOCK).sum() > (before.object_ids == ObjectId.SOCK).sum()
    assert (after.object_ids == ObjectId.FOOT).sum() < (before.object_ids == ObjectId.FOOT).sum()


def test_moving_an_arm_changes_the_robot_pixels(robot_model):
    world = DressingWorld(robot_model)
    a = world.render(96).object_ids == ObjectId.ROBOT
    q = world.last.q.copy()
    q[robot_model.index("left_arm/joint_1")] -= 0.6
    world.reset(q0=q)
    b = world.render(96).object_ids == ObjectId.ROBOT
    assert (a != b).sum() > 20
