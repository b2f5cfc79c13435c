"""`import-bag` round trip: bags written with rosbags' own writers (ROS 1, rosbag2 sqlite3 and MCAP) from
a simulated take, imported, segmented from a prompts file with the builtin segmenter, trained on (tiny
preset, one epoch) and exported to LeRobot; every stream checked against what was written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from console.cli import main
from console.data.episodes import list_episodes, open_episode
from console.perception.builtin import BuiltinSegmenter
from console.perception.depth import relative_inverse_depth
from console.perception.evaluation import auto_prompt, iou
from console.perception.imported import load_prompt_file, recording_backends, segment_episode
from console.robot.model import CANONICAL_JOINTS
from console.robot.state import ARM_JOINTS, ObjectId
from tests.fixtures.bags import (
    COMMAND_START_S,
    DEPTH,
    JOINTS,
    MARKER,
    MS,
    T0,
    TACTILE,
    TACTILE_GAIN,
    TACTILE_INDEX,
    TACTILE_ZERO,
    Take,
    command_value,
    first_frame_clicks,
    joint_value,
    jpeg,
    simulated_take,
    tactile_raw,
    write_bag,
    write_profile,
)

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def take(robot_model) -> Take:
    return simulated_take(robot_model)


@pytest.fixture(scope="module")
def profile_file(tmp_path_factory) -> Path:
    return write_profile(tmp_path_factory.mktemp("profile") / "lab.toml")


# -- the round trip ----------------------------------------------------------------------------------
def latest(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the latest sample at or before each time (the resampling rule)."""
    return np.searchsorted(times, at, side="right") - 1


