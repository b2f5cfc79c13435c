"""``dressing-console demos`` writes complete expert episode files."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from console.cli import main
from console.demos import write_demos
from console.errors import UserError
from console.perception.builtin import BuiltinSegmenter
from console.perception.evaluation import iou
from console.robot.state import Phase


def test_demos_cli_writes_episodes(tmp_path, capsys):
    out = tmp_path / "demos"
    assert main(["demos", "--count", "2", "--out", str(out), "--image-size", "64", "--ticks", "40",
                 "--masks", "oracle"]) == 0
    files = sorted(out.glob("*.h5"))
    assert len(files) == 2 and "demo 2/2" in capsys.readouterr().out
    with h5py.File(files[1]) as f:
        g = f["frames"]
        assert g["rgb"].shape == (40, 48, 64, 3) and g["masks"].shape == (40, 2, 48, 64)
        assert g["q"].shape == (40, 14) and g["tactile"].shape == (40, 2)
        depth = g["depth"][:]
        assert depth.min() >= 0.0 and depth.max() <= 1.0 and depth.max() > 0.9
        assert g["masks"][:, 1].any() and g["masks"][:, 0].any()  # foot and sock both visible
        assert set(np.unique(g["phase"][:])) == {int(Phase.APPROACH)}  # 40 ticks: still approaching
        assert np.allclose(np.diff(g["t"][:]), 0.05)


def test_demos_cli_rejects_bad_size(tmp_path, capsys):
    assert main(["demos", "--count", "1", "--out", str(tmp_path / "d"), "--image-size", "20"]) == 2
    assert "width" in capsys.readouterr().err


def test_builtin_masks_come_from_the_segmenter_clicked_when_each_object_is_in_view(tmp_path):
    builtin = write_demos(tmp_path / "b", 1, image_width=64, ticks=24, masks="builtin", progress=None)[0]
    oracle = write_demos(tmp_path / "o", 1, image_width=64, ticks=24, masks="oracle", progress=None)[0]
    with h5py.File(builtin) as fb, h5py.File(oracle) as fo:
        meta, meta_o = json.loads(fb.attrs["meta"]), json.loads(fo.attrs["meta"])
        mb, mo = fb["frames/masks"][:], fo["frames/masks"][:]
        assert np.array_equal(fb["frames/q"][:], fo["frames/q"][:])  # the expert does not read the masks
        assert np.array_equal(fb["frames/depth"][:], fo["frames/depth"][:])
    assert meta["mask_source"] == "builtin" and meta_o["mask_source"] == "oracle"
    assert set(meta["prompts"]) == {"sock", "foot"} and meta_o["prompts"] == {}
    assert not np.array_equal(mb, mo)  # segmenter edges, not the renderer's
    foot = [iou(mb[t, 1], mo[t, 1]) for t in range(len(mb))]
    assert min(foot) > 0.6  # the foot is clicked on the first frame and tracked
    # the sock enters the view after a few ticks: no mask until then, then it is clicked and tracked
    first_sock = int(np.argmax(mo[:, 0].reshape(len(mo), -1).any(1)))
    assert first_sock > 0 and not mb[:first_sock, 0].any()
    assert mb[-1, 0].any() and iou(mb[-1, 0], mo[-1, 0]) > 0.5


class FailingBuiltin(BuiltinSegmenter):
    """The real segmenter, failing on its ``fail_at``-th tracking call over all instances."""

    calls = 0
    fail_at = 30

    def track(self, frame_rgb, truth=None):
        type(self).calls += 1
        if type(self).calls == self.fail_at:
            raise RuntimeError("backend crashed\nsecond line of a traceback")
        return super().track(frame_rgb, truth)


def test_a_segmenter_failure_mid_demo_writes_nothing_of_that_demo(tmp_path):
    out = tmp_path / "demos"
    FailingBuiltin.calls = 0  # 20 ticks per demo: the first demo passes, the second fails mid-way
    with pytest.raises(UserError) as err:
        write_demos(out, 2, image_width=64, ticks=20, masks="builtin", progress=None,
                    segmenter_factory=FailingBuiltin)
    msg = str(err.value)
    assert "demo 2/2" in msg and "not written" in msg and "backend crashed" in msg and "\n" not in msg
    assert sorted(p.name for p in out.iterdir()) == ["demo_000_angle30_seed0.h5"]


class BlindBuiltin(BuiltinSegmenter):
    """The real segmenter, except that its clicked masks never cover anything."""

    def set_prompts(self, frame_rgb, prompts, truth=None):
        out = super().set_prompts(frame_rgb, prompts, truth)
        out.masks[:] = False
        return out


def test_a_demo_whose_clicks_never_give_a_mask_worth_keeping_is_not_written(tmp_path):
    with pytest.raises(UserError) as err:
        write_demos(tmp_path / "demos", 1, image_width=64, ticks=12, masks="builtin", progress=None,
                    segmenter_factory=BlindBuiltin)
    msg = str(err.value)
    assert "never came into clear view with a mask worth keeping (IoU >= 0.7" in msg and "\n" not in msg
    assert list((tmp_path / "demos").iterdir()) == []


def test_demos_cli_rejects_unknown_masks(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demos", "--count", "1", "--out", str(tmp_path / "d"), "--masks", "sam3"])
    assert exc.value.code == 2 and "--masks" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_perturbed_demos_execute_noisy_commands_but_record_the_experts_own(tmp_path, capsys):
    """DART: the arm is driven a little off the expert's path; the label is still the expert's command."""
    def frames(folder, *extra):
        assert main(["demos", "--count", "1", "--out", str(folder), "--image-size", "64", "--ticks", "60",
                     "--masks", "oracle", *extra]) == 0
        with h5py.File(next(folder.glob("*.h5"))) as f:
            return f["frames"]["q"][:], f["frames"]["command"][:], json.loads(f.attrs["meta"])

    q0, c0, _ = frames(tmp_path / "clean")
    q1, c1, meta = frames(tmp_path / "dart", "--perturb", "0.01")
    stiff = list(range(6)) + list(range(7, 13))  # joint 7 of each arm is compliant and lags anyway
    off_clean = np.abs(q0[1:, stiff] - c0[:-1, stiff]).max()
    off = q1[1:, stiff] - c1[:-1, stiff]  # where the arm went minus what the expert asked for
    assert off_clean < 1e-3 and 0.005 < off.std() < 0.02
    assert np.abs(c1 - c0).max() > 1e-3  # the expert answered the perturbed arm
    assert "0.01 rad joint noise" in meta["notes"]
    assert main(["demos", "--count", "1", "--out", str(tmp_path / "bad"), "--perturb", "0.5"]) == 2
    assert "--perturb" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_demos_opened_to_the_socks_width_stretch_it_further_on_the_19_cm_foot(tmp_path, capsys):
    """The opening shows in the thumbs' tactile force: the sock's hoop tension grows with its stretch."""
    def stretch_force(folder, *extra):
        assert main(["demos", "--count", "1", "--out", str(folder), "--image-size", "64", "--ticks", "80",
                     "--masks", "oracle", *extra]) == 0
        with h5py.File(next(folder.glob("*.h5"))) as f:
            return float(f["frames"]["tactile"][70:].max()), json.loads(f.attrs["meta"])

    foot, meta_foot = stretch_force(tmp_path / "foot")
    sock, meta_sock = stretch_force(tmp_path / "sock", "--opening", "sock")
    assert sock > foot + 5.0, (foot, sock)  # 2 cm wider: about 9 N more on each thumb
    assert "opening the sock to the sock's width" in meta_sock["notes"]
    assert "opening" not in meta_foot["notes"]
    from console.sim.expert import OPENINGS

    assert_choice_refused_and_offered(tmp_path, capsys, "opening", "wide", OPENINGS)


def assert_choice_refused_and_offered(tmp_path, capsys, option, bad, values):
    """A bad ``--option`` value is refused with one line by the parser and by ``write_demos``, writing no
    folder, and the parser offers every value the sim has (the CLI lists its choices itself)."""
    from console.cli import build_parser

    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["demos", "--count", "1", "--out", str(tmp_path / "bad"), f"--{option}", bad])
    assert f"--{option}" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    with pytest.raises(UserError, match=f"--{option} must be one of {', '.join(values)}, got '{bad}'"):
        write_demos(tmp_path / "bad", 1, **{option: bad})
    assert not (tmp_path / "bad").exists()
    for value in values:
        assert getattr(build_parser().parse_args(["demos", "--out", "d", f"--{option}", value]), option) == value


def test_demos_of_a_foot_put_down_spread_show_its_toes_nearer_the_robot(tmp_path, capsys):
    """The notes say where each heel was put; the foot's mask moves toward the robot with it."""
    from console.sim.variation import SPREAD_HEEL_OFFSET_X_M

    def first_frame(folder, *extra):
        assert main(["demos", "--count", "3", "--seed", "2", "--out", str(folder), "--image-size", "64",
                     "--ticks", "1", "--masks", "oracle", *extra]) == 0
        out = []
        for path in sorted(folder.glob("*.h5")):
            with h5py.File(path) as f:
                out.append((f["frames"]["masks"][0, 1], json.loads(f.attrs["meta"])["notes"]))
        return out

    mark, spread = first_frame(tmp_path / "mark"), first_frame(tmp_path / "spread", "--placement", "spread")
    heels = []
    for (_, notes_mark), (_, notes_spread) in zip(mark, spread, strict=True):
        assert "put down" not in notes_mark
        heel_cm = float(notes_spread.split("(heel ")[1].split(" cm")[0])
        assert 100 * SPREAD_HEEL_OFFSET_X_M[0] - 0.05 <= heel_cm <= 100 * SPREAD_HEEL_OFFSET_X_M[1] + 0.05
        heels.append(heel_cm)
    # seed 2 puts the heel 5.5 cm nearer the robot: at every angle the toes reach further down the image, as a
    # longer foot's do
    assert heels == [-5.5] * 3
    for (mask_mark, _), (mask_spread, _) in zip(mark, spread, strict=True):
        lowest = [int(np.nonzero(m.any(axis=1))[0].max()) for m in (mask_mark, mask_spread)]
        assert lowest[1] > lowest[0], lowest
    from console.sim.variation import PLACEMENTS

    assert_choice_refused_and_offered(tmp_path, capsys, "placement", "far", PLACEMENTS)


