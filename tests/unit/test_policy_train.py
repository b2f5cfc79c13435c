"""Training: loss alignment and weights, truncated BPTT, warm-up, overfitting, bounds, resume."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from console.errors import UserError
from console.policy.checkpoint import load_checkpoint
from console.policy.data import VECTORS, Normalizer, PolicyDataset, synthetic_episodes
from console.policy.model import PolicyModel, StepInput
from console.policy.train import (
    NO_AUGMENTATION,
    PRESETS,
    LossWeights,
    keypoint_warmup,
    learning_rate,
    mix_partners,
    noisy,
    resume_path,
    to_tensors,
    train,
    window_bounds,
    window_loss,
)

torch.set_num_threads(1)
CFG, TC = PRESETS["tiny"]
TC = replace(TC, threads=1)


def tiny_dataset(n=3, t=6, seed=0):
    eps = synthetic_episodes(n, t, 24, 32, seed=seed)
    conds = [{"foot_angle_deg": 30 + 10 * i} for i in range(n)]
    return PolicyDataset.from_sequences(CFG, eps, names=[f"ep{i}.h5" for i in range(n)], conditions=conds)


def tensors(ds):
    norm = Normalizer.fit({n: getattr(ds, n) for n in VECTORS})
    return to_tensors(ds.normalized(norm))


def test_loss_compares_prediction_at_t_with_target_at_t_plus_one_with_the_paper_weights():
    torch.manual_seed(0)
    model = PolicyModel(CFG)
    data = tensors(tiny_dataset())
    t = data["images"].shape[1]
    w = LossWeights()
    total, terms, _ = window_loss(model, data, data, 0, t - 1, None, w, keypoint_scale=0.5)
    # the same by hand, one step at a time
    outs, state = [], None
    for i in range(t):
        outs.append(model.step(StepInput(*(data[n][:, i] for n in ("images", *VECTORS))), state))
        state = outs[-1].state
    mse = lambda a, b: torch.mean((a - b) ** 2)  # noqa: E731
    hand = {"image": torch.stack([mse(outs[i].images, data["images"][:, i + 1]) for i in range(t - 1)]).mean(),
            "keypoint": torch.stack([mse(outs[i].dec_pts, outs[i + 1].enc_pts) for i in range(t - 1)]).mean()}
    hand.update({n: torch.stack([mse(getattr(outs[i], n), data[n][:, i + 1]) for i in range(t - 1)]).mean()
                 for n in VECTORS})
    for k, v in hand.items():
        assert terms[k].item() == pytest.approx(v.item(), rel=1e-5), k
    expected = (0.1 * hand["image"] + 1.5 * hand["angle"] + 1.0 * hand["torque"] + 0.2 * hand["tactile"]
                + 0.5 * 0.1 * hand["keypoint"])
    assert total.item() == pytest.approx(expected.item(), rel=1e-5)
    assert (w.image, w.angle, w.torque, w.tactile, w.keypoint) == (0.1, 1.5, 1.0, 0.2, 0.1)
    # the keypoint target is not detached: its gradient reaches the encoders
    total.backward()
    assert model.encoders[0].position[0].weight.grad.abs().sum() > 0


def test_a_detached_keypoint_target_no_longer_pulls_the_encoder_toward_the_prediction():
    """With the keypoint head silenced, the predicted keypoints do not depend on the encoder: the keypoint
    term's gradient on the encoder is then only the pull of its target, which detaching removes."""
    torch.manual_seed(0)
    model = PolicyModel(CFG)
    torch.nn.init.zeros_(model.heads[0][0].weight)
    data = tensors(tiny_dataset())
    t = data["images"].shape[1]
    only_keypoints = LossWeights(image=0.0, angle=0.0, torque=0.0, tactile=0.0, keypoint=1.0)
    grads = {}
    for detached in (False, True):
        model.zero_grad()
        total, _, _ = window_loss(model, data, data, 0, t - 1, None, only_keypoints, 1.0, detached)
        total.backward()
        grads[detached] = model.encoders[1].position[0].weight.grad.abs().sum().item()
    assert grads[False] > 0 and grads[True] == 0


