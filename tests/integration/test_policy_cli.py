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


def write_demos(folder, count=3, steps=8):
    eps = synthetic_episodes(count, steps, 24, 32, seed=2)
    for i, ep in enumerate(eps):
        meta = EpisodeMeta(kind="demo", joint_names=[f"j{j}" for j in range(14)], foot_length_cm=19.0,
                           foot_angle_deg=30.0 + 10 * i, source="expert", seed=i)
        with EpisodeWriter(folder / f"demo_{i:02d}.h5", meta) as w:
            for t in range(steps):
                w.append(EpisodeFrame(t=0.05 * t, rgb=ep["rgb"][t], masks=ep["masks"][t], depth=ep["depth"][t],
                                      q=ep["q"][t], tau=ep["tau"][t], tactile=ep["tactile"][t],
                                      command=ep["q"][t], q_all=ep["q"][t], phase=0, mode="REPLAY"))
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
