"""Segmenter quality against ground truth: IoU over an episode, with clicks chosen from the truth.

The clicks imitate a careful operator (the usual interactive-segmentation protocol): first a positive
click at the truth mask's most interior pixel; then, while clicks remain, a click at the most interior
pixel of the largest error region, positive for a missed region, negative for a spill. Frames come
as (rgb, object_ids) pairs from any source (the simulator in the benchmark and tests); this module
does not import the simulator.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from console.perception.oracle import oracle_masks
from console.perception.prompts import PromptSet
from console.perception.segmenter import Segmenter
from console.robot.state import OBJECTS


def iou(pred: np.ndarray, truth: np.ndarray) -> float:
    """Intersection over union of two bool masks; 1.0 when both are empty."""
    union = np.count_nonzero(pred | truth)
    return 1.0 if union == 0 else np.count_nonzero(pred & truth) / union


def interior_point(mask: np.ndarray) -> tuple[float, float] | None:
    """(u, v) px centre of the pixel farthest from the mask's border, None for an empty mask."""
    if not mask.any():
        return None
    padded = np.pad(mask.astype(np.uint8), 1)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)[1:-1, 1:-1]
    v, u = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return float(u) + 0.5, float(v) + 0.5


def largest_region(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of a bool mask (all False when empty)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros_like(mask, bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def auto_prompt(segmenter: Segmenter, rgb: np.ndarray, truth: np.ndarray, max_positive: int = 2,
                max_negative: int = 1, good_iou: float = 0.97) -> tuple[PromptSet, np.ndarray]:
    """Click objects of ``truth`` (2, H, W) like an operator; return the prompts and the final masks."""
    prompts = PromptSet(rgb.shape[:2])
    for k, obj in enumerate(OBJECTS):
        point = interior_point(truth[k])
        if point is not None:
            prompts = prompts.add(obj, *point, positive=True)
    if prompts.empty:
        return prompts, np.zeros_like(truth, bool)
    pred = segmenter.set_prompts(rgb, prompts).masks
    counts = {obj: [1, 0] for obj in OBJECTS}
    while True:
        changed = False
        for k, obj in enumerate(OBJECTS):
            if not truth[k].any() or iou(pred[k], truth[k]) >= good_iou:
                continue
            missed, spill = largest_region(truth[k] & ~pred[k]), largest_region(pred[k] & ~truth[k])
            pos_ok, neg_ok = counts[obj][0] < max_positive, counts[obj][1] < max_negative
            if pos_ok and (missed.sum() >= spill.sum() or not neg_ok) and missed.any():
                prompts, counts[obj][0] = prompts.add(obj, *interior_point(missed), positive=True), counts[obj][0] + 1
                changed = True
            elif neg_ok and spill.any():
                prompts, counts[obj][1] = prompts.add(obj, *interior_point(spill), positive=False), counts[obj][1] + 1
                changed = True
        if not changed:
            return prompts, pred
        pred = segmenter.set_prompts(rgb, prompts).masks


ACCEPT_IOU = 0.7  # an operator keeps a click whose mask covers the object this well, else clicks again


def click_new_objects(make: Callable[[], Segmenter], rgb: np.ndarray, truth: np.ndarray,
                      prompts: PromptSet | None, min_prompt_px: float = 40.0,
                      accept_iou: float = ACCEPT_IOU) -> PromptSet | None:
    """The prompt set after an operator clicks, on this frame, every object that has come into clear
    view (at least ``min_prompt_px`` px at 128 px width, scaled with the image area) and has no clicks
    yet; None when nothing new was clicked. ``auto_prompt`` chooses the new clicks on a fresh segmenter
    from ``make``; objects clicked earlier keep their clicks (and keep tracking). An object whose mask
    from these clicks has an IoU under ``accept_iou`` is left unclicked, to be clicked again on the next
    frame, as an operator who sees a wrong overlay would.

    In the sim the sock enters the camera's view only after a few ticks: clicking once on the first
    frame would leave it without a prompt (an empty mask) for the whole episode. And the builtin
    segmenter sometimes grows a click into a sliver of the object (measured: one demo in twelve kept a
    foot mask of a sixth of the foot for all 210 ticks).
    """
    current = prompts if prompts is not None else PromptSet(rgb.shape[:2])
    need = min_prompt_px * (rgb.shape[1] / 128.0) ** 2
    new = [k for k, obj in enumerate(OBJECTS) if current.get(obj).empty and np.count_nonzero(truth[k]) >= need]
    if not new:
        return None
    only = np.zeros_like(truth, bool)
    only[new] = truth[new]
    clicked, masks = auto_prompt(make(), rgb, only)
    new = [k for k in new if iou(masks[k], truth[k]) >= accept_iou]
    if not new:
        return None
    for k in new:
        for pt in clicked.get(OBJECTS[k]).points:
            current = current.add(OBJECTS[k], pt.u, pt.v, pt.positive)
    return current


@dataclass(frozen=True)
class EpisodeIoU:
    """IoU of a segmenter against the truth over one episode, from the frame it was prompted on."""

    per_frame: np.ndarray  # (T', 2) float IoU per scored frame and object (OBJECTS order)
    prompts: PromptSet  # the clicks given on the prompt frame
    prompt_frame: int  # index of the prompt frame in the episode; frames before it are not scored
    track_ms: np.ndarray  # (T' - 1,) wall ms of each ``track`` call

    @property
    def mean(self) -> float:
        return float(self.per_frame.mean())

    @property
    def per_object(self) -> tuple[float, ...]:
        return tuple(float(x) for x in self.per_frame.mean(axis=0))

    @property
    def worst(self) -> float:
        return float(self.per_frame.min())


def evaluate_episode(segmenter: Segmenter, frames: Iterable[tuple[np.ndarray, np.ndarray]],
                     max_positive: int = 2, max_negative: int = 1, min_prompt_px: float = 40.0) -> EpisodeIoU:
    """Prompt with ``auto_prompt``, track to the end, score every frame from the prompt frame on.

    Like an operator, the clicks go on the first frame where every object is in clear view: at least
    ``min_prompt_px`` pixels (at 128 px image width, scaled with the image area). Until then the
    pipeline shows no masks by design, so those frames are not scored.
    """
    segmenter.reset()
    rows, times = [], []
    prompts, start = None, -1
    for i, (rgb, ids) in enumerate(frames):
        truth = oracle_masks(ids)
        if prompts is None:
            need = min_prompt_px * (rgb.shape[1] / 128.0) ** 2
            if truth.reshape(len(OBJECTS), -1).sum(axis=1).min() < need:
                continue
            prompts, pred = auto_prompt(segmenter, rgb, truth, max_positive, max_negative)
            start = i
        else:
            t0 = time.perf_counter()
            pred = segmenter.track(rgb).masks
            times.append((time.perf_counter() - t0) * 1e3)
        rows.append([iou(pred[k], truth[k]) for k in range(len(OBJECTS))])
    if prompts is None:
        raise ValueError("no frame shows every object clearly enough to prompt on")
    return EpisodeIoU(np.asarray(rows, float), prompts, start, np.asarray(times, float))