def test_windows_carry_the_state_so_predictions_match_one_long_window():
    torch.manual_seed(0)
    model = PolicyModel(CFG)
    data = tensors(tiny_dataset(t=8))
    with torch.no_grad():
        whole, _, _ = model.forward_window(data, 0, 7, None)
        first, _, st = model.forward_window(data, 0, 3, None)
        second, _, _ = model.forward_window(data, 3, 7, st)
    assert torch.allclose(torch.cat([first["angle"], second["angle"]], 1), whole["angle"], atol=1e-6)


def test_the_command_as_angle_target_is_the_target_sent_one_step_earlier():
    eps = synthetic_episodes(2, 6, 24, 32, seed=1)
    for ep in eps:
        ep["command"] = ep["q"] + 0.01  # a lagging joint: the measured angle trails its target
    ds = PolicyDataset.from_sequences(CFG, eps)
    norm = Normalizer.fit({n: getattr(ds, n) for n in VECTORS})
    data = ds.normalized(norm, "command")
    assert np.allclose(norm.denormalize("angle", data["angle_target"][:, 1:]), ds.command[:, :-1], atol=1e-5)
    assert np.allclose(data["angle_target"][:, 0], data["angle"][:, 0])
    model = PolicyModel(CFG)
    t = tensors(ds)
    t["angle_target"] = torch.from_numpy(data["angle_target"])
    _, terms, _ = window_loss(model, t, t, 0, 5, None, LossWeights(), 1.0)
    pred, _, _ = model.forward_window(t, 0, 5, None)
    assert terms["angle"].item() == pytest.approx(torch.mean((pred["angle"] - t["angle_target"][:, 1:6]) ** 2).item(), rel=1e-5)
    for ep in eps:
        del ep["command"]
    with pytest.raises(UserError, match="no commands"):
        PolicyDataset.from_sequences(CFG, eps).normalized(norm, "command")


def test_window_bounds_cover_every_prediction_once():
    for steps, window, offset in [(210, 30, 30), (210, 30, 7), (6, 10, 3), (11, 0, 1)]:
        b = window_bounds(steps, window, offset)
        assert b[0][0] == 0 and b[-1][1] == steps - 1
        assert all(a[1] == c[0] for a, c in zip(b[:-1], b[1:], strict=True))
        assert all(0 < t1 - t0 <= max(window, steps) for t0, t1 in b)


def test_keypoint_warmup_is_a_monotone_s_curve_counted_in_epochs():
    vals = [keypoint_warmup(e, 100) for e in range(0, 121)]
    assert vals[0] == 0.0 and vals[100] == pytest.approx(1.0) and vals[120] == 1.0
    assert all(b >= a for a, b in zip(vals[:-1], vals[1:], strict=True))
    assert vals[50] == pytest.approx(0.5) and vals[10] < 0.1  # slow start
    assert keypoint_warmup(5, 0) == 1.0


def test_tiny_model_overfits_a_tiny_dataset(tmp_path):
    ds = tiny_dataset(n=2, t=6)
    tc = replace(TC, epochs=60, batch_size=2, window=0, vector_noise=0.0, image_noise=0.0, held_out=0,
                 keypoint_warmup_epochs=0, lr=3e-3)
    res = train(CFG, ds, tmp_path / "p.pt", tc, progress=False)
    first, last = res.history[0]["train"]["total"], res.history[-1]["train"]["total"]
    assert last < 0.5 * first, (first, last)
    assert res.best_epoch > 30


def test_bounds_come_from_the_training_split_only(tmp_path):
    ds = tiny_dataset(n=3)
    ds = replace(ds, tactile=ds.tactile + np.arange(3, dtype=np.float32)[:, None, None] * 100)  # episodes differ
    res = train(CFG, ds, tmp_path / "p.pt", replace(TC, epochs=1, held_out=1), progress=False)
    ck = load_checkpoint(res.checkpoint)
    train_names = ck.data_summary["train_episodes"]
    idx = [ds.names.index(n) for n in train_names]
    assert len(idx) == 2 and ck.data_summary["held_out_episodes"] not in train_names
    expected = Normalizer.fit({n: getattr(ds.subset(idx), n) for n in VECTORS})
    for n in VECTORS:
        assert np.allclose(ck.normalizer.low[n], expected.low[n]) and np.allclose(ck.normalizer.high[n],
                                                                                 expected.high[n])
    everything = Normalizer.fit({"tactile": ds.tactile})
    assert not np.allclose(ck.normalizer.high["tactile"], everything.high["tactile"]) or not np.allclose(
        ck.normalizer.low["tactile"], everything.low["tactile"])


