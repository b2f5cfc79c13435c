"""PerceptionPipeline: prompts from another thread, empty masks before prompting, errors never raise."""

import threading

import numpy as np

from console.perception.builtin import BuiltinSegmenter
from console.perception.depth import SimDepth, relative_inverse_depth
from console.perception.evaluation import interior_point, iou
from console.perception.oracle import OracleSegmenter, oracle_masks
from console.perception.pipeline import PerceptionPipeline
from console.perception.prompts import PromptSet
from console.robot.state import Phase, SceneTruth
from tests.unit.test_perception_builtin import synthetic_frame


def truth_of(ids, depth):
    return SceneTruth(object_ids=ids, phase=Phase.APPROACH, progress=0.0, failure=None, insert_success=False,
                      dress_success=False, depth_m=depth)


def depth_for(ids):
    return np.where(ids > 0, 0.5, 1.5).astype(np.float32)


def test_prompts_set_from_another_thread_apply_on_the_next_step():
    pipe = PerceptionPipeline(BuiltinSegmenter(), SimDepth())
    rgb, ids = synthetic_frame(0)
    first = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert first.error is None and not first.prompted and first.prompts is None
    assert first.masks.shape == (2, 96, 128) and not first.masks.any() and not first.masked_depth.any()
    np.testing.assert_array_equal(first.depth, relative_inverse_depth(depth_for(ids)))
    truth = oracle_masks(ids)
    prompts = PromptSet(rgb.shape[:2]).add("sock", *interior_point(truth[0])).add("foot", *interior_point(truth[1]))
    ui = threading.Thread(target=pipe.set_prompts, args=(prompts,))
    ui.start()
    ui.join()
    assert pipe.prompts == prompts
    res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert res.prompted and res.error is None and res.frame_index == 1 and res.prompts == prompts
    assert iou(res.masks[0], truth[0]) > 0.9 and iou(res.masks[1], truth[1]) > 0.9
    np.testing.assert_array_equal(res.masked_depth, res.masks * res.depth[None])
    assert res.latency_ms >= res.segment_ms + res.depth_ms > 0
    for t in range(1, 5):
        rgb, ids = synthetic_frame(t)
        res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
        assert res.prompted and iou(res.masks[0], ids == 2) > 0.9
    pipe.clear_prompts()
    res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert not res.prompted and not res.masks.any() and pipe.prompts is None


class Exploding(BuiltinSegmenter):
    def track(self, frame_rgb, truth=None):
        raise RuntimeError("tracker fell over")


def test_backend_failures_become_error_text_not_exceptions():
    rgb, ids = synthetic_frame(0)
    pipe = PerceptionPipeline(Exploding(), SimDepth())
    pipe.set_prompts(PromptSet(rgb.shape[:2]).add("sock", *interior_point(ids == 2)).add("foot", 80, 55))
    assert pipe.step(rgb, truth_of(ids, depth_for(ids))).error is None  # the prompt frame works
    res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert res.error == "builtin: tracker fell over" and not res.masks.any() and not res.prompted
    # no truth: the sim depth backend cannot work; masks still come
    pipe = PerceptionPipeline(BuiltinSegmenter(), SimDepth())
    pipe.set_prompts(PromptSet(rgb.shape[:2]).add("sock", *interior_point(ids == 2)))
    res = pipe.step(rgb)
    assert res.error.startswith("depth sim: the sim depth backend needs") and res.masks[0].any() and res.prompted
    assert not res.depth.any()
    bad = pipe.step(np.zeros((4, 4), np.uint8))
    assert bad.error.startswith("camera: expected an (H, W, 3) RGB frame")
    # prompts for another image size: reported, tracking stops instead of using stale prompts
    pipe.set_prompts(PromptSet((48, 64)).add("sock", 1, 1))
    res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert "clicked on a 64x48 image" in res.error and not res.prompted


def test_oracle_needs_no_clicks_but_needs_truth():
    rgb, ids = synthetic_frame(3)
    pipe = PerceptionPipeline(OracleSegmenter(), SimDepth())
    res = pipe.step(rgb, truth_of(ids, depth_for(ids)))
    assert res.prompted and res.error is None
    np.testing.assert_array_equal(res.masks, oracle_masks(ids))
    res = pipe.step(rgb)
    assert "needs the simulator's object ids" in res.error and not res.masks.any()
