"""The online runner: the same numbers as the training forward pass, warm-up, clamping."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from console.policy.checkpoint import Checkpoint
from console.policy.data import (
    VECTORS,
    Normalizer,
    PolicyDataset,
    masked_depth,
    prepare_images,
    synthetic_episodes,
)
from console.policy.model import PolicyModel, StepInput
from console.policy.runner import PolicyObservation, PolicyRunner, RunnerConfig
from console.policy.train import PRESETS, to_tensors

torch.set_num_threads(1)
CFG = PRESETS["tiny"][0]
T = 7


@pytest.fixture(scope="module")
def setup():
    torch.manual_seed(0)
    eps = synthetic_episodes(2, T, 24, 32, seed=4)
    ds = PolicyDataset.from_sequences(CFG, eps)
    norm = Normalizer.fit({n: getattr(ds, n) for n in VECTORS})
    model = PolicyModel(CFG)
    return eps, ds, norm, Checkpoint(CFG, norm, model.state_dict())


def observations(ep):
    md = masked_depth(ep["masks"], ep["depth"])
    return [PolicyObservation(md[t], ep["masks"][t], ep["rgb"][t], ep["q"][t], ep["tau"][t], ep["tactile"][t])
            for t in range(len(ep["q"]))]


@pytest.mark.parametrize("clock_ticks", [0, 4])
def test_online_steps_equal_the_teacher_forced_training_forward(setup, clock_ticks):
    """With a clock (which stops at tick 4 of 7) the runner counts ticks from its reset, as training does."""
    eps, ds, norm, ck = setup
    if clock_ticks:
        torch.manual_seed(2)
        cfg = replace(CFG, clock_ticks=clock_ticks)
        ck = Checkpoint(cfg, norm, PolicyModel(cfg).state_dict())
    model = ck.build_model()
    data = to_tensors(ds.subset([1]).normalized(norm))
    with torch.no_grad():
        pred, enc, _ = model.forward_window(data, 0, T - 1, None)
    runner = PolicyRunner(ck, RunnerConfig(warmup=False))
    outs = [runner.step(o) for o in observations(eps[1])]
    q_expected = norm.denormalize("angle", np.clip(pred["angle"][0].numpy(), 0, 1))
    assert np.allclose(np.stack([o.q_arm_next for o in outs[:-1]]), q_expected, atol=1e-5)
    assert np.allclose(np.stack([o.keypoints_now for o in outs]), enc[0].numpy(), atol=1e-5)
    kp_next = np.stack([o.keypoints_next for o in outs[:-1]])
    assert np.allclose(kp_next[..., 2], pred["dec_pts"][0, ..., 2].numpy(), atol=1e-5)
    assert [o.tick for o in outs] == list(range(T)) and all(o.latency_ms > 0 for o in outs)
    assert outs[0].keypoints_now.shape == (2, CFG.keypoints, 3)
    runner.reset()
    again = runner.step(observations(eps[1])[0])
    assert again.tick == 0 and np.allclose(again.q_arm_next, outs[0].q_arm_next)


def test_warmup_blend_starts_at_the_measured_angle_and_fades_out(setup):
    eps, _, _, ck = setup
    runner = PolicyRunner(ck, RunnerConfig(warmup_start=2, warmup_end=5))
    ratios = [runner.blend_ratio(t) for t in range(10)]
    assert ratios[:2] == [1.0, 1.0] and ratios[2] == pytest.approx(0.8) and ratios[6:] == [0.0] * 4
    assert all(b <= a for a, b in zip(ratios[:-1], ratios[1:], strict=True))
    obs = observations(eps[0])
    first = runner.step(obs[0])
    assert np.allclose(first.q_arm_next, obs[0].q_arm)
    plain = PolicyRunner(ck, RunnerConfig(warmup=False))
    p = [plain.step(o) for o in obs[:3]]
    runner.reset()
    w = [runner.step(o) for o in obs[:3]]
    assert np.allclose(w[2].q_arm_next, 0.2 * p[2].q_arm_next + 0.8 * obs[2].q_arm, atol=1e-5)


def test_output_stays_in_the_training_range_and_mixing_uses_the_last_prediction(setup):
    eps, _, norm, ck = setup
    obs = observations(eps[0])
    wild = [PolicyObservation(o.masked_depth, o.masks, o.rgb, o.q_arm + 50.0, o.tau_arm * -40, o.tactile + 1e3)
            for o in obs]
    runner = PolicyRunner(ck, RunnerConfig(warmup=False))
    for o in wild:
        q = runner.step(o).q_arm_next
        assert np.all(q >= norm.low["angle"] - 1e-6) and np.all(q <= norm.high["angle"] + 1e-6)
    plain = PolicyRunner(ck, RunnerConfig(warmup=False))
    mixed = PolicyRunner(ck, RunnerConfig(warmup=False, input_mix=0.5))
    a = [plain.step(o).q_arm_next for o in obs[:3]]
    b = [mixed.step(o).q_arm_next for o in obs[:3]]
    assert np.allclose(a[0], b[0]) and not np.allclose(a[2], b[2])


@pytest.mark.parametrize("output, horizon", [("delta", 1), ("hybrid", 1), ("absolute", 4), ("delta", 4),
                                             ("reference", 1), ("reference", 4)])
def test_a_stepping_policy_goes_from_its_last_target_toward_its_head(setup, output, horizon):
    eps, ds, _, _ = setup
    cfg = replace(CFG, angle_output=output, angle_anchor=0.25, angle_horizon=horizon)
    reference = ds.angle.mean(0)[:4] + 0.05  # shorter than the episode: its last tick holds
    residual = ds.angle - reference[np.minimum(np.arange(T), 3)]
    norm = Normalizer.fit({n: getattr(ds, n) for n in VECTORS} | {"angle_delta": ds.angle_delta(ds.angle),
                                                                  "angle_residual": residual}, reference)
    ck = Checkpoint(cfg, norm, PolicyModel(cfg).state_dict())
    data = to_tensors(ds.subset([0]).normalized(norm, output=output, horizon=horizon))
    with torch.no_grad():
        head = np.clip(ck.build_model().forward_window(data, 0, T - 1, None)[0]["angle"][0].numpy(), 0, 1)
    assert head.shape[-1] == (28 if output == "hybrid" else 14)
    obs = observations(eps[0])
    q = np.stack([o.q_arm for o in obs[:-1]])
    if output == "absolute":
        ahead = norm.denormalize("angle", head)
    elif output == "reference":  # the head at tick t is measured from the reference's tick t + 1
        ahead = reference[[1, 2, 3, 3, 3, 3]] + norm.denormalize("angle_residual", head)
    else:
        ahead = q + norm.denormalize("angle_delta", head[:, -14:])
    if output == "hybrid":  # the step, pulled a quarter of the way toward the absolute prediction
        ahead = 0.75 * ahead + 0.25 * norm.denormalize("angle", head[:, :14])
    lo, hi = norm.low["angle"], norm.high["angle"]  # the target stays inside the training range
    expected, last = [], q[0]  # the first tick starts from the measured angle
    for t in range(len(q)):  # a 1/horizon share of the way each tick, from the last target sent
        last = np.clip(last + (ahead[t] - last) / horizon, lo, hi)
        expected.append(last)
    runner = PolicyRunner(ck, RunnerConfig())  # warm-up asked for, but a stepping policy never holds
    outs = [runner.step(o) for o in obs[:-1]]
    assert np.allclose(np.stack([o.q_arm_next for o in outs]), np.stack(expected), atol=1e-4)
    if horizon > 1:  # the lead the arm's lag needs is kept: not what a step from the measured angle gives
        from_measured = np.clip(q + (ahead - q) / horizon, lo, hi)
        assert not np.allclose(np.stack(expected)[1:], from_measured[1:], atol=1e-3)
    runner.reset()  # a new episode starts from its own measured angle again
    assert np.allclose(runner.step(obs[0]).q_arm_next, expected[0], atol=1e-4)


def test_the_display_gets_the_learned_keypoints_not_the_masks_centres(setup):
    eps, _, norm, _ = setup
    cfg = replace(CFG, mask_centroid=True)
    runner = PolicyRunner(Checkpoint(cfg, norm, PolicyModel(cfg).state_dict()), RunnerConfig(warmup=False))
    obs = observations(eps[0])[0]
    out = runner.step(obs)
    assert out.keypoints_now.shape == out.keypoints_next.shape == (2, cfg.keypoints, 3)
    images = torch.from_numpy(prepare_images(cfg, obs.masked_depth[None], obs.masks[None], obs.rgb[None]))
    vec = [torch.from_numpy(np.clip(norm.normalize(n, np.asarray(v, np.float32)), 0, 1)[None])
           for n, v in (("angle", obs.q_arm), ("torque", obs.tau_arm), ("tactile", obs.tactile))]
    with torch.no_grad():
        enc = runner.model.step(StepInput(images, *vec), None, decode_images=False).enc_pts[0].numpy()
    assert enc.shape == (2, cfg.keypoints + 1, 3)  # the network has the centre as one more point ...
    assert np.allclose(out.keypoints_now, enc[:, :cfg.keypoints], atol=1e-5)  # ... the operator sees attention


@pytest.mark.parametrize("variant", ["full", "no_dam", "no_sknet", "no_hlstm", "no_sam_dam"])
def test_the_traced_step_is_the_eager_step_for_every_variant(setup, variant):
    eps, _, norm, _ = setup
    cfg = replace(CFG, variant=variant)
    torch.manual_seed(1)
    runner = PolicyRunner(Checkpoint(cfg, norm, PolicyModel(cfg).state_dict()), RunnerConfig(warmup=False))
    state = None
    for obs in observations(eps[0]):
        out = runner.step(obs)
        images = torch.from_numpy(prepare_images(cfg, obs.masked_depth[None], obs.masks[None], obs.rgb[None]))
        vec = [torch.from_numpy(np.clip(norm.normalize(n, np.asarray(v, np.float32)), 0, 1)[None])
               for n, v in (("angle", obs.q_arm), ("torque", obs.tau_arm), ("tactile", obs.tactile))]
        with torch.no_grad():
            eager = runner.model.step(StepInput(images, *vec), state, decode_images=False)
        state = eager.state
        q = norm.denormalize("angle", np.clip(eager.angle[0].numpy(), 0, 1))
        assert np.allclose(out.q_arm_next, q, atol=1e-5)
        assert np.allclose(out.keypoints_now, eager.enc_pts[0].numpy(), atol=1e-5)
