"""Trials that differ like real trials: every seed draws its own foot placement, shape, grip, start pose,
camera pose and exposure within documented ranges; one seed always gives the same episode, bytes included."""

from __future__ import annotations

import hashlib
import math
from dataclasses import replace

import numpy as np
import pytest

from console.errors import UserError
from console.robot.state import ObjectId, Phase
from console.sim import variation as V
from console.sim.expert import ExpertController
from console.sim.judge import Judge
from console.sim.robot import SimRobot
from console.sim.scene import FOOTREST_TOP_Z, HEEL_X, FootModel, SceneCondition
from console.sim.variation import NOMINAL, draw_variation, expose
from console.sim.world import DressingWorld

COND = SceneCondition(foot_length_cm=24.0, foot_angle_deg=40.0, skin_tone="medium")


def run(model, world, seed, cond=COND, ticks=230, image_every=0):
    """An expert episode: (tactile per tick (ticks, 2), tick the sock reached the ankle, sha256 of it all)."""
    step = world.reset(cond, seed)
    ctrl = ExpertController(model)
    ctrl.reset(cond, seed)
    judge, tactile, done_tick, h = Judge(ticks), [], None, hashlib.sha256()
    for tick in range(ticks):
        step = world.step(ctrl.act(step))
        judge.observe(step)
        tactile.append(step.tactile)
        if done_tick is None and step.phase == Phase.DONE:
            done_tick = tick
        for a in (step.q, step.tau, step.tactile, step.thumb_forces, step.T_world_foot):
            h.update(np.ascontiguousarray(a).tobytes())
        if image_every and tick % image_every == 0:
            r = world.render(64)
            h.update(r.rgb.tobytes() + r.object_ids.tobytes() + r.depth_m.tobytes())
    return np.array(tactile), done_tick, h.hexdigest()


def test_two_seeds_of_one_condition_differ_in_placement_forces_and_timing(robot_model):
    world = DressingWorld(robot_model, COND, 1)
    foot_a, q_a = world.last.T_world_foot.copy(), world.last.q.copy()
    tactile_a, done_a, _ = run(robot_model, world, 1)
    world.reset(COND, 2)
    foot_b, q_b = world.last.T_world_foot.copy(), world.last.q.copy()
    tactile_b, done_b, _ = run(robot_model, world, 2)
    assert np.linalg.norm(foot_a[:3, 3] - foot_b[:3, 3]) > 0.002  # the heel sits elsewhere on the footrest
    assert np.abs(foot_a[:3, :3] - foot_b[:3, :3]).max() > 0.01  # and the foot points elsewhere
    assert np.abs(q_a - q_b).max() > math.radians(0.2)  # the arms start from another pose
    # forces differ by far more than the 0.05 N sensor noise, and the dressing ends at another tick
    assert np.abs(tactile_a.max(axis=0) - tactile_b.max(axis=0)).max() > 0.3
    assert done_a is not None and done_b is not None and done_a != done_b


def test_one_seed_twice_gives_the_same_bytes_world_and_images(robot_model):
    a = run(robot_model, DressingWorld(robot_model, COND, 7), 7, ticks=120, image_every=30)[2]
    b = run(robot_model, DressingWorld(robot_model, SceneCondition(), 0), 7, ticks=120, image_every=30)[2]
    assert a == b  # a fresh world and one that held another episode before
    assert run(robot_model, DressingWorld(robot_model, COND, 8), 8, ticks=120, image_every=30)[2] != a


