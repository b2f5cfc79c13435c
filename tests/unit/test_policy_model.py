"""The whole network: shapes, parameter counts, variants."""

import pytest
import torch

from console.policy.config import VARIANTS, PolicyConfig
from console.policy.model import PolicyModel, StepInput, count_parameters
from console.policy.train import PRESETS, TrainConfig, loss_terms, weighted

torch.set_num_threads(1)

TINY = PolicyConfig(image_size=16, keypoints=3, channels=(4, 8), hidden=12, union_hidden=6, flat_hidden=12)


def step_input(cfg, b=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    s = cfg.image_size
    return StepInput(torch.rand(b, cfg.num_objects, cfg.image_channels, s, s, generator=g),
                     torch.rand(b, cfg.joint_dim, generator=g), torch.rand(b, cfg.torque_dim, generator=g),
                     torch.rand(b, cfg.tactile_dim, generator=g))


def hand_count(k=5, c1=16, c2=32, j=14, tq=14, ds=2, h=50, u=20, mid=8, objects=2):
    conv = lambda a, b: a * b * 9 + b  # noqa: E731 - 3x3 (transposed) conv with bias
    lstm = lambda i, n: 4 * n * (i + n) + 8 * n  # noqa: E731 - LSTMCell, two biases
    stack = conv(1, c1) + conv(c1, c2) + conv(c2, k)
    decoder = conv(k, c2) + conv(c2, c1) + conv(c1, 1)
    d = max(mid // 2, 4)
    sk = lambda groups: groups * mid * 3 + mid + groups * mid * 5 + mid + (mid * d + d) + (d * 2 * mid + 2 * mid) \
        + (mid * groups + groups)  # noqa: E731
    kp = objects * k * 3
    bottoms = sum(lstm(i, h) for i in (kp, j, tq, ds))
    union = lstm(4 * h, u) + (u * 4 * h + 4 * h)
    heads = sum(h * o + o for o in (kp, j, tq, ds))
    return objects * (2 * stack + decoder) + sk(2) + sk(1) + bottoms + union + heads


def test_paper_preset_parameter_count_matches_hand_count():
    paper = PRESETS["paper"][0]
    assert paper.image_size == 64 and paper.tactile_dim == 2
    assert count_parameters(PolicyModel(paper)) == hand_count() == 116_565
    # the note's count with a 4-value tactile vector
    assert count_parameters(PolicyModel(PolicyConfig(tactile_dim=4))) == hand_count(ds=4) == 117_067
    # fully convolutional: the same at 128 px
    assert count_parameters(PolicyModel(PolicyConfig(image_size=128))) == 116_565


@pytest.mark.parametrize("size", [16, 64])
def test_step_shapes(size):
    cfg = PolicyConfig(image_size=size) if size == 64 else TINY
    model = PolicyModel(cfg)
    out = model.step(step_input(cfg))
    s = cfg.map_size
    assert out.images.shape == (2, 2, 1, size, size)
    assert out.enc_pts.shape == out.dec_pts.shape == (2, 2, cfg.keypoints, 3)
    assert out.attention.shape == (2, 2, cfg.keypoints, s, s)
    assert out.angle.shape == (2, 14) and out.torque.shape == (2, 14) and out.tactile.shape == (2, 2)
    assert len(out.state) == 5  # four bottom LSTMs + union
    assert ((out.enc_pts[..., :2] >= 0) & (out.enc_pts[..., :2] <= 1)).all()


def test_skipping_the_decoders_changes_nothing_else():
    model = PolicyModel(TINY)
    x = step_input(TINY)
    full = model.step(x)
    lean = model.step(x, decode_images=False)
    for name in ("angle", "torque", "tactile", "enc_pts", "dec_pts"):
        assert torch.equal(getattr(full, name), getattr(lean, name))
    assert all(torch.equal(a, b) for pa, pb in zip(full.state, lean.state, strict=True)
               for a, b in zip(pa, pb, strict=True))


def test_z_of_a_keypoint_is_the_masked_depth_it_attends_to():
    model = PolicyModel(TINY)
    x = step_input(TINY)
    pts, att = model.attend(x.images)
    d = x.images[:, :, 0, 3:-3, 3:-3]  # (B, O, S, S)
    assert torch.allclose(pts[..., 2], (att * d[:, :, None]).sum((-1, -2)), atol=1e-5)


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_builds_steps_and_trains_one_batch(variant):
    from dataclasses import replace

    torch.manual_seed(0)
    cfg = replace(TINY, variant=variant)
    model = PolicyModel(cfg)
    t = 5
    seq = [step_input(cfg, seed=i) for i in range(t)]
    data = {n: torch.stack([getattr(s, n) for s in seq], 1) for n in ("images", "angle", "torque", "tactile")}
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    pred, enc, state = model.forward_window(data, 0, t - 1, None)
    loss = weighted(loss_terms(pred, enc, {k: v[:, 1:] for k, v in data.items()}), TrainConfig().weights, 1.0)
    loss.backward()
    opt.step()
    assert torch.isfinite(loss)
    changed = [k for k, v in model.state_dict().items() if not torch.equal(v, before[k])]
    assert any("heads" in k for k in changed) and any("encoders" in k for k in changed)
    if variant == "no_sam_dam":
        assert pred["images"].shape[2:4] == (1, 3) and torch.all(enc[..., 2] == 0)
    if variant == "no_hlstm":
        assert len(state) == 1
    assert hasattr(model, "sk_torque") == (variant != "no_sknet")


def test_the_mask_centroid_keypoint_follows_the_mask_and_the_decoders_use_the_learned_ones():
    from dataclasses import replace

    cfg = replace(TINY, mask_centroid=True)
    model = PolicyModel(cfg)
    images = torch.zeros(1, 2, 1, 16, 16)
    images[0, 1, 0, 4:8, 4:8] = 0.5  # the foot at the top left
    out = model.step(StepInput(images, *(v[:1] for v in step_input(cfg)[1:4])))
    assert out.enc_pts.shape == out.dec_pts.shape == (1, 2, cfg.keypoints + 1, 3)
    assert out.images.shape == (1, 2, 1, 16, 16)
    moved = torch.roll(images, shifts=(6, 6), dims=(-2, -1))  # ... moved 6 px down and right
    pts, _ = model.attend(moved)
    assert (pts[0, 1, -1, :2] - out.enc_pts[0, 1, -1, :2]).tolist() == pytest.approx([6 / 9, 6 / 9], abs=1e-5)  # 6 of 9 cells
    assert pts[0, 1, -1, 2].item() == pytest.approx(0.5)
    assert pts[0, 0, -1].tolist() == pytest.approx([0.5, 0.5, 0.0], abs=1e-5)  # no sock in view
    with pytest.raises(ValueError, match="no_sam_dam"):
        replace(TINY, variant="no_sam_dam", mask_centroid=True)
    with pytest.raises(ValueError, match="temperature must be above 0"):
        replace(TINY, temperature=0.0)


@pytest.mark.parametrize("variant", ["full", "no_hlstm"])
def test_a_clock_network_reads_the_ticks_since_the_run_started_in_training_as_online(variant):
    """forward_window gives step t the clock of tick t, as the online step is given it, and the clock stops at N."""
    from dataclasses import replace

    torch.manual_seed(0)
    cfg = replace(TINY, variant=variant, clock_ticks=4)
    model = PolicyModel(cfg)
    assert model.clock(torch.tensor([0, 2, 4, 9])).squeeze(-1).tolist() == [0.0, 0.5, 1.0, 1.0]
    t = 7
    seq = [step_input(cfg, seed=i) for i in range(t)]
    data = {n: torch.stack([getattr(s, n) for s in seq], 1) for n in ("images", "angle", "torque", "tactile")}
    with torch.no_grad():
        first, _, state = model.forward_window(data, 0, 3, None)  # two windows: the second starts at tick 3
        second, _, _ = model.forward_window(data, 3, t - 1, state)
        state, stepped = None, []
        for i in range(t - 1):
            out = model.step(seq[i]._replace(clock=model.clock(torch.tensor([i, i]))), state)
            state = out.state
            stepped.append(out.angle)
        assert torch.allclose(torch.cat((first["angle"], second["angle"]), 1), torch.stack(stepped, 1), atol=1e-6)
        late = model.step(seq[0]._replace(clock=model.clock(torch.tensor([5, 5]))))  # the same inputs, later
        assert not torch.allclose(late.angle, model.step(seq[0]._replace(clock=model.clock(torch.tensor([0, 0])))).angle)
        with pytest.raises(ValueError, match="clock"):
            model.step(seq[0])
    with pytest.raises(ValueError, match="clock_ticks"):
        replace(TINY, clock_ticks=-1)
