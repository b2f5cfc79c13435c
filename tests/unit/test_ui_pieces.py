"""The UI's pure pieces: ray -> pixel and overlay composition (the robot view: test_robot_view.py)."""

import numpy as np
import pytest

from console.ui.camera import pixel_from_ray
from console.ui.overlay import OBJECT_COLORS, OverlayOptions, compose


def test_pixel_from_ray_inverts_a_projection():
    T = np.eye(4)
    T[:3, 3] = (0.5, 0.2, 1.0)
    R = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float).T  # any rotation
    T[:3, :3] = R
    size, image = (0.4, 0.3), (120, 160)
    u, v = 37.25, 81.5
    local = np.array([(u / 160 - 0.5) * 0.4, (v / 120 - 0.5) * 0.3, 0.0])
    hit_world = R @ local + T[:3, 3]
    origin = hit_world - 0.7 * R[:, 2] + 0.1 * R[:, 0]
    got = pixel_from_ray(origin, hit_world - origin, T, size, image)
    assert got == pytest.approx((u, v), abs=1e-9)
    assert pixel_from_ray(origin, -(hit_world - origin), T, size, image) is None, "behind the viewer"
    outside = R @ np.array([0.3, 0.0, 0.0]) + T[:3, 3]
    assert pixel_from_ray(origin, outside - origin, T, size, image) is None, "off the image"


def test_overlay_draws_masks_in_object_colours_and_prompts_at_their_pixels():
    rgb = np.zeros((30, 40, 3), np.uint8)
    masks = np.zeros((2, 30, 40), bool)
    masks[0, 5:10, 5:10] = True
    img = compose(rgb, masks, None, {"foot": [[30.0, 20.0, 1]]}, None, None, OverlayOptions(scale=2))
    assert img.shape == (60, 80, 3)
    inside = img[15, 15].astype(int)
    assert np.allclose(inside, np.array(OBJECT_COLORS["sock"]) // 2, atol=1)
    assert img[40, 60].any(), "the positive prompt marker is drawn at (u, v) * scale"