def test_images_of_one_state_are_identical_and_carry_the_trials_exposure(robot_model):
    world = DressingWorld(robot_model, COND, 3)
    v = world.variation
    first, again = world.render(96), world.render(96)
    assert np.array_equal(first.rgb, again.rgb)  # the noise belongs to the frame, not to the call
    world.reset(COND, 3, variation=NOMINAL)
    bare = world.render(96)
    assert not np.array_equal(first.rgb, bare.rgb)
    # exposure only scales and noises the pixels: the same objects where the camera pose is nominal
    world.reset(COND, 3, variation=replace(NOMINAL, exposure_gain=v.exposure_gain,
                                             image_noise_sigma=v.image_noise_sigma, noise_seed=v.noise_seed))
    exposed = world.render(96)
    assert np.array_equal(exposed.object_ids, bare.object_ids)
    ratio = exposed.rgb.astype(float).mean() / bare.rgb.astype(float).mean()
    assert ratio == pytest.approx(v.exposure_gain, rel=0.04)
    world.step(world.last.q)  # the next frame draws fresh sensor noise
    assert not np.array_equal(world.render(96).rgb, exposed.rgb)
    img = np.full((4, 4, 3), 100, np.uint8)
    assert expose(img, NOMINAL, 0) is img


def test_every_drawn_value_stays_inside_its_documented_range(robot_model):
    cond = SceneCondition(foot_length_cm=25.0, foot_angle_deg=30.0, skin_tone="tan")
    skin = np.asarray(cond.skin_rgb)
    home = robot_model.pose("dressing_home")
    seen = []
    for seed in range(400):
        v = draw_variation(cond, seed)
        assert V.HEEL_OFFSET_X_M[0] <= v.heel_offset_m[0] <= V.HEEL_OFFSET_X_M[1]
        assert V.HEEL_OFFSET_Y_M[0] <= v.heel_offset_m[1] <= V.HEEL_OFFSET_Y_M[1]
        assert V.FOOT_YAW_DEG[0] <= v.yaw_deg <= V.FOOT_YAW_DEG[1]
        assert V.FOOT_ANGLE_OFFSET_DEG[0] <= v.angle_offset_deg <= V.FOOT_ANGLE_OFFSET_DEG[1]
        assert V.ANKLE_STIFFNESS_FACTOR[0] <= v.ankle_stiffness_factor <= V.ANKLE_STIFFNESS_FACTOR[1]
        assert V.BREADTH_RATIO_RANGE[0] <= v.foot_breadth_ratio <= V.BREADTH_RATIO_RANGE[1]
        assert V.HEIGHT_SCALE_RANGE[0] <= v.foot_height_scale <= V.HEIGHT_SCALE_RANGE[1]
        lo = skin * V.SKIN_GAIN[0] - V.SKIN_CHANNEL_JITTER - 1e-12
        hi = skin * V.SKIN_GAIN[1] + V.SKIN_CHANNEL_JITTER + 1e-12
        assert np.all((lo <= v.skin_rgb) & (np.asarray(v.skin_rgb) <= hi))
        assert V.GRIP_OFFSET_M[0] <= v.grip_offset_m <= V.GRIP_OFFSET_M[1]
        assert V.GRIP_REST_WIDTH_SCALE[0] <= v.grip_rest_width_scale <= V.GRIP_REST_WIDTH_SCALE[1]
        assert len(v.arm_offsets_rad) == len(robot_model.arm_indices) == V.ARM_JOINTS
        assert np.abs(v.arm_offsets_rad).max() <= math.radians(V.ARM_START_DEG)
        assert np.abs(v.camera_rpy_deg).max() <= V.CAMERA_RPY_DEG
        assert V.EXPOSURE_GAIN[0] <= v.exposure_gain <= V.EXPOSURE_GAIN[1]
        assert V.IMAGE_NOISE_SIGMA[0] <= v.image_noise_sigma <= V.IMAGE_NOISE_SIGMA[1]
        seen.append((v.heel_offset_m[0], v.yaw_deg, v.foot_breadth_ratio, v.exposure_gain))
    seen = np.array(seen)
    assert np.all(np.ptp(seen, axis=0) > 0)  # really drawn, not a constant
    # what the world makes of it: the foot lies on the footrest, the arms start near dressing_home
    world = DressingWorld(robot_model, cond, 0)
    for seed in range(0, 400, 40):
        step = world.reset(cond, seed)
        heel = step.T_world_foot[:3, 3]
        assert heel[2] == pytest.approx(FOOTREST_TOP_Z) and abs(heel[0] - HEEL_X) <= 0.02 and abs(heel[1]) <= 0.02
        angle = math.degrees(math.asin(float(step.T_world_foot[2, 0])))  # the foot's x axis rises by the angle
        assert abs(angle - 30.0) <= V.FOOT_ANGLE_OFFSET_DEG[1] + 1e-9
        idx = robot_model.arm_indices
        assert np.abs(step.q[idx] - home[idx]).max() <= math.radians(V.ARM_START_DEG) + 1e-9