def test_episodes_per_epoch_trains_each_epoch_on_that_many_episodes(tmp_path):
    ds = tiny_dataset(n=3)
    tc = replace(TC, epochs=2, held_out=0, batch_size=1)
    bounded = train(CFG, ds, tmp_path / "b.pt", replace(tc, episodes_per_epoch=2), progress=False)
    full = train(CFG, ds, tmp_path / "f.pt", tc, progress=False)
    assert [h["episodes"] for h in bounded.history] == [2, 2]
    assert [h["episodes"] for h in full.history] == [3, 3]
    assert [h["episodes"] for h in train(CFG, ds, tmp_path / "m.pt", replace(tc, episodes_per_epoch=9),
                                         progress=False).history] == [3, 3]  # more than there are: all
    with pytest.raises(ValueError, match="episodes_per_epoch must be 0 \\(all\\) or more, got -1"):
        replace(tc, episodes_per_epoch=-1)


def test_resume_continues_exactly_where_it_stopped(tmp_path):
    ds = tiny_dataset(n=3)
    tc = replace(TC, epochs=3)
    straight = train(CFG, ds, tmp_path / "a.pt", tc, progress=False)
    train(CFG, ds, tmp_path / "b.pt", replace(tc, epochs=1), progress=False)
    assert resume_path(tmp_path / "b.pt").is_file()
    resumed = train(CFG, ds, tmp_path / "b.pt", tc, resume=True, progress=False)
    assert resumed.epochs_run == 2 and len(resumed.history) == 3
    a = torch.load(resume_path(tmp_path / "a.pt"), weights_only=True)["model"]
    b = torch.load(resume_path(tmp_path / "b.pt"), weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert straight.history[-1]["train"] == pytest.approx(resumed.history[-1]["train"])


def test_resume_refuses_a_missing_or_different_run(tmp_path):
    ds = tiny_dataset(n=3)
    with pytest.raises(UserError, match="nothing to resume"):
        train(CFG, ds, tmp_path / "c.pt", TC, resume=True, progress=False)
    train(CFG, ds, tmp_path / "c.pt", replace(TC, epochs=1), progress=False)
    with pytest.raises(UserError, match="config"):
        train(replace(CFG, keypoints=2), ds, tmp_path / "c.pt", TC, resume=True, progress=False)


def test_a_delta_angle_target_is_the_next_command_minus_the_angle_it_was_sent_from():
    eps = synthetic_episodes(2, 6, 24, 32, seed=2)
    for ep in eps:
        ep["command"] = ep["q"] + 0.02
    ds = PolicyDataset.from_sequences(CFG, eps)
    delta = ds.angle_delta(ds.next_angle_target("command"))
    norm = Normalizer.fit({n: getattr(ds, n) for n in VECTORS} | {"angle_delta": delta})
    data = ds.normalized(norm, "command", "delta")
    want = ds.command[:, :-1] - ds.angle[:, :-1]  # step t's target, relative to what was measured at t
    assert np.allclose(norm.denormalize("angle_delta", data["angle_target"][:, 1:]), want, atol=1e-5)
    assert np.allclose(delta[:, 0], 0.0)
    assert np.all((data["angle_target"] >= -1e-6) & (data["angle_target"] <= 1 + 1e-6))
    both = ds.normalized(norm, "command", "hybrid")["angle_target"]  # absolute, then delta
    assert both.shape[-1] == 28 and np.allclose(both[..., 14:], data["angle_target"])
    assert np.allclose(both[..., :14], ds.normalized(norm, "command")["angle_target"])


def test_training_a_delta_policy_records_its_output_kind_and_its_delta_range(tmp_path):
    eps = synthetic_episodes(3, 8, 24, 32, seed=3)
    for ep in eps:
        ep["command"] = ep["q"] + 0.01
    cfg = replace(CFG, angle_output="delta")
    res = train(cfg, PolicyDataset.from_sequences(cfg, eps), tmp_path / "d.pt",
                replace(PRESETS["tiny"][1], epochs=1, angle_target="command"), progress=False)
    ck = load_checkpoint(res.checkpoint)
    assert ck.config.angle_output == "delta" and "angle_delta" in ck.normalizer.low
    with pytest.raises(ValueError, match="unknown angle output"):
        replace(CFG, angle_output="velocity")


def test_a_reference_policy_learns_each_episodes_difference_from_the_training_episodes_mean(tmp_path):
    """The reference is the training split's mean target per tick; it reaches the checkpoint, and an episode
    longer than it is measured from its last tick (a fine-tune's rollouts outlast the demos)."""
    eps = synthetic_episodes(4, 8, 24, 32, seed=6)
    for ep in eps:
        ep["command"] = ep["q"] + 0.01
    cfg = replace(CFG, angle_output="reference")
    ds = PolicyDataset.from_sequences(cfg, eps, conditions=[{"foot_angle_deg": a} for a in (30, 40, 50, 30)])
    tc = replace(PRESETS["tiny"][1], epochs=1, angle_target="command", held_out=1)
    ck = load_checkpoint(train(cfg, ds, tmp_path / "r.pt", tc, progress=False).checkpoint)
    train_idx = [ds.names.index(n) if ds.names else n for n in ck.data_summary["train_episodes"]]
    target = ds.next_angle_target("command")
    assert len(train_idx) == 3 and np.allclose(ck.normalizer.reference, target[train_idx].mean(0), atol=1e-6)
    assert ck.normalizer.to_dict() == Normalizer.from_dict(ck.normalizer.to_dict()).to_dict()
    data = ds.normalized(ck.normalizer, "command", "reference")["angle_target"]
    assert np.allclose(ck.normalizer.denormalize("angle_residual", data) + ck.normalizer.reference, target, atol=1e-5)
    longer = PolicyDataset.from_sequences(cfg, synthetic_episodes(1, 11, 24, 32, seed=7))
    residual = ck.normalizer.denormalize("angle_residual", longer.normalized(ck.normalizer, output="reference")["angle_target"])
    assert np.allclose(residual[0, 8:], longer.angle[0, 8:] - ck.normalizer.reference[-1], atol=1e-5)
    with pytest.raises(ValueError, match="no reference trajectory"):
        Normalizer.fit({"angle": ds.angle}).reference_at(0)


def test_a_longer_angle_horizon_targets_the_command_that_many_ticks_ahead():
    eps = synthetic_episodes(2, 8, 24, 32, seed=5)
    for ep in eps:
        ep["command"] = ep["q"] + 0.01
    ds = PolicyDataset.from_sequences(CFG, eps)
    one, four = ds.next_angle_target("command"), ds.next_angle_target("command", 4)
    assert np.allclose(four[:, 1:5], one[:, 4:8]) and np.allclose(four[:, 5:], one[:, 7:8])  # the end repeats
    assert np.allclose(four[:, 0], one[:, 0])
    with pytest.raises(ValueError, match="angle_horizon"):
        replace(CFG, angle_horizon=0)


def test_force_noise_sets_the_torque_and_tactile_input_noise_apart_from_the_angles():
    data = {n: torch.zeros(4, 50, 14 if n != "tactile" else 2) for n in VECTORS}
    data["images"] = torch.zeros(4, 50, 2, 1, 16, 16)
    tc = replace(PRESETS["tiny"][1], vector_noise=0.02, force_noise=0.3, image_noise=0.0, **NO_AUGMENTATION)
    out = noisy(data, tc, torch.Generator().manual_seed(0))
    assert out["angle"].std().item() == pytest.approx(0.02, rel=0.1)
    assert out["torque"].std().item() == pytest.approx(0.3, rel=0.1) and out["tactile"].std().item() == pytest.approx(0.3, rel=0.15)
    same = noisy(data, replace(tc, force_noise=None), torch.Generator().manual_seed(0))
    assert same["torque"].std().item() == pytest.approx(0.02, rel=0.1)


def test_angle_mix_pulls_each_episodes_angle_input_toward_another_episodes_and_leaves_the_rest():
    b, t = 4, 50
    data = {n: torch.rand(b, t, 14 if n != "tactile" else 2, generator=torch.Generator().manual_seed(1))
            for n in VECTORS}
    data["angle"] = torch.arange(b, dtype=torch.float32).view(b, 1, 1).expand(b, t, 14).clone()  # episode i: all i
    data["images"] = torch.zeros(b, t, 2, 1, 16, 16)
    tc = replace(PRESETS["tiny"][1], vector_noise=0.0, image_noise=0.0, angle_mix=1.0, **NO_AUGMENTATION)
    out = noisy(data, tc, torch.Generator().manual_seed(0))
    for i in range(b):
        moved = out["angle"][i] - i
        assert torch.allclose(moved, moved[0, 0].expand_as(moved))  # one fraction for the whole episode
        assert moved[0, 0].abs().item() > 0  # toward another episode ...
        assert out["angle"][i].min().item() >= 0 and out["angle"][i].max().item() <= b - 1  # ... between the two
    assert torch.equal(out["torque"], data["torque"]) and torch.equal(out["tactile"], data["tactile"])
    assert torch.equal(noisy(data, replace(tc, angle_mix=0.0), torch.Generator())["angle"], data["angle"])


def test_angle_mix_across_angles_picks_the_same_seed_at_another_angle_and_mixes_toward_the_given_partner():
    conds = tuple({"foot_angle_deg": a, "seed": s} for s in (0, 1) for a in (30.0, 40.0, 50.0))
    conds += ({"foot_angle_deg": 30.0, "seed": 7}, {"foot_angle_deg": 30.0, "seed": None})
    partners = mix_partners(conds)
    assert partners[0] == [1, 2] and partners[4] == [3, 5]  # same seed, other angles
    assert partners[6] == [1, 2, 4, 5]  # no other angle of seed 7: any other angle
    assert partners[7] == [1, 2, 4, 5]  # seed unknown: any other angle
    assert mix_partners(({"foot_angle_deg": 30.0}, {"foot_angle_deg": 30.0})) == [[1], [0]]  # one angle: any other
    b, t = 3, 20
    data = {n: torch.zeros(b, t, 14 if n != "tactile" else 2) for n in VECTORS}
    data["images"] = torch.zeros(b, t, 2, 1, 16, 16)
    tc = replace(PRESETS["tiny"][1], vector_noise=0.0, image_noise=0.0, angle_mix=1.0, **NO_AUGMENTATION)
    partner = torch.full((b, t, 14), 2.0)
    out = noisy(data, tc, torch.Generator().manual_seed(0), partner_angle=partner)["angle"]
    assert (out > 0).all() and (out <= 2).all()  # pulled toward the given partner, not the batch (all 0)
    single = {k: v[:1] for k, v in data.items()}  # a batch of one still mixes with its given partner
    assert (noisy(single, tc, torch.Generator().manual_seed(0), partner_angle=partner[:1])["angle"] > 0).all()
    with pytest.raises(ValueError, match="unknown angle_mix_partner 'other-angle'"):
        replace(tc, angle_mix_partner="other-angle")


def test_the_learning_rate_is_constant_or_falls_by_a_cosine_to_its_final_value():
    tc = replace(PRESETS["tiny"][1], lr=1e-3, epochs=11)
    assert [learning_rate(tc, e) for e in (0, 5, 10)] == [1e-3] * 3
    cos = replace(tc, lr_final=1e-5)
    rates = [learning_rate(cos, e) for e in range(11)]
    assert rates[0] == pytest.approx(1e-3) and rates[-1] == pytest.approx(1e-5)
    assert rates[5] == pytest.approx((1e-3 + 1e-5) / 2)
    assert all(a > b for a, b in zip(rates[:-1], rates[1:], strict=True))