def test_import_segment_train_export(take, profile_file, tmp_path, capsys):
    bags = [write_bag(tmp_path / "take_ros1.bag", take, "ros1"), write_bag(tmp_path / "take_db3", take, "sqlite3"),
            write_bag(tmp_path / "take_mcap", take, "mcap")]
    clicks = first_frame_clicks(take)
    prompts = tmp_path / "prompts.toml"
    prompts.write_text("".join(f"[{b.stem}]\nsock = {clicks['sock']}\nfoot = {clicks['foot']}\n" for b in bags))
    demos = tmp_path / "sessions" / "demos"
    rc = main(["import-bag", *map(str, bags), "--profile", str(profile_file), "--out", str(demos),
               "--prompts", str(prompts)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert out.count("segmented") == 3 and "tactile 1 (longest 0.52 s)" in out, out

    start = take.cam_t[0]
    end = min(take.js_t[-1], take.cam_t[-1])
    ticks = start + np.arange((end - start) // (50 * MS) + 1) * 50 * MS
    assert abs(len(ticks) - (end - start) / 1e9 * 20) <= 1
    js, cam = latest(take.js_t, ticks), latest(take.cam_t, ticks)
    tac, cmd = latest(take.tactile_t, ticks), latest(take.command_t, ticks)
    arm = [CANONICAL_JOINTS.index(j) for j in ARM_JOINTS]
    sample_s = (take.js_t[js] - T0) / 1e9
    q_expected = np.stack([joint_value(j, sample_s) for j in arm], 1)
    paths = sorted(list_episodes(demos).complete)
    assert [p.name for p in paths] == ["take_db3.h5", "take_mcap.h5", "take_ros1.h5"]
    for path in paths:
        with open_episode(path) as ep:
            meta = ep.meta
            assert meta.segmented and meta.source == "rosbag" and ep.num_frames == len(ticks)
            assert meta.imported["format"] == ("ros1" if "ros1" in path.name else "rosbag2")
            assert meta.imported["gaps"]["tactile"]["count"] == 1
            assert meta.imported["gaps"]["joint_states"]["count"] == 0 == meta.imported["gaps"]["camera"]["count"]
            assert meta.imported["segmentation"]["segmenter"] == "builtin"
            assert meta.joint_names == list(CANONICAL_JOINTS)  # the bag's extra joint is not ours: dropped
            np.testing.assert_allclose(ep.array("t"), ticks / 1e9)
            np.testing.assert_allclose(ep.array("q"), q_expected, atol=1e-6)
            np.testing.assert_allclose(ep.array("tau"), q_expected * 10.0, atol=1e-5)
            np.testing.assert_allclose(ep.array("q_all"), np.stack(
                [joint_value(j, sample_s) for j in range(len(CANONICAL_JOINTS))], 1), atol=1e-6)
            raw = np.stack([tactile_raw((take.tactile_t[i] - T0) / 1e9) for i in tac])
            force = (raw[:, list(TACTILE_INDEX)] - TACTILE_ZERO) * TACTILE_GAIN
            np.testing.assert_allclose(ep.array("tactile"), force, atol=1e-5)
            command = ep.array("command")
            before = cmd < 0
            assert before.sum() == np.count_nonzero(ticks < T0 + COMMAND_START_S * 1e9) == 10  # held: measured
            np.testing.assert_allclose(command[before], q_expected[before], atol=1e-6)
            cmd_s = (take.command_t[cmd[~before]] - T0) / 1e9
            np.testing.assert_allclose(command[~before], np.stack([command_value(j, cmd_s) for j in arm], 1), atol=1e-6)
            rgb = ep.array("rgb")
            source = np.stack([take.rgb[i] for i in cam])
            decoded = np.stack([cv2.imdecode(jpeg(take.rgb[i]), cv2.IMREAD_COLOR)[..., ::-1] for i in cam])
            np.testing.assert_array_equal(rgb, decoded)  # the JPEG in the bag, as RGB, in the right frame
            assert np.abs(rgb.astype(np.int16) - source).mean() < 5.0  # the source, within JPEG's error
            np.testing.assert_allclose(ep.array("depth")[5], relative_inverse_depth(take.depth_mm[cam[5]] * 1e-3),
                                       atol=1e-6)
            masks = ep.array("masks")
            truth = np.stack([np.stack([take.ids[i] == ObjectId.SOCK, take.ids[i] == ObjectId.FOOT]) for i in cam])
            assert masks.any(axis=(2, 3)).all()  # both objects found on every frame
            mean_iou = np.mean([[iou(masks[t, k], truth[t, k]) for k in range(2)] for t in range(len(masks))], 0)
            assert (mean_iou > 0.7).all(), mean_iou
            assert set(meta.prompts) == {"sock", "foot"}

    model = tmp_path / "sessions" / "models" / "bags.pt"
    assert main(["train", "--demos", str(demos), "--out", str(model), "--preset", "tiny", "--epochs", "1"]) == 0
    assert model.is_file()

    export = tmp_path / "lerobot"
    assert main(["export", "lerobot", "--data", str(tmp_path / "sessions"), "--out", str(export)]) == 0
    info = json.loads((export / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 3 and info["total_frames"] == 3 * len(ticks)
    data = pq.read_table(export / "data" / "chunk-000" / "file-000.parquet")
    state = np.stack(data.column("observation.state").to_numpy(zero_copy_only=False))
    np.testing.assert_allclose(state[: len(ticks), :14], q_expected, atol=1e-6)
    png = data.column("observation.images.head")[0].as_py()["bytes"]
    first = cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    with open_episode(paths[0]) as ep:
        np.testing.assert_array_equal(first, ep.array("rgb", 0, 1)[0])


@pytest.mark.parametrize("encoding", ["bgr8", "rgb8"])
def test_a_raw_camera_and_joint_states_split_over_two_messages(take, tmp_path, capsys, encoding):
    bag = write_bag(tmp_path / "raw", take, "sqlite3", raw_camera=encoding, split_joints=True)
    demos = tmp_path / "demos"
    assert main(["import-bag", str(bag), "--profile", str(write_profile(tmp_path / "raw.toml", raw_camera=True)),
                 "--out", str(demos)]) == 0
    with open_episode(demos / "raw.h5") as ep:
        start, end = take.cam_t[0], min(take.js_t[-1] + 1000, take.cam_t[-1])
        ticks = start + np.arange((end - start) // (50 * MS) + 1) * 50 * MS
        np.testing.assert_allclose(ep.array("t"), ticks / 1e9, rtol=0, atol=1e-6)
        cam = latest(take.cam_t, ticks)
        np.testing.assert_array_equal(ep.array("rgb"), np.stack([take.rgb[i] for i in cam]))  # lossless
        left = latest(take.js_t, ticks)  # the left arm's messages come first, the rest 1 us later
        rest = latest(take.js_t + 1000, ticks)
        q = ep.array("q")
        for k, joint in enumerate(ARM_JOINTS):
            at = (take.js_t[left if joint.startswith("left_arm/") else rest] - T0) / 1e9
            np.testing.assert_allclose(q[:, k], joint_value(CANONICAL_JOINTS.index(joint), at), atol=1e-6)
    capsys.readouterr()


def test_an_unsegmented_import_is_refused_by_train_in_one_line(take, tmp_path, capsys):
    """The shipped torobo profile (no depth topic) on a bag without depth: imported, unsegmented, and
    segmenting it without a depth backend is refused before anything is written."""
    bag = write_bag(tmp_path / "plain", take, "mcap", skip=(DEPTH,)) / "plain.mcap"  # the MCAP file alone
    assert bag.is_file()
    demos = tmp_path / "demos"
    assert main(["import-bag", str(bag), "--profile", "torobo", "--out", str(demos)]) == 0
    captured = capsys.readouterr()
    assert "unsegmented" in captured.err and "plain.h5" in captured.out
    with open_episode(demos / "plain.h5") as ep:
        assert not ep.meta.segmented and not ep.array("masks").any() and not ep.array("depth").any()
        assert ep.meta.imported["camera_depth"] is False and ep.meta.imported["missing"] == []
    rc = main(["train", "--demos", str(demos), "--out", str(tmp_path / "p.pt"), "--preset", "tiny"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "plain.h5 is unsegmented" in err and "Segment a recording" in err and "--prompts" in err

    prompts = tmp_path / "p.json"
    prompts.write_text(json.dumps(first_frame_clicks(take)))
    rc = main(["import-bag", str(bag), "--profile", "torobo", "--out", str(tmp_path / "again"), "--prompts",
               str(prompts)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "--depth dam" in err, err
    assert not (tmp_path / "again").exists()


@pytest.mark.parametrize("kind,marks", [
    ("ros1", ((0.5, "start"), (1.3, "stop"), (1.8, "start"), (2.6, "stop"))),
    ("mcap", ((0.0, False), (0.5, True), (0.9, True), (1.3, False), (1.8, True))),  # the last take runs to the end
])
def test_marked_takes_become_one_episode_each(take, profile_file, tmp_path, capsys, kind, marks):
    bag = write_bag(tmp_path / ("session.bag" if kind == "ros1" else "session"), take, kind, marks=marks)
    demos = tmp_path / "demos"
    assert main(["import-bag", str(bag), "--profile", str(profile_file), "--out", str(demos),
                 "--marker", MARKER]) == 0
    assert capsys.readouterr().out.count("import-bag ") == 2
    end = min(take.js_t[-1], take.cam_t[-1])
    spans = [(T0 + int(0.5e9), T0 + int(1.3e9)), (T0 + int(1.8e9), T0 + int(2.6e9) if kind == "ros1" else end)]
    arm = [CANONICAL_JOINTS.index(j) for j in ARM_JOINTS]
    for k, (a, b) in enumerate(spans, 1):
        with open_episode(demos / f"session_{k:02d}.h5") as ep:
            ticks = a + np.arange((b - a) // (50 * MS) + 1) * 50 * MS
            assert ep.num_frames == len(ticks)
            np.testing.assert_allclose(ep.array("t"), ticks / 1e9, rtol=0, atol=1e-6)
            at = (take.js_t[latest(take.js_t, ticks)] - T0) / 1e9
            np.testing.assert_allclose(ep.array("q"), np.stack([joint_value(j, at) for j in arm], 1), atol=1e-6)
            np.testing.assert_array_equal(ep.array("rgb")[0], cv2.imdecode(
                jpeg(take.rgb[latest(take.cam_t, ticks[:1])[0]]), cv2.IMREAD_COLOR)[..., ::-1])
            info = ep.meta.imported["take"]
            assert info["index"] == k and info["marker"] == MARKER and not ep.meta.segmented
    assert sorted(p.name for p in demos.iterdir()) == ["session_01.h5", "session_02.h5"]


def test_a_bad_marker_topic(take, good_bag, tmp_path, capsys):
    rc, err, files = run_import(tmp_path, capsys, [good_bag], extra=["--marker", MARKER])
    assert rc == 2 and f"has no marker topic {MARKER}" in err and files == []
    bag = write_bag(tmp_path / "odd.bag", take, "ros1", marks=((0.5, "go"),))
    rc, err, files = run_import(tmp_path, capsys, [bag], extra=["--marker", MARKER])
    assert rc == 2 and len(err.splitlines()) == 1 and "says 'go'; expected start or stop" in err and files == []
    bag = write_bag(tmp_path / "late.bag", take, "ros1", marks=((5.0, "start"),))
    rc, err, files = run_import(tmp_path, capsys, [bag], extra=["--marker", MARKER])
    assert rc == 2 and "marks no take" in err and files == []
    rc, err, files = run_import(tmp_path, capsys, [good_bag], extra=["--marker", JOINTS])
    assert rc == 2 and "expected std_msgs/Bool" in err and files == []


def test_segmenting_with_depth_anything_replaces_the_missing_camera_depth(take, tmp_path, capsys):
    """A bag without a depth camera, segmented with the dam backend (a tiny random-weight model: the
    production loading and preprocessing, offline): every frame gets its own normalised depth."""
    from console.perception.depth import make_depth
    from console.perception.tiny import save_tiny_dam

    bag = write_bag(tmp_path / "short.bag", take, "ros1", skip=(DEPTH,), marks=((0.5, "start"), (1.0, "stop")))
    demos = tmp_path / "demos"
    assert main(["import-bag", str(bag), "--profile", "torobo", "--out", str(demos), "--marker", MARKER]) == 0
    episode = demos / "short_01.h5"
    with open_episode(episode) as ep:
        first, n = ep.frame(0).rgb, ep.num_frames
    ids = take.ids[latest(take.cam_t, np.array([T0 + int(0.5e9)]))[0]]
    prompts, _ = auto_prompt(BuiltinSegmenter(), first, np.stack([ids == ObjectId.SOCK, ids == ObjectId.FOOT]))
    dam = make_depth("dam", model=str(save_tiny_dam(tmp_path / "dam")), input_size=126, device="cpu")
    seg = segment_episode(episode, prompts, BuiltinSegmenter(), dam)
    assert (seg.frames, seg.depth) == (n, "dam") and n == 11
    with open_episode(episode) as ep:
        depth = ep.array("depth")
        assert ep.meta.imported["segmentation"]["depth"] == "dam" and ep.array("masks").any(axis=(2, 3)).all()
        assert depth.min() >= 0.0 and np.allclose(depth.max(axis=(1, 2)), 1.0)  # per-frame normalised
        np.testing.assert_allclose(depth[3], dam.estimate(ep.frame(3).rgb), atol=1e-6)
    capsys.readouterr()


SEGMENT_UNTIL_KILLED = """
import sys, time
from pathlib import Path
from console.perception.imported import load_prompt_file, recording_backends, segment_episode
episode, prompts = Path(sys.argv[1]), load_prompt_file(sys.argv[2]).for_bag(Path(sys.argv[1]), (96, 128))
def progress(done, total):
    if done == 10:
        print("SEGMENTING", flush=True)
        time.sleep(60)
segment_episode(episode, prompts, *recording_backends("builtin"), progress=progress)
"""


def test_a_segmentation_killed_midway_leaves_the_unsegmented_episode(take, profile_file, tmp_path, capsys):
    """kill -9 while masks are written: the episode is still the intact unsegmented one; the next run
    clears the leftover and segments it."""
    bag = write_bag(tmp_path / "take.bag", take, "ros1")
    demos = tmp_path / "demos"
    assert main(["import-bag", str(bag), "--profile", str(profile_file), "--out", str(demos)]) == 0
    episode = demos / "take.h5"
    before = episode.read_bytes()
    prompts = tmp_path / "p.json"
    prompts.write_text(json.dumps(first_frame_clicks(take)))
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-c", SEGMENT_UNTIL_KILLED, str(episode), str(prompts)], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(root)})
    try:
        line = proc.stdout.readline()
        assert line.strip() == "SEGMENTING", f"said {line!r}; stderr: {proc.stderr.read()}"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert episode.read_bytes() == before
    assert [p.name for p in (demos / ".segmenting").iterdir()] == [".take.partial.h5"]
    assert [p.name for p in list_episodes(demos).complete] == ["take.h5"]
    with open_episode(episode) as ep:
        assert not ep.meta.segmented

    rc = main(["train", "--demos", str(demos), "--out", str(tmp_path / "p.pt"), "--preset", "tiny"])
    assert rc == 2
    seg = segment_episode(episode, load_prompt_file(prompts).for_bag(episode, (96, 128)),
                          *recording_backends("builtin"))
    assert seg.frames > 0 and min(seg.visible.values()) > 0.9 and not (demos / ".segmenting").exists()
    with open_episode(episode) as ep:
        assert ep.meta.segmented and ep.array("masks").any()
    capsys.readouterr()


# -- errors: one line, exit 2, nothing written -------------------------------------------------------
@pytest.fixture(scope="module")
def good_bag(take, tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags") / "good.bag", take, "ros1")


def run_import(tmp_path, capsys, bags, profile="torobo", extra=()):
    out = tmp_path / "out"
    rc = main(["import-bag", *map(str, bags), "--profile", str(profile), "--out", str(out), *extra])
    err = capsys.readouterr().err.strip()
    files = sorted(p.name for p in out.rglob("*")) if out.exists() else []
    return rc, err, files


def test_bad_inputs_are_one_line_exit_2_and_write_nothing(take, good_bag, tmp_path, capsys):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\nthis is not a bag")
    text = tmp_path / "notes.txt"
    text.write_text("x")
    no_joints = write_bag(tmp_path / "no_joints", take, "sqlite3", skip=(JOINTS,))
    wrong_type = write_bag(tmp_path / "wrong_type.bag", take, "ros1", types={TACTILE: "std_msgs/msg/Float32MultiArray"})
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good_bag.read_bytes()[: good_bag.stat().st_size // 2])
    cut_mcap = write_bag(tmp_path / "cut_mcap", take, "mcap") / "cut_mcap.mcap"
    cut_mcap.write_bytes(cut_mcap.read_bytes()[: cut_mcap.stat().st_size // 2])
    broken = write_bag(tmp_path / "broken.bag", take, "ros1", broken_image=20)
    cases = [
        ([tmp_path / "missing.bag"], "does not exist"),
        ([cut], "is not a readable ros1 bag"),
        ([cut_mcap.parent], "is not a readable rosbag2 bag"),
        ([text], "is not a bag"),
        ([junk], "not a readable ros1 bag"),
        ([good_bag, junk], "not a readable ros1 bag"),  # every bag is checked before the good one is written
        ([no_joints], f"has no joint_states topic {JOINTS}"),
        ([wrong_type], f"topic {TACTILE} has type std_msgs/Float32MultiArray, the robot profile"),
        ([good_bag, good_bag], "would both become good.h5"),
        ([broken], "broken.bag: a camera image does not decode"),  # found while writing: the partial goes
    ]
    for bags, message in cases:
        rc, err, files = run_import(tmp_path, capsys, bags)
        assert rc == 2 and len(err.splitlines()) == 1 and message in err, (bags, err)
        assert files == [], files


def test_bad_profile_and_prompts(good_bag, profile_file, tmp_path, capsys):
    rc, err, files = run_import(tmp_path, capsys, [good_bag], profile=tmp_path / "nope.toml")
    assert rc == 2 and "robot profile" in err and files == []
    bad = tmp_path / "bad.json"
    for clicks, message in [
        ({"sock": [[500, 10, 1]], "foot": [[10, 10, 1]]}, "outside the 128x96 camera image"),
        ({"sock": [[50, 10, 1]]}, "no prompt for 'foot'"),
        ({"other": {"sock": [[50, 10, 1]], "foot": [[10, 10, 1]]}}, "has no clicks for good.bag"),
        ({"sock": [[50, 10, 1]], "take_01": {}}, "mixes object keys"),
    ]:
        bad.write_text(json.dumps(clicks))
        rc, err, files = run_import(tmp_path, capsys, [good_bag], profile=profile_file, extra=["--prompts", str(bad)])
        assert rc == 2 and len(err.splitlines()) == 1 and message in err, err
        assert files == []
    bad.write_text("{not json")
    rc, err, files = run_import(tmp_path, capsys, [good_bag], profile=profile_file, extra=["--prompts", str(bad)])
    assert rc == 2 and "is not valid JSON" in err and files == []
