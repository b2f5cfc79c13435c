"""Image augmentation while training: each one changes what it should and nothing else."""

from dataclasses import replace

import pytest
import torch
import torch.nn.functional as F

from console.policy.augment import (
    DEPTH_FLOOR,
    Augmentation,
    augment_images,
    depth_noise,
    drop_holes,
    move_edges,
    shift_objects,
)
from console.policy.data import PolicyDataset, synthetic_episodes
from console.policy.train import PRESETS, noisy, to_tensors, train

torch.set_num_threads(1)
RECIPE = PRESETS["default"][1].augmentation


def blobs(n=64, size=16, seed=0) -> torch.Tensor:
    """(n, size, size) masked-depth-like images: a random rectangle of depth in [0.3, 0.9], zero elsewhere,
    at least 2 px from the border."""
    g = torch.Generator().manual_seed(seed)
    x = torch.zeros(n, size, size)
    for i in range(n):
        r0, c0 = torch.randint(2, size // 2, (2,), generator=g).tolist()
        h, w = torch.randint(3, size // 2 - 1, (2,), generator=g).tolist()
        x[i, r0 : r0 + h, c0 : c0 + w] = 0.3 + 0.6 * torch.rand(h, w, generator=g)
    return x


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


def ring(mask: torch.Tensor) -> torch.Tensor:
    """Pixels within 1 px (8-neighbourhood) of the mask boundary, inside or outside."""
    m = mask.float()[:, None]
    grown = F.max_pool2d(m, 3, 1, 1)[:, 0] > 0
    shrunk = (1 - F.max_pool2d(1 - m, 3, 1, 1))[:, 0] > 0
    return grown & ~shrunk


def test_off_is_the_identity_and_draws_nothing():
    x = blobs()[:, None, None]  # (N, T=1, O=1... ) any leading shape
    g = gen()
    state = g.get_state()
    assert Augmentation().off
    assert augment_images(x, Augmentation(), g) is x
    assert torch.equal(g.get_state(), state)
    flat = x[:, 0, 0]
    for f, args in ((move_edges, (0.0,)), (drop_holes, (0.0, 2)), (shift_objects, (0,)), (depth_noise, (0.0, 0.0))):
        assert f(flat, *args, g) is flat
    assert torch.equal(g.get_state(), state)


def test_edges_change_only_the_boundary_ring_and_keep_values_between_eroded_and_dilated():
    x = blobs()
    y = move_edges(x, 1.0, gen())
    changed = y != x
    assert changed.any()
    assert not (changed & ~ring(x > 0)).any()  # interior and far background untouched
    grown = (y > 0) & ~(x > 0)
    per_image_grow, per_image_shrink = grown.flatten(1).any(1), (y < x).flatten(1).any(1)
    assert not (per_image_grow & per_image_shrink).any()  # each image moves its edge one way
    assert per_image_grow.any() and per_image_shrink.any()
    assert y.min() >= 0 and y.max() <= x.max()


def test_holes_zero_only_object_pixels_in_one_small_patch():
    x = blobs()
    y = drop_holes(x, 1.0, 2, gen())
    changed = y != x
    assert not (changed & (x == 0)).any()  # background stays 0
    assert (y[changed] == 0).all()
    counts = changed.flatten(1).sum(1)
    assert (counts >= 1).all() and (counts <= 4).all()  # every image (prob 1) loses at most a 2x2 patch
    half = drop_holes(x, 0.5, 2, gen(1)).ne(x).flatten(1).any(1).float().mean()
    assert 0.25 < half < 0.75


def test_shifts_move_each_object_image_whole_by_at_most_the_limit():
    x = blobs()
    y = shift_objects(x, 1, gen())
    offsets = []
    for i in range(len(x)):
        found = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
                 if torch.equal(y[i], torch.roll(x[i], (dy, dx), (0, 1)))]  # blobs are 2 px off the border
        assert found, f"image {i} is not a whole shift of its input"
        offsets.append(found[0])
    assert len(set(offsets)) > 3  # independently drawn per object image
    assert torch.allclose(y.sum((1, 2)), x.sum((1, 2)))


def test_shifts_at_the_border_zero_fill_instead_of_wrapping():
    x = torch.zeros(1, 8, 8)
    x[0, :, 0] = 0.5  # a column on the left border
    ys = [shift_objects(x, 1, gen(s)) for s in range(20)]
    assert all(y[0, :, -1].eq(0).all() for y in ys)  # nothing wraps to the right border


def test_depth_noise_keeps_the_support_and_background_zero():
    x = blobs()
    y = depth_noise(x, 0.05, 0.01, gen())
    assert torch.equal(y > 0, x > 0)
    assert (y[x == 0] == 0).all()
    inside = x > 0
    assert (y[inside] != x[inside]).float().mean() > 0.99
    assert y[inside].min() >= DEPTH_FLOOR and y.max() <= 1.0
    ratio = (y / x.clamp_min(1e-9))[inside]
    assert 0.8 < ratio.mean() < 1.2  # multiplicative around 1


def test_augment_images_keeps_the_shape_is_seeded_and_skips_depth_noise_for_masks():
    x = blobs(24).reshape(2, 6, 2, 1, 16, 16)  # (B, T, O, 1, S, S)
    a = augment_images(x, RECIPE, gen(3))
    b = augment_images(x, RECIPE, gen(3))
    c = augment_images(x, RECIPE, gen(4))
    assert a.shape == x.shape and torch.equal(a, b) and not torch.equal(a, c)
    assert a.min() >= 0 and a.max() <= 1
    masks = (x > 0).float()
    m = augment_images(masks, RECIPE, gen(3), masked_depth=False)
    assert m.min() >= 0 and m.max() <= 1 and not torch.equal(m, masks)
    only_depth = Augmentation(depth_scale=0.1, depth_noise=0.05)
    assert torch.equal(augment_images(masks, only_depth, gen(), masked_depth=False), masks)
    with pytest.raises(ValueError):
        augment_images(torch.zeros(1, 3, 8, 8), RECIPE, gen())
    with pytest.raises(ValueError):
        Augmentation(edge_px=2.0)


def test_training_augments_inputs_only_and_the_checkpoint_records_it(tmp_path):
    cfg, tc = PRESETS["tiny"]
    tc = replace(tc, threads=1, epochs=1, image_noise=0.0, vector_noise=0.0)
    ds = PolicyDataset.from_sequences(cfg, synthetic_episodes(3, 6, 24, 32, seed=0), names=["a", "b", "c"])
    clean = to_tensors({"images": ds.images, "angle": ds.angle, "torque": ds.torque, "tactile": ds.tactile})
    out = noisy(clean, tc, gen())
    assert not torch.equal(out["images"], clean["images"]) and out["images"].shape == clean["images"].shape
    assert torch.equal(out["angle"], clean["angle"])  # vectors: only their own noise, here 0
    assert noisy(clean, tc, gen(), "rgb")["images"] is clean["images"]
    from console.policy.checkpoint import load_checkpoint

    train(cfg, ds, tmp_path / "p.pt", tc, progress=False)
    rec = load_checkpoint(tmp_path / "p.pt").train_summary["augmentation"]
    assert rec == {"edge_px": tc.aug_edge_px, "hole_prob": tc.aug_hole_prob, "hole_px": tc.aug_hole_px,
                   "shift_px": tc.aug_shift_px, "depth_scale": tc.aug_depth_scale,
                   "depth_noise": tc.aug_depth_noise, "images": "masked_depth"}
    assert not Augmentation(**{k: v for k, v in rec.items() if k != "images"}).off


def test_presets_carry_the_recipe_augmentation_and_no_augment_turns_it_off():
    from console.policy.train import preset_configs

    for preset in ("paper", "default", "tiny"):
        _, tc = preset_configs(preset)
        assert tc.augmentation == RECIPE and not tc.augmentation.off
        _, off = preset_configs(preset, augment=False)
        assert off.augmentation.off and replace(off, **{k: getattr(tc, k) for k in vars(tc) if k.startswith("aug_")}) == tc
