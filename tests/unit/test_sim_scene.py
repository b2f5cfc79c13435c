"""Scene conditions, the parametric foot and the backgrounds."""

from __future__ import annotations

import numpy as np
import pytest

from console.errors import UserError
from console.sim.scene import (
    BACKGROUNDS,
    UNKNOWN_BACKGROUNDS,
    FootModel,
    SceneCondition,
    background_texture,
    expand_backgrounds,
)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"foot_length_cm": 5.0}, "foot_length_cm"),
    ({"foot_length_cm": 40.0}, "foot_length_cm"),
    ({"foot_angle_deg": 120.0}, "foot_angle_deg"),
    ({"foot_angle_deg": -5.0}, "foot_angle_deg"),
    ({"background": "beach"}, "background"),
    ({"skin_tone": "green"}, "skin_tone"),
    ({"skin_tone": (1.5, 0.2, 0.2)}, "skin_tone"),
    ({"ankle_stiffness": 0.0}, "ankle_stiffness"),
])
def test_impossible_conditions_name_the_field(kwargs, field):
    with pytest.raises(UserError, match=field):
        SceneCondition(**kwargs)


def test_paper_conditions_are_valid():
    for length in (19.0, 23.0, 24.0, 25.0, 26.0, 26.5, 27.0):
        for angle in (30.0, 40.0, 50.0, 35.5):
            SceneCondition(foot_length_cm=length, foot_angle_deg=angle, skin_tone=(0.5, 0.4, 0.3))


def test_unknown_expands_to_at_least_six_backgrounds():
    names = expand_backgrounds(["known", "unknown"])
    assert names[0] == "known" and names[1:] == list(UNKNOWN_BACKGROUNDS)
    assert len(UNKNOWN_BACKGROUNDS) >= 6
    with pytest.raises(UserError, match="nowhere"):
        expand_backgrounds(["nowhere"])


def test_some_unknown_backgrounds_carry_sock_and_skin_distractors():
    distract = {d for n in UNKNOWN_BACKGROUNDS for d in BACKGROUNDS[n].distract}
    assert distract == {"sock", "skin"}
    skin = (0.86, 0.74, 0.62)
    tex = background_texture("unknown_5", skin)
    near_skin = (np.abs(tex - np.array(skin)).max(axis=-1) < 0.12).mean()
    assert near_skin > 0.01  # the skin-coloured patches are really there
    assert not np.array_equal(background_texture("unknown_1", skin), background_texture("unknown_2", skin))


def test_foot_scales_with_length_and_sock_path_is_consistent():
    small, large = FootModel(0.19, np.radians(40)), FootModel(0.265, np.radians(40))
    assert large.breadth > small.breadth and large.s_heel > small.s_heel
    assert small.breadth == pytest.approx(0.376 * 0.19)
    # the path starts at the toe tip and reaches the heel at s_heel
    assert np.allclose(small.path_point(0.0), small.path[0])
    assert np.allclose(small.path_point(small.s_heel), small.path[1])
    assert small.s_end == pytest.approx(small.s_heel + 0.13)
    # projection recovers the arc length of points on the path, and their offset
    for s in (-0.05, 0.03, 0.12, small.s_heel + 0.05):
        p = small.path_point(s) + np.array([0.0, 0.01, 0.0])
        s_hat, off = small.project(p)
        assert s_hat == pytest.approx(s, abs=1e-9) and off[1] == pytest.approx(0.01)
    # the heel needs the widest opening
    widths = [small.required_width(s) for s in np.linspace(0, small.s_end, 40)]
    assert max(widths) == pytest.approx(small.max_required_width)


def test_foot_angle_raises_the_toes_toward_the_robot():
    flat, steep = FootModel(0.25, np.radians(30)), FootModel(0.25, np.radians(50))
    toe_flat = flat.T_world_foot() @ np.r_[flat.path[0], 1.0]
    toe_steep = steep.T_world_foot() @ np.r_[steep.path[0], 1.0]
    assert toe_steep[2] > toe_flat[2] and toe_steep[0] > toe_flat[0]  # higher, and less far toward the robot
    heel = flat.T_world_foot()[:3, 3]
    assert heel[2] == pytest.approx(0.45)