def test_labelled_rollouts_execute_the_policy_blend_and_record_the_experts_command(tmp_path, capsys, robot_model):
    """DAgger: a policy drives the arms (blended with the expert), the label is the expert's command.
    Through the gather (its first 25 ticks, a joint-space blend) the expert reads neither the arm nor the
    foot, so its labels are a plain demo's commands (limited to what the arm can reach in a tick) while
    the arm goes where the blend sends it; later they answer the state the blend made. At expert weight
    1 it is the plain demo."""
    from console.sim.expert import GATHER_TICKS
    from tests.integration.test_policy_cli import write_demos as write_synthetic

    write_synthetic(tmp_path / "synthetic")  # any 14-joint data: the checkpoint only has to run
    ckpt = tmp_path / "tiny.pt"
    assert main(["train", "--demos", str(tmp_path / "synthetic"), "--out", str(ckpt), "--preset", "tiny",
                 "--epochs", "1"]) == 0

    def frames(folder, *extra):
        assert main(["demos", "--count", "1", "--out", str(folder), "--image-size", "64", "--ticks", "40",
                     "--masks", "oracle", *extra]) == 0
        path = next(folder.glob("*.h5"))
        with h5py.File(path) as f:
            return path.name, f["frames"]["q"][:], f["frames"]["command"][:], json.loads(f.attrs["meta"])

    _, q0, c0, _ = frames(tmp_path / "plain")
    name, q1, c1, meta = frames(tmp_path / "rollout", "--policy", str(ckpt), "--expert-weight", "0.5")
    assert name.startswith("rollout_") and meta["source"] == "expert-labelled policy"
    assert "tiny.pt blended with the expert at weight 0.5" in meta["notes"]
    gather = int(GATHER_TICKS * 0.9)  # the expert's timing noise is at most 10 %
    reach = robot_model.velocity_limit[robot_model.arm_indices] * 0.05
    # the labels: the expert's own commands, limited to a tick's reach from where the arm is
    assert np.allclose(c1[:gather], q1[:gather] + np.clip(c0[:gather] - q1[:gather], -reach, reach), atol=1e-5)
    assert np.abs(q1[1:gather] - q0[1:gather]).max() > 0.05  # the arm went where the blend sent it
    _, q2, c2, _ = frames(tmp_path / "expert_only", "--policy", str(ckpt), "--expert-weight", "1")
    assert np.array_equal(q2, q0) and np.abs(c2 - c0).max() < 1e-3  # the expert rarely asks for more than a tick
    capsys.readouterr()
    assert main(["demos", "--count", "1", "--out", str(tmp_path / "bad"), "--policy", str(ckpt),
                 "--expert-weight", "1.5"]) == 2
    assert "--expert-weight" in capsys.readouterr().err and not (tmp_path / "bad").exists()
