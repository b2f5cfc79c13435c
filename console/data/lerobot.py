"""``dressing-console export lerobot``: our episode files as a LeRobot v3.0 dataset, written with pyarrow.

The lerobot package needs Python >= 3.12, so it cannot be a dependency; this module writes the v3.0
layout directly (meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/chunk-000/
file-000.parquet, data/chunk-000/file-000.parquet, more files when one passes ``data_files_size_in_mb``)
and the tests read it back with pyarrow.

Features: ``observation.state`` folds what ACT and Diffusion Policy read into one vector (they ignore
every other observation key): arm angles (14, rad) + arm torques (14, Nm) + thumb tactile (2, N) = 30.
``observation.effort`` and ``observation.tactile`` are kept separately for other tools, ``action`` is the
command sent (14, rad), ``phase`` the phase label and ``observation.timestamp_monotonic`` the measured
time in seconds since the episode's first frame, float32 as LeRobot hands every float back (LeRobot's
``timestamp`` is ``frame_index / fps``, not measured; the absolute start is ``source_t0`` in the
episode row). The head camera is stored as dtype ``image`` (PNG bytes inside the parquet, struct
{bytes, path}, lossless), which LeRobot reads as it is, or with ``--video`` as LeRobot's default AV1
video feature (``lerobot_video.py``).

``info.json`` holds only the keys LeRobot's ``DatasetInfo`` knows (0.7.1 warns on any other key and
its editing tools drop them); what we add about the export is in ``meta/dressing_console.json``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from console.data.episodes import list_episodes, open_episode
from console.data.lerobot_video import VideoFiles, video_info
from console.errors import UserError
from console.robot.state import ARM_JOINTS

CODEBASE_VERSION = "v3.0"
TASK = "put the sock on the person's foot"
ROBOT_TYPE = "dry_airec"
CHUNKS_SIZE = 1000
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
IMAGE_KEY = "observation.images.head"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
IMAGE_STATS_MAX_FRAMES = 100  # image stats from at most this many evenly spaced frames per episode
EXPORT_META_PATH = "meta/dressing_console.json"  # our notes on the export, outside info.json
IMAGE_STORAGE = ("observation.images.head is dtype 'image': PNG bytes in the data parquet "
                 "(struct {bytes, path}), not video")
VIDEO_STORAGE = ("observation.images.head is dtype 'video': AV1 (libsvtav1, yuv420p, g 2) as LeRobot's default, "
                 "crf 4 (LeRobot's is 30): within 2 grey levels")

TACTILE_NAMES = ["thumb_l", "thumb_r"]
EFFORT_NAMES = [f"{j}_tau" for j in ARM_JOINTS]
STATE_NAMES = [*ARM_JOINTS, *EFFORT_NAMES, *TACTILE_NAMES]
"""``observation.state`` layout: 14 angles (rad), 14 torques (Nm), 2 thumb forces (N)."""

DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}


@dataclass(frozen=True)
class LeRobotExport:
    out_dir: Path
    episodes: int
    frames: int
    data_files: tuple[Path, ...]
    sources: tuple[Path, ...]  # episode_index order


EXTRA_OBSERVATIONS = ("observation.effort", "observation.tactile", "observation.timestamp_monotonic")
"""Kept for other tools; dropped for training LeRobot policies, some of which take every
``observation.*`` key as an input (ACT and Diffusion Policy read ``observation.state``, which holds
torques and tactile already)."""


def features(height: int, width: int, policy_inputs_only: bool = False, video_fps: int | None = None) -> dict:
    """The info.json feature spec for images of (height, width); ``policy_inputs_only`` leaves out
    ``EXTRA_OBSERVATIONS``; ``video_fps`` makes the camera a video feature (LeRobot's default AV1)."""
    camera = {"dtype": "image", "shape": [height, width, 3], "names": ["height", "width", "channels"]}
    if video_fps is not None:
        camera = {**camera, "dtype": "video", "info": {"video.height": height, "video.width": width,
                                                        **video_info(video_fps)}}
    user = {
        IMAGE_KEY: camera,
        "observation.state": {"dtype": "float32", "shape": [len(STATE_NAMES)], "names": list(STATE_NAMES)},
        "observation.effort": {"dtype": "float32", "shape": [14], "names": list(EFFORT_NAMES)},
        "observation.tactile": {"dtype": "float32", "shape": [2], "names": list(TACTILE_NAMES)},
        "observation.timestamp_monotonic": {"dtype": "float32", "shape": [1], "names": None},
        "action": {"dtype": "float32", "shape": [14], "names": list(ARM_JOINTS)},
        "phase": {"dtype": "int64", "shape": [1], "names": None},
    }
    if policy_inputs_only:
        user = {k: v for k, v in user.items() if k not in EXTRA_OBSERVATIONS}
    return {**user, **DEFAULT_FEATURES}


def _arrow_type(ft: dict) -> pa.DataType:
    if ft["dtype"] == "image":
        return pa.struct([("bytes", pa.binary()), ("path", pa.string())])
    scalar = pa.from_numpy_dtype(np.dtype(ft["dtype"]))
    return scalar if ft["shape"] == [1] else pa.list_(scalar, ft["shape"][0])


def _hf_feature(ft: dict) -> dict:
    """The Hugging Face ``datasets`` feature (as in its schema metadata) LeRobot derives from ``ft``."""
    if ft["dtype"] == "image":
        return {"_type": "Image"}
    value = {"dtype": ft["dtype"], "_type": "Value"}
    return value if ft["shape"] == [1] else {"feature": value, "length": ft["shape"][0], "_type": "Sequence"}


def _schema(feats: dict) -> pa.Schema:
    meta = {"info": {"features": {k: _hf_feature(v) for k, v in feats.items()}}}
    return pa.schema(
        [(k, _arrow_type(v)) for k, v in feats.items()], metadata={"huggingface": json.dumps(meta)}
    )


# -- statistics -------------------------------------------------------------------------------
def _stats(x: np.ndarray) -> dict[str, np.ndarray]:
    """min/max/mean/std/count/q01..q99 over axis 0 of (N, D)."""
    x = np.asarray(x, dtype=np.float64)
    out = {"min": x.min(0), "max": x.max(0), "mean": x.mean(0), "std": x.std(0), "count": np.array([len(x)])}
    for q, v in zip(QUANTILES, np.quantile(x, QUANTILES, axis=0), strict=True):
        out[f"q{round(q * 100):02d}"] = v
    return out


def _image_stats(rgb: np.ndarray) -> dict[str, np.ndarray]:
    """Per-channel stats of images in [0, 1], shaped (3, 1, 1) as LeRobot stores them; count = frames."""
    n = len(rgb)
    pick = np.unique(np.linspace(0, n - 1, min(n, IMAGE_STATS_MAX_FRAMES)).round().astype(int))
    pixels = rgb[pick].reshape(-1, 3).astype(np.float64) / 255.0
    st = _stats(pixels)
    out = {k: v.reshape(3, 1, 1) for k, v in st.items() if k != "count"}
    out["count"] = np.array([n])
    return out


def _aggregate_image_stats(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Dataset image stats from per-episode ones, by LeRobot 0.7.1's rule (``aggregate_feature_stats``
    in ``lerobot/datasets/compute_stats.py``): min/max/mean/std exact over episodes weighted by frame
    count; each quantile an envelope, the smallest episode value for q01..q50 and the largest above
    (a bound, since global quantiles cannot be recovered from per-episode ones; 0.4.x took a
    count-weighted mean instead). Vector features get exact quantiles over all frames instead."""
    w = np.array([p["count"][0] for p in parts], dtype=np.float64)
    mean = sum(wi * p["mean"] for wi, p in zip(w, parts, strict=True)) / w.sum()
    second = sum(wi * (p["std"] ** 2 + p["mean"] ** 2) for wi, p in zip(w, parts, strict=True)) / w.sum()
    out = {
        "min": np.min([p["min"] for p in parts], axis=0),
        "max": np.max([p["max"] for p in parts], axis=0),
        "mean": mean,
        "std": np.sqrt(np.maximum(second - mean**2, 0.0)),
        "count": np.array([int(w.sum())]),
    }
    for q in QUANTILES:
        key = f"q{round(q * 100):02d}"
        per_episode = np.stack([p[key] for p in parts])
        out[key] = per_episode.min(axis=0) if q <= 0.5 else per_episode.max(axis=0)
    return out


def _jsonable(stats: dict[str, dict[str, np.ndarray]]) -> dict:
    return {k: {s: v.tolist() for s, v in d.items()} for k, d in stats.items()}


# -- export -----------------------------------------------------------------------------------
def _episode_columns(ep, episode_index: int, start_index: int, fps: int,
                     png: bool = True) -> dict[str, np.ndarray | list]:
    n = ep.num_frames
    q, tau, tactile = ep.array("q"), ep.array("tau"), ep.array("tactile")
    rgb = ep.array("rgb")
    images = []
    for frame in rgb if png else ():
        ok, png = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        if not ok:
            raise UserError(f"{ep.path}: cannot encode a frame as PNG")
        images.append({"bytes": png.tobytes(), "path": None})
    frame_index = np.arange(n, dtype=np.int64)
    return {
        IMAGE_KEY: images,
        "observation.state": np.concatenate([q, tau, tactile], axis=1).astype(np.float32),
        "observation.effort": tau.astype(np.float32),
        "observation.tactile": tactile.astype(np.float32),
        "observation.timestamp_monotonic": relative_time(ep.array("t")),
        "action": ep.array("command").astype(np.float32),
        "phase": ep.array("phase").astype(np.int64),
        "timestamp": (frame_index / fps).astype(np.float32),
        "frame_index": frame_index,
        "episode_index": np.full(n, episode_index, dtype=np.int64),
        "index": np.arange(start_index, start_index + n, dtype=np.int64),
        "task_index": np.zeros(n, dtype=np.int64),
        "_rgb": rgb,
    }


def relative_time(t: np.ndarray) -> np.ndarray:
    """Measured seconds since the episode's first frame, float32 (computed in float64 first, so a
    large absolute clock loses nothing before the subtraction)."""
    t = np.asarray(t, dtype=np.float64)
    return (t - t[0]).astype(np.float32)


def _table(cols: dict, feats: dict, schema: pa.Schema) -> pa.Table:
    arrays = []
    for name, ft in feats.items():
        value = cols[name]
        if ft["dtype"] == "image" or ft["shape"] == [1]:
            arrays.append(pa.array(value, type=schema.field(name).type))
        else:
            flat = pa.array(np.ascontiguousarray(value).reshape(-1))
            arrays.append(pa.FixedSizeListArray.from_arrays(flat, ft["shape"][0]))
    return pa.Table.from_arrays(arrays, schema=schema)


def _feature_stats(cols: dict, feats: dict) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for name, ft in feats.items():
        if ft["dtype"] in ("image", "video"):
            out[name] = _image_stats(cols["_rgb"])
        else:
            v = np.asarray(cols[name])
            out[name] = _stats(v.reshape(len(v), -1))
    return out


def _tasks_table() -> pa.Table:
    """``tasks.parquet`` as pandas writes a frame indexed by task (LeRobot reads it with pandas)."""
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [
            {
                "name": None,
                "field_name": None,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": {"encoding": "UTF-8"},
            }
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    schema = pa.schema(
        [("task_index", pa.int64()), ("task", pa.string())], metadata={"pandas": json.dumps(pandas_meta)}
    )
    return pa.Table.from_arrays([pa.array([0], pa.int64()), pa.array([TASK])], schema=schema)


def export_lerobot(
    episode_paths: Sequence[Path],
    out_dir: Path,
    fps: int = 20,
    *,
    progress: Callable[[str], None] = print,
    policy_inputs_only: bool = False,
    video: bool = False,
) -> LeRobotExport:
    """Write ``episode_paths`` (finished episode files, all with the same image size) as a new LeRobot
    v3.0 dataset at ``out_dir`` (which must not exist or be empty). Built in a hidden sibling folder and
    renamed at the end: a failure leaves no partial dataset. ``video``: the camera as AV1 video files
    (``lerobot_video``) instead of PNG images in the parquet."""
    paths = [Path(p) for p in episode_paths]
    if not paths:
        raise UserError("no finished episodes to export")
    if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
        raise UserError(f"fps must be a positive integer, got {fps!r}")
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise UserError(f"{out_dir} already exists and is not empty; export into a new folder")
    shapes = {}
    for p in paths:  # check every input before writing anything
        with open_episode(p) as ep:
            if ep.num_frames == 0:
                raise UserError(f"episode {p} has no frames")
            shapes[p] = tuple(ep.summary().image_shape)
    if len(set(shapes.values())) > 1:
        sizes = ", ".join(sorted({f"{w}x{h}" for h, w in shapes.values()}))
        raise UserError(f"episodes have different image sizes ({sizes}); export each size separately")
    height, width = shapes[paths[0]]
    if video and (height % 2 or width % 2):
        raise UserError(f"--video needs an even image size (yuv420p), the episodes are {width}x{height}")
    feats = features(height, width, policy_inputs_only, fps if video else None)
    schema = _schema({k: f for k, f in feats.items() if f["dtype"] != "video"})  # videos are not in the parquet

    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=parent))
    except OSError as err:
        raise UserError(f"cannot write the export next to {out_dir}: {err.strerror}") from None
    try:
        result = _write(paths, work, out_dir, fps, feats, schema, height, width, progress, video)
        if out_dir.exists():
            out_dir.rmdir()  # empty, checked above
        os.rename(work, out_dir)
    except OSError as err:
        shutil.rmtree(work, ignore_errors=True)
        raise UserError(f"cannot write the export {out_dir}: {err.strerror or err}") from None
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    progress(f"export: {result.episodes} episodes, {result.frames} frames -> {out_dir}")
    return result


def _write(paths, work: Path, out_dir: Path, fps, feats, schema, height, width, progress,
           video: bool = False) -> LeRobotExport:
    limit = DATA_FILES_SIZE_IN_MB * 1024 * 1024
    table_feats = {k: f for k, f in feats.items() if f["dtype"] != "video"}
    videos = VideoFiles(work, VIDEO_PATH, IMAGE_KEY, fps, height, width, VIDEO_FILES_SIZE_IN_MB * 1024 * 1024,
                        CHUNKS_SIZE) if video else None
    chunk, file_index, file_bytes = 0, 0, 0
    writer: pq.ParquetWriter | None = None
    data_files: list[Path] = []
    episode_rows: list[dict] = []
    per_episode_stats: list[dict[str, dict[str, np.ndarray]]] = []
    all_cols: dict[str, list[np.ndarray]] = {k: [] for k, f in feats.items() if f["dtype"] not in ("image", "video")}
    total = 0
    for episode_index, path in enumerate(paths):
        with open_episode(path) as ep:
            cols = _episode_columns(ep, episode_index, total, fps, png=not video)
            meta_json = json.dumps(asdict(ep.meta), default=str)
            t0 = float(ep.array("t")[0])
        table = _table(cols, table_feats, schema)
        if writer is not None and file_bytes + table.nbytes > limit:
            writer.close()
            writer = None
            file_index += 1
            if file_index == CHUNKS_SIZE:
                chunk, file_index = chunk + 1, 0
        if writer is None:
            rel = DATA_PATH.format(chunk_index=chunk, file_index=file_index)
            (work / rel).parent.mkdir(parents=True, exist_ok=True)
            writer = pq.ParquetWriter(work / rel, schema)
            data_files.append(out_dir / rel)
            file_bytes = 0
        writer.write_table(table)
        file_bytes += table.nbytes
        n = table.num_rows
        st = _feature_stats(cols, feats)
        per_episode_stats.append(st)
        for k in all_cols:
            all_cols[k].append(np.asarray(cols[k]).reshape(n, -1))
        row = {
            "episode_index": episode_index,
            "tasks": [TASK],
            "length": n,
            "data/chunk_index": chunk,
            "data/file_index": file_index,
            "dataset_from_index": total,
            "dataset_to_index": total + n,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "source_path": str(path),
            "source_meta": meta_json,
            "source_t0": t0,
        }
        if videos is not None:
            span = videos.append(cols["_rgb"])
            row |= {f"videos/{IMAGE_KEY}/chunk_index": span.chunk_index,
                    f"videos/{IMAGE_KEY}/file_index": span.file_index,
                    f"videos/{IMAGE_KEY}/from_timestamp": span.from_timestamp,
                    f"videos/{IMAGE_KEY}/to_timestamp": span.to_timestamp}
        for feat, d in st.items():
            for s, v in d.items():
                row[f"stats/{feat}/{s}"] = v.tolist()
        episode_rows.append(row)
        total += n
        progress(f"export: episode {episode_index + 1}/{len(paths)} {path.name} ({n} frames)")
    if writer is not None:
        writer.close()
    if videos is not None:
        videos.close()

    stats = {k: _stats(np.concatenate(v)) for k, v in all_cols.items()}
    stats[IMAGE_KEY] = _aggregate_image_stats([s[IMAGE_KEY] for s in per_episode_stats])
    stats = {k: stats[k] for k in feats}

    meta = work / "meta"
    (meta / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    pq.write_table(
        pa.Table.from_pylist(episode_rows), work / EPISODES_PATH.format(chunk_index=0, file_index=0)
    )
    pq.write_table(_tasks_table(), meta / "tasks.parquet")
    (meta / "stats.json").write_text(json.dumps(_jsonable(stats), indent=2))
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": len(paths),
        "total_frames": total,
        "total_tasks": 1,
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
        "fps": fps,
        "splits": {"train": f"0:{len(paths)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if video else None,
        "features": feats,
    }
    (meta / "info.json").write_text(json.dumps(info, indent=4))
    ours = {
        "exported_by": "dressing-console",
        "image_storage": VIDEO_STORAGE if video else IMAGE_STORAGE,
        "timestamp_monotonic": "seconds since the episode's first frame; absolute start in source_t0",
        "image_stats_rule": "LeRobot 0.7.1 aggregate_feature_stats (quantile envelope over episodes)",
        "state_names": list(STATE_NAMES),
    }
    (work / EXPORT_META_PATH).write_text(json.dumps(ours, indent=4))
    return LeRobotExport(out_dir, len(paths), total, tuple(data_files), tuple(paths))


def run_cli(args) -> int:
    """``dressing-console export lerobot --data DIR --out DIR [--include-trials] [--video]``."""
    data = Path(args.data)
    if not data.is_dir():
        raise UserError(f"data folder {data} does not exist")
    folders = [(data / "demos", False)]
    if getattr(args, "include_trials", False):
        folders.append((data / "trials", True))
    paths: list[Path] = []
    for folder, recursive in folders:
        listing = list_episodes(folder, recursive=recursive)
        for p in listing.unfinished:
            print(f"export: skipping unfinished recording {p}")
        for p in listing.corrupted:
            print(f"export: skipping corrupted episode {p}")
        paths += listing.complete
    if not paths:
        where = " or ".join(str(f) for f, _ in folders)
        raise UserError(f"no finished episodes in {where}")
    export_lerobot(paths, Path(args.out), video=getattr(args, "video", False))
    return 0