def test_a_spread_placement_moves_only_the_heel_along_the_footrest_within_its_range():
    cond = SceneCondition(foot_length_cm=19.0, foot_angle_deg=40.0)
    xs = []
    for seed in range(200):
        v = draw_variation(cond, seed)
        assert V.placed(v, "mark", seed) is v
        spread = V.placed(v, "spread", seed)
        assert spread == replace(v, heel_offset_m=(spread.heel_offset_m[0], v.heel_offset_m[1]))
        assert V.SPREAD_HEEL_OFFSET_X_M[0] <= spread.heel_offset_m[0] <= V.SPREAD_HEEL_OFFSET_X_M[1]
        assert V.placed(v, "spread", seed) == spread  # the seed alone decides it
        xs.append(spread.heel_offset_m[0])
    assert min(xs) < -0.05 and max(xs) > 0.0  # far nearer the robot and behind the mark: really drawn
    with pytest.raises(ValueError, match="unknown placement 'far'; choose one of mark, spread"):
        V.placed(NOMINAL, "far", 0)


def test_the_nominal_trial_is_the_bare_condition(robot_model):
    world = DressingWorld(robot_model, COND, 5, variation=NOMINAL)
    assert np.allclose(world.last.q, robot_model.pose("dressing_home"))
    assert np.allclose(world.last.T_world_foot, FootModel.of(COND).T_world_foot())
    assert world.foot.breadth == pytest.approx(0.376 * 0.24) and world.ankle_stiffness == COND.ankle_stiffness
    world.reset(COND, 5)  # without one, the seed's own variation
    assert world.variation == draw_variation(COND, 5) != NOMINAL


def test_a_shape_the_condition_fixes_is_kept_by_every_trial():
    person = replace(COND, foot_breadth_ratio=0.40, foot_height_scale=1.08, ankle_stiffness=90.0)
    for seed in range(20):
        v = draw_variation(person, seed)
        assert v.foot_breadth_ratio == 0.40 and v.foot_height_scale == 1.08
        foot = FootModel.of(person, v)
        assert foot.breadth == pytest.approx(0.40 * 0.24)
        assert v.ankle_stiffness(person) == pytest.approx(90.0 * v.ankle_stiffness_factor)
    # a wider, taller foot needs a wider opening than the nominal one of its length
    assert FootModel.of(person).max_required_width > FootModel.of(COND).max_required_width


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"foot_breadth_ratio": 0.2}, "foot_breadth_ratio"),
    ({"foot_breadth_ratio": "wide"}, "foot_breadth_ratio"),
    ({"foot_height_scale": 1.5}, "foot_height_scale"),
    ({"foot_height_scale": True}, "foot_height_scale"),
])
def test_impossible_foot_shapes_name_the_field(kwargs, field):
    with pytest.raises(UserError, match=field):
        SceneCondition(**kwargs)


def test_a_console_scene_reset_is_a_new_trial(robot_model):
    world = DressingWorld(robot_model, COND, 0)
    robot = SimRobot(robot_model, world, camera_size=(64, 48), render=False)
    try:
        first = world.variation
        robot.reset_scene()  # what the Scene panel's reset sends: no seed
        robot.read()
        assert world.seed == 1 and world.variation == draw_variation(COND, 1) != first
        robot.set_condition(replace(COND, foot_length_cm=26.0))
        robot.read()
        assert world.seed == 2 and world.condition.foot_length_cm == 26.0
        view = robot.scene_view()
        assert view.condition.foot_length_cm == 26.0 and view.foot[0].rgb == world.variation.skin_rgb
    finally:
        robot.close()


