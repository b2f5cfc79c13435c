"""`dressing-console train` on real episode files, then the runner on the checkpoint it wrote."""

import numpy as np
import pytest
import torch

from console.cli import main
from console.data.episodes import EpisodeWriter
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.policy.checkpoint import load_checkpoint
from console.policy.data import masked_depth, synthetic_episodes
from console.policy.runner import PolicyObservation, PolicyRunner

torch.set_num_threads(1)


def write_demos(folder, count=3, steps=8, seed=2, prefix="demo", angle_offset=0.0):
    """Synthetic episodes as demo files; ``angle_offset`` (rad) moves every angle and command."""
    eps = synthetic_episodes(count, steps, 24, 32, seed=seed)
    for i, ep in enumerate(eps):
        meta = EpisodeMeta(kind="demo", joint_names=[f"j{j}" for j in range(14)], foot_length_cm=19.0,
                           foot_angle_deg=30.0 + 10 * i, source="expert", seed=i)
        q = ep["q"] + angle_offset
        with EpisodeWriter(folder / f"{prefix}_{i:02d}.h5", meta) as w:
            for t in range(steps):
                w.append(EpisodeFrame(t=0.05 * t, rgb=ep["rgb"][t], masks=ep["masks"][t], depth=ep["depth"][t],
                                      q=q[t], tau=ep["tau"][t], tactile=ep["tactile"][t],
                                      command=q[t], q_all=ep["q"][t], phase=0, mode="REPLAY"))
    return eps


