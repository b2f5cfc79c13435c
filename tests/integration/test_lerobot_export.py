"""LeRobot v3.0 export: read back with pyarrow and compared with the source episodes, field by field."""

from __future__ import annotations

import json
from argparse import Namespace

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from console.data import lerobot
from console.data.episodes import open_episode, partial_path
from console.data.lerobot import STATE_NAMES, export_lerobot, run_cli
from console.errors import UserError
from console.robot.state import ARM_JOINTS
from tests.fixtures.fs import readonly_folder
from tests.fixtures.synthetic import write_episode

LENGTHS = (12, 7, 9)


@pytest.fixture
def demos(tmp_path):
    return [
        write_episode(tmp_path / "data" / "demos" / f"demo_{i}.h5", n, seed=i) for i, n in enumerate(LENGTHS)
    ]


def source(paths):
    """Concatenated source arrays, as the exporter should have written them."""
    out = {k: [] for k in ("q", "tau", "tactile", "command", "t", "phase", "rgb")}
    for p in paths:
        with open_episode(p) as ep:
            for k in out:
                out[k].append(ep.array(k))
    return {k: np.concatenate(v) for k, v in out.items()}


def test_round_trip(demos, tmp_path):
    out = tmp_path / "lerobot"
    result = export_lerobot(demos, out, fps=20, progress=lambda _: None)
    total = sum(LENGTHS)
    assert (result.episodes, result.frames) == (3, total)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (3, total, 1)
    assert info["splits"] == {"train": "0:3"} and info["video_path"] is None
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    f = info["features"]
    assert f["observation.state"]["shape"] == [30] and f["observation.state"]["names"] == STATE_NAMES
    assert STATE_NAMES[:14] == list(ARM_JOINTS) and STATE_NAMES[-2:] == ["thumb_l", "thumb_r"]
    assert f["observation.images.head"] == {
        "dtype": "image",
        "shape": [24, 32, 3],
        "names": ["height", "width", "channels"],
    }
    assert f["action"]["shape"] == [14] and f["phase"] == {"dtype": "int64", "shape": [1], "names": None}
    # Only keys LeRobot's DatasetInfo knows (0.7.1 warns on others); ours live in a file of our own.
    assert set(info) == {
        "codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks", "chunks_size",
        "data_files_size_in_mb", "video_files_size_in_mb", "fps", "splits", "data_path", "video_path",
        "features",
    }
    ours = json.loads((out / lerobot.EXPORT_META_PATH).read_text())
    assert "PNG" in ours["image_storage"] and ours["exported_by"] == "dressing-console"
    assert ours["state_names"] == STATE_NAMES
    assert f["observation.timestamp_monotonic"] == {"dtype": "float32", "shape": [1], "names": None}

    tasks = pq.read_table(out / "meta" / "tasks.parquet")
    assert tasks.column("task").to_pylist() == [lerobot.TASK] and tasks.column("task_index").to_pylist() == [
        0
    ]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]

    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["length"] for e in eps] == list(LENGTHS)
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in eps] == [(0, 12), (12, 19), (19, 28)]
    assert all(e["tasks"] == [lerobot.TASK] and e["data/file_index"] == 0 for e in eps)
    assert [e["source_path"] for e in eps] == [str(p) for p in demos]

    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    assert data.num_rows == total
    assert data.schema.field("observation.state").type == pa.list_(pa.float32(), 30)
    hf = json.loads(data.schema.metadata[b"huggingface"])["info"]["features"]
    assert hf["observation.state"]["length"] == 30 and hf["observation.images.head"] == {"_type": "Image"}
    src = source(demos)
    state = np.array(data.column("observation.state").to_pylist(), dtype=np.float32)
    np.testing.assert_array_equal(state, np.concatenate([src["q"], src["tau"], src["tactile"]], axis=1))
    np.testing.assert_array_equal(np.array(data.column("action").to_pylist(), np.float32), src["command"])
    np.testing.assert_array_equal(
        np.array(data.column("observation.effort").to_pylist(), np.float32), src["tau"]
    )
    # Measured time relative to each episode's start, float32; the absolute start in the episode row.
    ts = data.column("observation.timestamp_monotonic")
    assert ts.type == pa.float32()
    starts = np.repeat([e["source_t0"] for e in eps], LENGTHS)
    np.testing.assert_allclose(ts.to_numpy().astype(np.float64) + starts, src["t"], rtol=0, atol=1e-5)
    assert [e["source_t0"] for e in eps] == [src["t"][lo] for lo in (0, 12, 19)]
    assert ts.to_numpy()[[0, 12, 19]].tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(data.column("phase").to_numpy(), src["phase"])
    assert data.column("index").to_pylist() == list(range(total))
    fi = np.concatenate([np.arange(n) for n in LENGTHS])
    np.testing.assert_array_equal(data.column("frame_index").to_numpy(), fi)
    np.testing.assert_array_equal(data.column("timestamp").to_numpy(), (fi / 20).astype(np.float32))
    np.testing.assert_array_equal(data.column("episode_index").to_numpy(), np.repeat([0, 1, 2], LENGTHS))
    for row, want in zip(data.column("observation.images.head").to_pylist(), src["rgb"], strict=True):
        got = cv2.cvtColor(
            cv2.imdecode(np.frombuffer(row["bytes"], np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB
        )
        np.testing.assert_array_equal(got, want)  # PNG is lossless

    stats = json.loads((out / "meta" / "stats.json").read_text())
    full = np.concatenate([src["q"], src["tau"], src["tactile"]], axis=1).astype(np.float64)
    s = stats["observation.state"]
    np.testing.assert_allclose(s["min"], full.min(0))
    np.testing.assert_allclose(s["max"], full.max(0))
    np.testing.assert_allclose(s["mean"], full.mean(0), rtol=1e-12)
    np.testing.assert_allclose(s["std"], full.std(0), rtol=1e-9)
    np.testing.assert_allclose(s["q50"], np.median(full, axis=0))
    assert s["count"] == [total] and set(s) == {
        "min",
        "max",
        "mean",
        "std",
        "count",
        "q01",
        "q10",
        "q50",
        "q90",
        "q99",
    }
    img = stats["observation.images.head"]
    assert np.array(img["mean"]).shape == (3, 1, 1)
    np.testing.assert_allclose(
        np.array(img["mean"]).ravel(), src["rgb"].reshape(-1, 3).mean(0) / 255, rtol=1e-9
    )
    np.testing.assert_allclose(np.array(img["max"]).ravel(), src["rgb"].reshape(-1, 3).max(0) / 255)
    # LeRobot 0.7.1's quantile envelope: the least episode value up to q50, the greatest above.
    per_episode = [src["rgb"][lo:hi].reshape(-1, 3).astype(np.float64) / 255 for lo, hi in
                   [(0, 12), (12, 19), (19, 28)]]
    for key, q in (("q01", 0.01), ("q50", 0.5), ("q90", 0.9), ("q99", 0.99)):
        each = np.stack([np.quantile(px, q, axis=0) for px in per_episode])
        want = each.min(0) if q <= 0.5 else each.max(0)
        np.testing.assert_allclose(np.array(img[key]).ravel(), want, rtol=1e-12)
    # Per-episode stats in the episodes table: the tactile max of each episode, as LeRobot stores it.
    for e, (lo, hi) in zip(eps, [(0, 12), (12, 19), (19, 28)], strict=True):
        np.testing.assert_allclose(e["stats/observation.tactile/max"], src["tactile"][lo:hi].max(0))
        assert e["stats/observation.state/count"] == [hi - lo]


def test_data_files_roll_over_at_the_size_limit(demos, tmp_path, monkeypatch):
    monkeypatch.setattr(lerobot, "DATA_FILES_SIZE_IN_MB", 0.001)
    out = tmp_path / "small"
    result = export_lerobot(demos, out, progress=lambda _: None)
    assert [p.name for p in result.data_files] == ["file-000.parquet", "file-001.parquet", "file-002.parquet"]
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    for e in eps:
        rel = f"data/chunk-{e['data/chunk_index']:03d}/file-{e['data/file_index']:03d}.parquet"
        rows = pq.read_table(out / rel).column("index").to_pylist()
        assert rows == list(range(e["dataset_from_index"], e["dataset_to_index"]))


def test_cli_skips_unfinished_and_corrupted_and_can_include_trials(demos, tmp_path, capsys):
    data = tmp_path / "data"
    (data / "demos" / "broken.h5").write_bytes(b"garbage")
    partial_path(data / "demos" / "cut.h5").write_bytes(b"partial")
    write_episode(data / "trials" / "P01" / "trial_1.h5", 5, seed=9, kind="trial")
    assert run_cli(Namespace(data=str(data), out=str(tmp_path / "e1"), include_trials=False)) == 0
    printed = capsys.readouterr().out
    assert "skipping corrupted episode" in printed and "broken.h5" in printed
    assert "skipping unfinished recording" in printed and ".cut.partial.h5" in printed
    assert json.loads((tmp_path / "e1" / "meta" / "info.json").read_text())["total_episodes"] == 3
    assert run_cli(Namespace(data=str(data), out=str(tmp_path / "e2"), include_trials=True)) == 0
    assert (
        json.loads((tmp_path / "e2" / "meta" / "info.json").read_text())["total_frames"] == sum(LENGTHS) + 5
    )


def test_bad_inputs_leave_nothing(demos, tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(UserError, match="already exists and is not empty"):
        export_lerobot(demos, out)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    with pytest.raises(UserError, match="no finished episodes"):
        export_lerobot([], tmp_path / "x1")
    other = write_episode(tmp_path / "big.h5", 3, h=48, w=64)
    with pytest.raises(UserError, match=r"different image sizes \(32x24, 64x48\)"):
        export_lerobot([*demos, other], tmp_path / "x2")
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(UserError, match="bad.h5 is corrupted"):
        export_lerobot([demos[0], bad], tmp_path / "x3")
    with pytest.raises(UserError, match="fps must be a positive integer"):
        export_lerobot(demos, tmp_path / "x4", fps=0)
    with pytest.raises(UserError, match="data folder .* does not exist"):
        run_cli(Namespace(data=str(tmp_path / "none"), out=str(tmp_path / "x5"), include_trials=False))
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="no finished episodes in"):
        run_cli(Namespace(data=str(tmp_path / "empty"), out=str(tmp_path / "x6"), include_trials=True))
    assert not any((tmp_path / f"x{i}").exists() for i in range(1, 7))
    assert not list(tmp_path.glob(".x*"))
    with readonly_folder(tmp_path) as ro, pytest.raises(UserError, match="cannot write the export"):
        export_lerobot(demos, ro / "out", progress=lambda _: None)


def test_an_export_for_policy_training_has_only_what_policies_read(demos, tmp_path):
    out = tmp_path / "for_training"
    export_lerobot(demos, out, progress=lambda _: None, policy_inputs_only=True)
    info = json.loads((out / "meta" / "info.json").read_text())
    observations = sorted(k for k in info["features"] if k.startswith("observation."))
    assert observations == ["observation.images.head", "observation.state"]
    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    assert not set(lerobot.EXTRA_OBSERVATIONS) & set(data.column_names)
    assert {"action", "phase", "observation.state"} <= set(data.column_names)
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert set(stats) == set(info["features"])
    src = source(demos)
    np.testing.assert_array_equal(np.array(data.column("observation.state").to_pylist(), np.float32),
                                  np.concatenate([src["q"], src["tau"], src["tactile"]], axis=1))


def test_video_export_writes_lerobots_default_av1_features(tmp_path):
    from console.data.lerobot_video import decode_frames

    paths = [write_episode(tmp_path / "demos" / f"demo_{i}.h5", n, seed=i, h=48, w=64)
             for i, n in enumerate(LENGTHS)]
    out = tmp_path / "video"
    export_lerobot(paths, out, fps=20, progress=lambda _: None, video=True)
    info = json.loads((out / "meta" / "info.json").read_text())
    head = info["features"]["observation.images.head"]
    assert head["dtype"] == "video" and head["shape"] == [48, 64, 3]
    assert head["info"] == {"video.height": 48, "video.width": 64, "video.fps": 20, "video.codec": "av1",
                            "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.channels": 3,
                            "has_audio": False}
    assert info["video_path"] == lerobot.VIDEO_PATH
    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    assert "observation.images.head" not in data.column_names and data.num_rows == sum(LENGTHS)
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    key = "videos/observation.images.head"
    assert [(e[f"{key}/from_timestamp"], e[f"{key}/to_timestamp"]) for e in eps] == [
        (0.0, 12 / 20), (12 / 20, 19 / 20), (19 / 20, 28 / 20)]
    assert all(e[f"{key}/chunk_index"] == 0 and e[f"{key}/file_index"] == 0 for e in eps)
    mp4 = out / "videos" / "observation.images.head" / "chunk-000" / "file-000.mp4"
    frames = decode_frames(mp4)
    src = source(paths)["rgb"]
    assert frames.shape == src.shape
    def grey(rgb):
        return np.stack([cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in rgb]).astype(int)

    err = np.abs(grey(frames) - grey(src)).reshape(len(src), -1).mean(1)
    assert err.max() <= 2.0, f"each frame decodes within 2 grey levels on average, worst {err.max():.2f}"
    rgb_err = np.abs(frames.astype(int) - src.astype(int)).reshape(len(src), -1).mean(1)
    assert rgb_err.max() <= 3.0, f"colour is halved in resolution (yuv420p), not lost: {rgb_err.max():.2f}"
    stats = json.loads((out / "meta" / "stats.json").read_text())["observation.images.head"]
    np.testing.assert_allclose(np.array(stats["max"]).ravel(), src.reshape(-1, 3).max(0) / 255)  # of the source
    ours = json.loads((out / lerobot.EXPORT_META_PATH).read_text())
    assert "AV1" in ours["image_storage"]


def test_video_export_needs_an_even_frame_size(tmp_path):
    odd = [write_episode(tmp_path / "demos" / "demo_0.h5", 4, h=25, w=32)]
    with pytest.raises(UserError, match="--video needs an even image size"):
        export_lerobot(odd, tmp_path / "out", progress=lambda _: None, video=True)
    assert not (tmp_path / "out").exists()


def test_the_cli_exports_video_with_video(demos, tmp_path):
    from console.cli import main

    assert main(["export", "lerobot", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "v"), "--video"]) == 0
    info = json.loads((tmp_path / "v" / "meta" / "info.json").read_text())
    assert info["features"]["observation.images.head"]["dtype"] == "video"
    assert (tmp_path / "v" / "videos" / "observation.images.head" / "chunk-000" / "file-000.mp4").stat().st_size > 0