def test_the_sock_is_drawn_where_the_grip_puts_the_opening(robot_model):
    world = DressingWorld(robot_model, COND, 0, variation=replace(NOMINAL, grip_offset_m=0.004))
    shifted = world.frame()
    world.reset(COND, 0, variation=NOMINAL)
    from console.sim.world import sock_shapes

    a = sock_shapes(world.foot, shifted.T_world_foot, shifted.thumbs, shifted.sock, shifted.variation)[0]
    b = sock_shapes(world.foot, shifted.T_world_foot, shifted.thumbs, shifted.sock)[0]
    lateral = (shifted.thumbs[0] - shifted.thumbs[1]) / np.linalg.norm(shifted.thumbs[0] - shifted.thumbs[1])
    assert (a.T_world_shape[:3, 3] - b.T_world_shape[:3, 3]) @ lateral == pytest.approx(0.004)
    assert a.object_id == ObjectId.SOCK


def test_the_expert_stretches_a_tight_sock_less_but_wide_enough(robot_model):
    from console.sim.expert import MIN_STRETCH_OVER_REQUIRED, STRETCH_OVER_REQUIRED, ScriptedExpert

    nominal = ScriptedExpert(robot_model, COND, 0, variation=NOMINAL)
    strain = nominal.full_width / nominal.rest_width - 1.0
    assert nominal.full_width == pytest.approx(STRETCH_OVER_REQUIRED * nominal.foot.max_required_width)
    wide = replace(COND, foot_breadth_ratio=0.41, foot_height_scale=1.1)
    tight = ScriptedExpert(robot_model, wide, 0, variation=replace(NOMINAL, grip_rest_width_scale=0.95))
    req = tight.foot.max_required_width
    assert MIN_STRETCH_OVER_REQUIRED * req <= tight.full_width < STRETCH_OVER_REQUIRED * req
    usual_strain = STRETCH_OVER_REQUIRED * req / tight.rest_width - 1.0  # 1.52 here, nominal 1.19
    assert strain < tight.full_width / tight.rest_width - 1.0 < usual_strain - 0.1
    loose = ScriptedExpert(robot_model, COND, 0, variation=replace(NOMINAL, grip_rest_width_scale=1.05))
    assert loose.full_width == pytest.approx(STRETCH_OVER_REQUIRED * loose.foot.max_required_width)


def test_the_sock_opening_is_the_socks_working_width_on_every_foot_and_wider_only_where_a_foot_needs_it(robot_model):
    from console.sim.expert import MIN_STRETCH_OVER_REQUIRED, ScriptedExpert

    def expert(length_cm, opening, **shape):
        cond = SceneCondition(foot_length_cm=length_cm, foot_angle_deg=40.0, **shape)
        return ScriptedExpert(robot_model, cond, 0, variation=NOMINAL, opening=opening)

    small, working = expert(19.0, "sock"), expert(24.0, "sock")
    assert small.full_width == pytest.approx(working.full_width)  # the same sock, opened the same way
    assert expert(19.0, "foot").full_width < small.full_width - 0.015  # the foot's opening: 2 cm narrower
    assert expert(24.0, "foot").full_width == pytest.approx(working.full_width)
    wide = expert(26.5, "sock", foot_breadth_ratio=0.41, foot_height_scale=1.1)
    assert wide.full_width == pytest.approx(MIN_STRETCH_OVER_REQUIRED * wide.foot.max_required_width)
    assert wide.full_width > working.full_width
    with pytest.raises(ValueError, match="unknown opening 'wide'; choose one of foot, sock"):
        expert(19.0, "wide")