def test_train_command_writes_a_checkpoint_the_runner_can_drive(tmp_path, capsys):
    eps = write_demos(tmp_path / "demos")
    (tmp_path / "demos" / "broken.h5").write_bytes(b"not hdf5")
    out = tmp_path / "models" / "p.pt"
    rc = main(["train", "--demos", str(tmp_path / "demos"), "--out", str(out), "--preset", "tiny",
               "--epochs", "2", "--variant", "no_hlstm"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "skipped 1" in err and "broken.h5" in err
    ck = load_checkpoint(out)
    assert ck.variant == "no_hlstm" and ck.data_summary["count"] == 3
    assert ck.data_summary["episodes"] == ["demo_00.h5", "demo_01.h5", "demo_02.h5"]
    assert {c["foot_angle_deg"] for c in ck.data_summary["conditions"]} == {30.0, 40.0, 50.0}
    assert len(ck.data_summary["held_out_episodes"]) == 1
    runner = PolicyRunner(ck)
    ep = eps[0]
    md = masked_depth(ep["masks"], ep["depth"])
    o = runner.step(PolicyObservation(md[0], ep["masks"][0], ep["rgb"][0], ep["q"][0], ep["tau"][0],
                                      ep["tactile"][0]))
    assert o.q_arm_next.shape == (14,) and np.isfinite(o.q_arm_next).all()
    # resume extends the finished run
    assert main(["train", "--demos", str(tmp_path / "demos"), "--out", str(out), "--preset", "tiny",
                 "--epochs", "3", "--variant", "no_hlstm", "--resume"]) == 0


@pytest.mark.parametrize("setup,message", [("missing", "does not exist"), ("empty", "no complete episodes")])
def test_train_command_bad_demos_folder_is_exit_2(tmp_path, capsys, setup, message):
    demos = tmp_path / "demos"
    if setup == "empty":
        demos.mkdir()
    rc = main(["train", "--demos", str(demos), "--out", str(tmp_path / "p.pt"), "--preset", "tiny"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and message in err and len(err.splitlines()) == 1


def test_train_from_a_checkpoint_keeps_its_weights_network_and_normaliser(tmp_path, capsys):
    """--init fine-tunes: the run starts from the given weights and keeps the normaliser they were trained
    under (fitted on other data, it would differ); with a zero learning rate nothing moves at all."""
    from dataclasses import replace

    from console.policy.data import load_demos
    from console.policy.train import PRESETS, train

    write_demos(tmp_path / "a")
    first = tmp_path / "first.pt"
    assert main(["train", "--demos", str(tmp_path / "a"), "--out", str(first), "--preset", "tiny",
                 "--epochs", "1", "--variant", "no_sknet"]) == 0
    init = load_checkpoint(first)
    other = tmp_path / "b"
    write_demos(other, seed=9, prefix="rollout", angle_offset=0.3)  # other data: its own fit would differ
    frozen = replace(PRESETS["tiny"][1], epochs=1, lr=0.0)
    res = train(init.config, load_demos(other, init.config), tmp_path / "frozen.pt", frozen, progress=False, init=init)
    ck = load_checkpoint(res.checkpoint)
    assert ck.normalizer.to_dict() == init.normalizer.to_dict() and ck.config == init.config
    assert all(torch.equal(ck.state_dict[k], v) for k, v in init.state_dict.items())
    assert ck.train_summary["init"] == str(first)
    # the command line: the network is the checkpoint's (no_sknet) whatever --variant says, and it learns
    tuned = tmp_path / "tuned.pt"
    assert main(["train", "--demos", str(other), "--out", str(tuned), "--preset", "tiny", "--epochs", "1",
                 "--init", str(first)]) == 0
    assert "starting from" in capsys.readouterr().err
    ck = load_checkpoint(tuned)
    assert ck.variant == "no_sknet" and ck.normalizer.to_dict() == init.normalizer.to_dict()
    assert any(not torch.equal(ck.state_dict[k], v) for k, v in init.state_dict.items())
    assert main(["train", "--demos", str(other), "--out", str(tmp_path / "x.pt"), "--preset", "tiny",
                 "--init", str(tmp_path / "missing.pt")]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "x.pt").exists()


def test_train_sets_the_attention_temperature_and_detaches_the_keypoint_target(tmp_path, capsys):
    write_demos(tmp_path / "demos")
    out = tmp_path / "soft.pt"
    assert main(["train", "--demos", str(tmp_path / "demos"), "--out", str(out), "--preset", "tiny", "--epochs", "1",
                 "--temperature", "0.001", "--detach-keypoint-target"]) == 0
    ck = load_checkpoint(out)
    assert ck.config.temperature == 0.001 and ck.train_summary["train_config"]["keypoint_target_detached"] is True
    assert main(["train", "--demos", str(tmp_path / "demos"), "--out", str(tmp_path / "x.pt"), "--preset", "tiny",
                 "--temperature", "0"]) == 2
    assert "--temperature: temperature must be above 0, got 0" in capsys.readouterr().err
    assert main(["train", "--demos", str(tmp_path / "demos"), "--out", str(tmp_path / "y.pt"), "--preset", "tiny",
                 "--temperature", "0.01", "--init", str(out)]) == 2
    assert "--init" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists() and not (tmp_path / "y.pt").exists()


def test_train_sets_the_output_the_horizon_the_mask_centroid_the_clock_and_the_angle_mix(tmp_path, capsys):
    write_demos(tmp_path / "demos")
    demos, out = str(tmp_path / "demos"), tmp_path / "mixed.pt"
    assert main(["train", "--demos", demos, "--out", str(out), "--preset", "tiny", "--epochs", "1",
                 "--angle-output", "reference", "--angle-horizon", "5", "--mask-centroid", "--clock-ticks", "210", "--angle-mix", "0.5", "--angle-mix-partner", "other_angle",
                 "--lr-final", "1e-5", "--input-noise", "0.02", "--episodes-per-epoch", "2"]) == 0
    ck = load_checkpoint(out)
    assert ck.config.angle_horizon == 5 and ck.config.mask_centroid is True and ck.config.clock_ticks == 210
    assert ck.config.angle_output == "reference" and ck.normalizer.reference.shape == (ck.data_summary["steps"], 14)
    assert ck.train_summary["train_config"]["angle_mix"] == 0.5
    assert ck.train_summary["train_config"]["angle_mix_partner"] == "other_angle"
    assert ck.train_summary["train_config"]["lr_final"] == 1e-5
    assert ck.train_summary["train_config"]["vector_noise"] == 0.02
    assert ck.train_summary["train_config"]["episodes_per_epoch"] == 2
    from console.cli import build_parser  # the parser offers every mode the trainer has
    from console.policy.train import MIX_PARTNERS

    for mode in MIX_PARTNERS:
        assert build_parser().parse_args(["train", "--demos", demos, "--out", "o.pt", "--angle-mix-partner", mode]
                                         ).angle_mix_partner == mode
    refused = [(["--angle-mix", "1.5"], "--angle-mix: angle_mix must be between 0 and 1, got 1.5"),
               (["--angle-mix-partner", "other_angle"], "--angle-mix-partner needs --angle-mix F"),
               (["--lr-final", "0.01"], "--lr-final: lr_final must be above 0 and at most lr 0.001, got 0.01"),
               (["--input-noise", "-0.1"], "--input-noise: vector_noise must be between 0 and 1 (normalised units), got -0.1"),
               (["--episodes-per-epoch", "-1"], "--episodes-per-epoch: episodes_per_epoch must be 0 (all) or more, got -1"),
               (["--angle-horizon", "0"], "--angle-horizon: angle_horizon must be at least 1 tick, got 0"),
               (["--clock-ticks", "-5"], "--clock-ticks: clock_ticks must be 0 (no clock) or more ticks, got -5"),
               (["--mask-centroid", "--variant", "no_sam_dam"], "--mask-centroid: mask_centroid needs masks"),
               (["--mask-centroid", "--init", str(out)], "--mask-centroid belong(s) to the network"),
               (["--angle-output", "reference", "--init", str(out)], "--angle-output belong(s) to the network")]
    for i, (flags, message) in enumerate(refused):
        assert main(["train", "--demos", demos, "--out", str(tmp_path / f"x{i}.pt"), "--preset", "tiny", *flags]) == 2
        assert message in capsys.readouterr().err
        assert not (tmp_path / f"x{i}.pt").exists()


def test_train_average_writes_the_mean_of_fine_tunes_and_refuses_what_cannot_be_averaged(tmp_path, capsys):
    """--average: every weight of the written checkpoint is the mean of the members' (the runner drives it);
    checkpoints with their own normalisers (trained apart, not with --init) and training flags are refused,
    in one line, and nothing is written."""
    ep = write_demos(tmp_path / "a")[0]
    base, tuned = tmp_path / "base.pt", tmp_path / "tuned.pt"
    assert main(["train", "--demos", str(tmp_path / "a"), "--out", str(base), "--preset", "tiny", "--epochs", "1"]) == 0
    assert main(["train", "--demos", str(tmp_path / "a"), "--out", str(tuned), "--preset", "tiny", "--epochs", "1",
                 "--init", str(base), "--seed", "3"]) == 0
    soup = tmp_path / "soup.pt"
    assert main(["train", "--average", f"{base},{tuned}", "--out", str(soup)]) == 0
    a, b, s = load_checkpoint(base), load_checkpoint(tuned), load_checkpoint(soup)
    moved = [k for k in a.state_dict if not torch.equal(a.state_dict[k], b.state_dict[k])]
    assert moved  # the fine-tune changed weights, so the mean is neither member
    for k in a.state_dict:
        assert torch.allclose(s.state_dict[k], (a.state_dict[k] + b.state_dict[k]) / 2, atol=1e-6)
    assert s.normalizer.to_dict() == a.normalizer.to_dict() and s.config == a.config
    assert [m["path"] for m in s.train_summary["averaged_from"]] == [str(base), str(tuned)]
    o = PolicyRunner(s).step(PolicyObservation(masked_depth(ep["masks"], ep["depth"])[0], ep["masks"][0], ep["rgb"][0],
                                               ep["q"][0], ep["tau"][0], ep["tactile"][0]))
    assert np.isfinite(o.q_arm_next).all()

    apart = tmp_path / "apart.pt"  # its own normaliser, fitted on other demos
    write_demos(tmp_path / "b", seed=9, angle_offset=0.3)
    assert main(["train", "--demos", str(tmp_path / "b"), "--out", str(apart), "--preset", "tiny", "--epochs", "1"]) == 0
    other = tmp_path / "other.pt"  # the same demos and normaliser, another network
    assert main(["train", "--demos", str(tmp_path / "a"), "--out", str(other), "--preset", "tiny", "--epochs", "1",
                 "--variant", "no_sknet"]) == 0
    capsys.readouterr()
    refused = tmp_path / "refused.pt"
    for argv, message in [(["--average", f"{base},{apart}"], "normalisers differ"),
                          (["--average", f"{base},{other}"], "networks differ"),
                          (["--average", str(base)], "at least 2 checkpoints"),
                          (["--average", f"{base},{tuned}", "--demos", str(tmp_path / "a"), "--resume"], "drop --demos, --resume"),
                          (["--average", f"{base},{tmp_path / 'nope.pt'}"], "does not exist"),
                          ([], "train needs --demos")]:
        rc = main(["train", *argv, "--out", str(refused)])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and message in err and len(err.splitlines()) == 1, (argv, err)
        assert not refused.exists()
