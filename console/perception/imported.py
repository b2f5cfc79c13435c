"""Segmenting a recorded, unsegmented episode (one imported from a rosbag), and ``import-bag``.

The operator clicks the sock and the foot on the episode's first frame (the Record panel, or a
prompts file); the chosen segmenter is prompted on that frame and tracks through the rest, the depth
backend runs on every frame (or the camera depth the import stored is kept), and the episode is
rewritten with the masks and depth: built under ``<folder>/.segmenting/`` by ``EpisodeWriter`` (the
crash-safe writer) and moved over the original with one atomic rename, so a crash leaves either the
unsegmented file or the segmented one, never a mix.

Prompts file (``import-bag --prompts FILE``), JSON or TOML, clicks in pixels of the first frame
(``u`` right, ``v`` down, label 1 = the object, 0 = not it), either one set for every bag::

    {"sock": [[52, 40, 1]], "foot": [[90, 55, 1], [70, 20, 0]]}

or one set per bag, keyed by the bag's file name or stem (a rosbag2 folder's name), or per marked take
by its episode's name (``take_01_02``)::

    [take_01]
    sock = [[52, 40, 1]]
    foot = [[90, 55, 1]]

``dressing-console import-bag`` (console/import_bag.py) imports with ``console.data.rosbag`` and may
then segment with this module.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from console.data.episodes import EpisodeWriter, open_episode, partial_path
from console.errors import UserError
from console.perception.depth import Depth, make_depth
from console.perception.prompts import PromptSet
from console.perception.segmenter import Segmenter, make_segmenter
from console.robot.state import OBJECTS

WORK_DIR = ".segmenting"  # beside the episode: same filesystem, so the final rename is atomic
CAMERA_DEPTH = "camera"  # keep the depth the import made from the bag's aligned depth topic


@dataclass(frozen=True)
class SegmentedEpisode:
    path: Path
    frames: int
    segmenter: str
    depth: str  # the depth backend's name, or "camera"
    visible: dict[str, float]  # per object: fraction of frames where its mask is not empty


def segment_episode(path: Path, prompts: PromptSet, segmenter: Segmenter, depth: Depth | None = None, *,
                    progress: Callable[[int, int], None] | None = None) -> SegmentedEpisode:
    """Masks (and depth) for every frame of the episode at ``path`` from ``prompts`` on its first frame.

    ``depth`` None keeps the depth the file has (the camera depth stored at import, or the depth of an
    earlier segmentation; an error when the bag had none and nothing computed it since). An
    imported episode may be segmented again with other clicks; a live recording (masks made by the
    console) is refused. ``progress(done, total)`` is called every frame."""
    path = Path(path)
    with open_episode(path) as ep:
        meta = ep.meta
        if meta.segmented and not meta.imported:
            raise UserError(f"episode {path.name} was recorded with masks by the console; only imported "
                            f"episodes are segmented afterwards")
        if depth is None and not (meta.imported.get("camera_depth") or meta.imported.get("segmentation")):
            raise UserError(f"episode {path.name} has no camera depth (its bag had no depth topic): "
                            f"choose a depth backend (--depth dam)")
        size = ep.summary().image_shape
        if tuple(prompts.size) != tuple(size):
            raise UserError(f"the clicks are for a {prompts.size[1]}x{prompts.size[0]} image; episode {path.name}'s "
                            f"frames are {size[1]}x{size[0]}")
        prompts.require_complete()
        work = path.parent / WORK_DIR / path.name
        _remove_stale(work)
        segmenter.reset()
        visible = np.zeros(len(OBJECTS), np.int64)
        new_meta = dataclasses.replace(meta, segmented=True, prompts=prompts.to_json())
        writer = EpisodeWriter(work, new_meta)
        try:
            for i in range(ep.num_frames):
                frame = ep.frame(i)
                masks = (segmenter.set_prompts(frame.rgb, prompts) if i == 0 else segmenter.track(frame.rgb)).masks
                if i == 0:
                    _check_first_masks(masks, path.name)
                visible += masks.reshape(len(OBJECTS), -1).any(axis=1)
                d = frame.depth if depth is None else depth.estimate(frame.rgb)
                writer.append(dataclasses.replace(frame, masks=masks, depth=d))
                if progress is not None:
                    progress(i + 1, ep.num_frames)
            n = ep.num_frames
            fractions = {obj: round(float(v) / n, 4) for obj, v in zip(OBJECTS, visible, strict=True)}
            kept = meta.imported.get("segmentation", {}).get("depth", CAMERA_DEPTH)  # an earlier run's dam depth
            depth_name = kept if depth is None else depth.name
            new_meta.imported = {**meta.imported, "segmentation": {
                "segmenter": segmenter.name, "depth": depth_name, "visible_fraction": fractions,
                "segmented_unix": time.time()}}
            writer.close(new_meta)
        except BaseException:
            writer.discard()
            _remove_stale(work)
            raise
    try:
        os.replace(work, path)
        _fsync_dir(path.parent)
        work.parent.rmdir()
    except OSError as err:
        if work.exists():
            raise UserError(f"cannot replace {path} by its segmented version {work}: {err.strerror}") from None
    return SegmentedEpisode(path, n, segmenter.name, depth_name, fractions)


def _check_first_masks(masks: np.ndarray, name: str) -> None:
    for obj, mask in zip(OBJECTS, masks, strict=True):
        if not mask.any():
            raise UserError(f"the {obj} clicks found no {obj} on the first frame of {name}: click inside it")


def _remove_stale(work: Path) -> None:
    """A segmented copy or partial left by an interrupted run (the original is intact): drop it."""
    for stale in (work, partial_path(work)):
        try:
            stale.unlink()
        except FileNotFoundError:
            pass
        except OSError as err:
            raise UserError(f"cannot remove the leftover {stale}: {err.strerror}") from None
    try:
        work.parent.rmdir()
    except OSError:
        pass  # absent, or another episode is being segmented beside it


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# -- prompts files --------------------------------------------------------------------------------
@dataclass(frozen=True)
class PromptFile:
    """Clicks per object for every episode (``shared``) or per bag name (``per_bag``)."""

    path: Path
    shared: dict | None
    per_bag: dict[str, dict]

    def for_bag(self, bag: Path, size: tuple[int, int], episode: Path | None = None) -> PromptSet:
        """The prompts for the first frame, of ``size`` (H, W), of ``bag`` (or of its marked take
        ``episode``, keyed by the episode's name); UserError when the file has none."""
        bag = Path(bag)
        if self.shared is not None:
            clicks = self.shared
        else:
            keys = (*((episode.stem, episode.name) if episode is not None else ()), bag.name, bag.stem,
                    bag.parent.name if bag.suffix == ".db3" else bag.name)
            clicks = next((self.per_bag[k] for k in keys if k in self.per_bag), None)
            if clicks is None:
                raise UserError(f"prompts file {self.path} has no clicks for {bag.name} (keys: "
                                f"{', '.join(sorted(self.per_bag))})")
        try:
            prompts = PromptSet.from_json(clicks, size)
        except UserError as err:
            raise UserError(f"prompts file {self.path}, {'clicks' if self.shared is not None else bag.name}: {err}") from None
        prompts.require_complete()
        return prompts


def load_prompt_file(path: str | Path) -> PromptFile:
    """Read a prompts file (JSON, or TOML by its .toml suffix); see the module docstring."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise UserError(f"cannot read prompts file {path}: {err.strerror or err}") from None
    try:
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise UserError(f"prompts file {path} is not valid {'TOML' if path.suffix == '.toml' else 'JSON'}: "
                        f"{str(err).splitlines()[0]}") from None
    if not isinstance(data, dict) or not data:
        raise UserError(f"prompts file {path} must map objects ({', '.join(OBJECTS)}) or bag names to clicks")
    objects = [k for k in data if k in OBJECTS]
    if objects and len(objects) != len(data):
        other = next(k for k in data if k not in OBJECTS)
        raise UserError(f"prompts file {path} mixes object keys with {other!r}: give one set of clicks "
                        f"or one table per bag")
    if objects:
        return PromptFile(path, data, {})
    for key, value in data.items():
        if not isinstance(value, dict):
            raise UserError(f"prompts file {path}: {key!r} must be a table of clicks per object")
    return PromptFile(path, None, data)


# -- backends ---------------------------------------------------------------------------------------
def recording_backends(segmenter: str = "builtin", depth: str | None = None, *, sam2_model: str | None = None,
                       dam_model: str | None = None) -> tuple[Segmenter, Depth | None]:
    """The segmenter and depth backend (None = the camera depth) for segmenting recordings."""
    seg = make_segmenter(segmenter, **({"model": sam2_model} if segmenter == "sam2" and sam2_model else {}))
    if depth in (None, CAMERA_DEPTH):
        return seg, None
    if depth == "sim":
        raise UserError("the sim depth backend renders the simulator's depth; a recording needs camera or dam")
    return seg, make_depth(depth, **({"model": dam_model} if depth == "dam" and dam_model else {}))
