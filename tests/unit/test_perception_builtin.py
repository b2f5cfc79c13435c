"""Builtin segmenter on synthetic frames: clicks seed it, it tracks a moving sock through an occluder."""

import numpy as np
import pytest

from console.errors import UserError
from console.perception.builtin import BuiltinSegmenter
from console.perception.evaluation import evaluate_episode, interior_point, iou
from console.perception.oracle import oracle_masks
from console.perception.prompts import PromptSet
from console.perception.segmenter import make_segmenter

SOCK, SKIN, ARM = (0.15, 0.25, 0.75), (0.86, 0.74, 0.62), (0.80, 0.80, 0.82)


def synthetic_frame(t: int, n: int = 40, w: int = 128, distractor: bool = False):
    """Checker background, shaded foot, a sock sliding onto it, an arm bar sweeping over the sock.

    Returns (rgb (H, W, 3) uint8, object_ids (H, W) uint8) like the renderer.
    """
    h = w * 3 // 4
    s = w / 128
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.where((((xx // (8 * s)) + (yy // (8 * s))) % 2)[..., None] > 0, [0.62, 0.62, 0.60], [0.45, 0.45, 0.44])
    ids = np.zeros((h, w), np.uint8)
    if distractor:  # a sock-coloured patch on the wall, away from the sock's path
        patch = ((xx - 25 * s) ** 2 + (yy - 15 * s) ** 2) < (9 * s) ** 2
        img[patch] = SOCK
    foot = ((xx - 80 * s) / (30 * s)) ** 2 + ((yy - 55 * s) / (14 * s)) ** 2 < 1
    shade = 0.5 + 0.5 * np.clip(1 - ((xx - 70 * s) / (40 * s)) ** 2, 0, 1)
    img = np.where(foot[..., None], np.array(SKIN) * shade[..., None], img)
    ids[foot] = 1
    f = t / (n - 1)
    cx = (30 + 45 * f) * s
    sock = ((xx - cx) / (14 * s)) ** 2 + ((yy - 55 * s) / (12 * s)) ** 2 < 1
    sshade = 0.4 + 0.6 * np.clip(1 - ((yy - 45 * s) / (20 * s)) ** 2, 0, 1)
    img = np.where(sock[..., None], np.array(SOCK) * sshade[..., None], img)
    ids[sock] = 2
    arm_y = (20 + 50 * abs(np.sin(f * 3))) * s
    arm = (np.abs(yy - arm_y) < 5 * s) & (np.abs(xx - cx - 5 * s) < 25 * s)
    img = np.where(arm[..., None], ARM, img)
    ids[arm] = 3
    return (np.clip(img, 0, 1) * 255).astype(np.uint8), ids


def synthetic_episode(n: int = 40, **kw):
    return [synthetic_frame(t, n, **kw) for t in range(n)]


def test_tracks_sock_and_foot_through_the_arm_with_few_clicks():
    result = evaluate_episode(BuiltinSegmenter(), synthetic_episode(40))
    clicks = result.prompts.to_json()
    assert all(sum(r[2] for r in clicks[o]) <= 2 and sum(1 - r[2] for r in clicks[o]) <= 1 for o in clicks)
    assert result.per_frame.shape == (40, 2)
    assert result.mean >= 0.93, result.per_object
    assert result.worst >= 0.75  # no frame where tracking is lost


def test_before_a_prompt_masks_are_empty_and_reset_forgets():
    rgb, ids = synthetic_frame(0)
    seg = make_segmenter("builtin")
    assert not seg.track(rgb).masks.any()
    prompts = PromptSet(rgb.shape[:2]).add("sock", *interior_point(ids == 2))
    masks = seg.set_prompts(rgb, prompts)
    assert masks.visible.tolist() == [True, False] and not masks.masks[1].any()
    assert iou(masks.masks[0], ids == 2) > 0.95
    seg.reset()
    assert not seg.track(rgb).masks.any()
    with pytest.raises(UserError, match="clicked on a 64x48 image"):
        seg.set_prompts(rgb, PromptSet((48, 64)).add("sock", 1, 1))


def test_negative_click_removes_a_lookalike_region():
    rgb, ids = synthetic_frame(0, distractor=True)
    truth = oracle_masks(ids)
    seg = BuiltinSegmenter()
    # the sock patch on the wall is not connected to the sock, so one click already excludes it
    p = PromptSet(rgb.shape[:2]).add("sock", *interior_point(truth[0]))
    assert iou(seg.set_prompts(rgb, p).masks[0], truth[0]) > 0.95
    # clicking the patch too (a mistake) spills; a negative click on it takes it out again
    spill = p.add("sock", 25.5, 15.5)
    assert iou(seg.set_prompts(rgb, spill).masks[0], truth[0]) < 0.8
    fixed = spill.undo("sock").add("sock", 25.5, 15.5, positive=False)
    assert iou(seg.set_prompts(rgb, fixed).masks[0], truth[0]) > 0.95
    # tracking on: the patch stays out
    for t in range(1, 8):
        rgb, ids = synthetic_frame(t, distractor=True)
        assert iou(seg.track(rgb).masks[0], ids == 2) > 0.9


def test_bad_config_is_a_user_error():
    with pytest.raises(UserError, match="has no option 'bogus'"):
        make_segmenter("builtin", bogus=1)
    with pytest.raises(UserError, match="unknown segmenter 'magic'"):
        make_segmenter("magic")


def test_a_box_limits_the_object_to_it():
    rgb, ids = synthetic_frame(0, distractor=True)
    seg = BuiltinSegmenter()
    # two positive clicks, one on the wall patch, but a box around the sock only
    p = PromptSet(rgb.shape[:2]).add("sock", *interior_point(ids == 2)).add("sock", 25.5, 15.5)
    ys, xs = np.nonzero(ids == 2)
    boxed = p.with_box("sock", (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1))
    assert iou(seg.set_prompts(rgb, p).masks[0], ids == 2) < 0.8
    assert iou(seg.set_prompts(rgb, boxed).masks[0], ids == 2) > 0.95
