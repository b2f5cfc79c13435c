"""Masked depth as the paper defines it, and the relative inverse depth signal of the sim backend."""

import numpy as np
import pytest

from console.errors import UserError
from console.perception.depth import make_depth, relative_inverse_depth
from console.perception.masked import masked_depth


def test_masked_depth_is_mask_over_255_times_depth():
    rng = np.random.default_rng(0)
    depth = rng.random((6, 8)).astype(np.float32)
    masks = rng.random((2, 6, 8)) > 0.5
    md = masked_depth(masks, depth)
    m255 = masks.astype(np.uint8) * 255
    assert md.values.dtype == np.float32 and md.values.shape == (2, 6, 8) and md.objects == ("sock", "foot")
    np.testing.assert_array_equal(md.values, (m255 / 255.0 * depth).astype(np.float32))
    assert (md.values[~masks] == 0).all()
    np.testing.assert_array_equal(masked_depth(m255, depth).values, md.values)  # 0/255 images too
    nan = masked_depth(masks, depth, outside="nan").values
    assert np.isnan(nan[~masks]).all() and (nan[masks] == depth[np.nonzero(masks)[1:]]).all()


def test_masked_depth_rejects_mismatched_shapes():
    with pytest.raises(UserError, match="do not match"):
        masked_depth(np.zeros((2, 4, 4), bool), np.zeros((4, 5), np.float32))
    with pytest.raises(UserError, match="expected 2 masks"):
        masked_depth(np.zeros((3, 4, 4), bool), np.zeros((4, 4), np.float32))


def test_relative_inverse_depth_is_normalised_disparity():
    z = np.array([[0.5, 1.0], [2.0, 0.0]], np.float32)  # 0 = no hit
    d = relative_inverse_depth(z)
    inv = np.array([2.0, 1.0, 0.5])
    np.testing.assert_allclose(d.ravel()[:3], (inv - 0.5) / 1.5, rtol=1e-6)
    assert d[1, 1] == 0.0 and d.dtype == np.float32
    assert d[0, 0] == 1.0  # nearest is 1
    np.testing.assert_array_equal(relative_inverse_depth(np.full((2, 2), 1.5, np.float32)), 1.0)
    np.testing.assert_array_equal(relative_inverse_depth(np.zeros((2, 2), np.float32)), 0.0)


def test_sim_depth_backend_needs_the_rendered_depth():
    sim = make_depth("sim")
    rgb = np.zeros((2, 2, 3), np.uint8)
    z = np.array([[0.5, 1.0], [2.0, 0.0]], np.float32)
    np.testing.assert_array_equal(sim.estimate(rgb, z), relative_inverse_depth(z))
    with pytest.raises(UserError, match="needs the simulator's depth"):
        sim.estimate(rgb)
    with pytest.raises(UserError, match="unknown depth backend 'lidar'"):
        make_depth("lidar")
