"""Policy data preparation and normalisation."""

from dataclasses import replace

import numpy as np
import pytest

from console.errors import UserError
from console.policy.config import PolicyConfig
from console.policy.data import (
    Normalizer,
    PolicyDataset,
    held_out_split,
    masked_depth,
    prepare_images,
    synthetic_episodes,
)

CFG = PolicyConfig(image_size=16)


def test_normalizer_round_trip_and_range():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 20, 5)).astype(np.float32) * [1, 10, 100, 0.1, 1]
    norm = Normalizer.fit({"angle": x})
    n = norm.normalize("angle", x)
    assert n.min() == pytest.approx(0.0, abs=1e-6) and n.max() == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(norm.denormalize("angle", n), x, atol=1e-4)
    back = Normalizer.from_dict(norm.to_dict())
    assert np.array_equal(back.low["angle"], norm.low["angle"])


def test_constant_channel_gets_no_nan():
    x = np.zeros((2, 10, 3), np.float32)
    x[..., 1] = 5.0
    x[..., 2] = np.arange(10)
    norm = Normalizer.fit({"tactile": x})
    assert norm.high["tactile"][1] == pytest.approx(5.0 + 1e-6)
    n = norm.normalize("tactile", x)
    assert np.isfinite(n).all() and np.allclose(n[..., :2], 0.0)
    assert np.allclose(norm.denormalize("tactile", n), x, atol=1e-5)


def test_masked_depth_and_resize_to_network_images():
    masks = np.zeros((1, 2, 24, 32), bool)
    masks[0, 0, :12] = True  # sock: top half
    masks[0, 1, :, 16:] = True  # foot: right half
    depth = np.full((1, 24, 32), 0.5, np.float32)
    depth[0, 0, 0] = np.nan
    md = masked_depth(masks, depth)
    assert md[0, 0, 0, 0] == 0.0 and md[0, 0, 20, 0] == 0.0 and md[0, 0, 5, 5] == 0.5
    img = prepare_images(CFG, md, masks, None)
    assert img.shape == (1, 2, 1, 16, 16) and img.dtype == np.float32
    assert img[0, 0, 0, 0, 0] < 0.5  # the NaN pixel counts as background
    assert np.allclose(img[0, 0, 0, 1:8], 0.5) and np.allclose(img[0, 0, 0, 8:], 0.0)
    assert np.allclose(img[0, 1, 0, :, 8:], 0.5) and np.allclose(img[0, 1, 0, :, :8], 0.0)
    mask_img = prepare_images(replace(CFG, variant="no_dam"), None, masks, None)
    assert np.allclose(mask_img[0, 1, 0, :, 8:], 1.0)
    rgb = np.full((1, 24, 32, 3), 255, np.uint8)
    rgb_img = prepare_images(replace(CFG, variant="no_sam_dam"), None, None, rgb)
    assert rgb_img.shape == (1, 1, 3, 16, 16) and np.allclose(rgb_img, 1.0)
    with pytest.raises(UserError, match="needs RGB"):
        prepare_images(replace(CFG, variant="no_sam_dam"), md, masks, None)


def test_nan_background_never_reaches_the_network():
    md = np.full((1, 2, 24, 32), np.nan, np.float32)
    md[:, :, 4:10, 4:10] = 0.7
    img = prepare_images(replace(CFG, blur_sigma_px=1.5), md, None, None)
    assert np.isfinite(img).all() and img.max() <= 1.0 and img.max() > 0.3


def test_dataset_pads_short_episodes_by_holding_the_last_frame():
    eps = synthetic_episodes(2, 8, 24, 32, seed=0)
    short = {k: v[:5] for k, v in eps[1].items()}
    ds = PolicyDataset.from_sequences(CFG, [eps[0], short], names=["a", "b"])
    assert ds.images.shape == (2, 8, 2, 1, 16, 16) and ds.lengths == (8, 5)
    assert np.array_equal(ds.angle[1, 5:], np.repeat(short["q"][-1:], 3, 0))
    assert ds.subset([1]).names == ("b",)
    with pytest.raises(UserError, match="different lengths"):
        PolicyDataset.from_sequences(CFG, [{**eps[0], "q": eps[0]["q"][:3]}])


def test_held_out_episodes_come_from_different_foot_angles():
    eps = synthetic_episodes(6, 3, 12, 16, seed=0)
    conds = [{"foot_angle_deg": a} for a in (30, 30, 40, 40, 50, 50)]
    ds = PolicyDataset.from_sequences(CFG, eps, names=[str(i) for i in range(6)], conditions=conds)
    train, held = held_out_split(ds, 2, seed=3)
    assert len(held) == 2 and sorted(train + held) == list(range(6))
    assert conds[held[0]]["foot_angle_deg"] != conds[held[1]]["foot_angle_deg"]
    assert held_out_split(ds, 0) == (list(range(6)), [])
