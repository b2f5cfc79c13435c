"""Builtin segmenter against the oracle on whole scripted-expert episodes rendered by the simulator."""

import numpy as np
import pytest

from benchmarks.perception import sim_episode
from console.perception.builtin import BuiltinSegmenter
from console.perception.depth import SimDepth
from console.perception.evaluation import auto_prompt, evaluate_episode
from console.perception.oracle import oracle_masks
from console.perception.pipeline import PerceptionPipeline
from console.robot.state import Phase, SceneTruth
from console.sim.variation import NOMINAL


@pytest.fixture(scope="module")
def model():
    from console.robot.model import RobotModel

    return RobotModel.load()


def builtin_iou(model, background, variation=None):
    frames = sim_episode(background, 128, model=model, variation=variation)
    result = evaluate_episode(BuiltinSegmenter(), [(rgb, ids) for rgb, ids, _ in frames])
    for rows in result.prompts.to_json().values():  # at most 2 positive + 1 negative clicks per object
        assert sum(r[2] for r in rows) <= 2 and sum(1 - r[2] for r in rows) <= 1
    assert result.prompt_frame < 30  # the operator clicks early: both objects are in view within 1.5 s
    assert result.per_frame.shape == (len(frames) - result.prompt_frame, 2)
    return result


def test_builtin_follows_the_oracle_on_the_known_background(model):
    """A varied trial: the camera's exposure and sensor noise, the foot placed a little elsewhere."""
    result = builtin_iou(model, "known")
    assert result.mean >= 0.90, result.per_object


def test_builtin_follows_the_oracle_on_unknown_backgrounds(model):
    """Sock-coloured stripes (unknown_3) and skin-coloured noise (unknown_4) touch the objects: the two
    hardest kinds; ``bench perception`` reports all six. The nominal trial, so that only the background
    differs from what the threshold was set on (the known-background test covers a varied trial)."""
    means = {name: builtin_iou(model, name, NOMINAL).mean for name in ("unknown_3", "unknown_4")}
    assert np.mean(list(means.values())) >= 0.85, means
    assert min(means.values()) >= 0.75, means  # tracking is not lost for good on either


def test_pipeline_on_sim_frames_gives_masked_relative_inverse_depth(model):
    frames = sim_episode("known", 128, ticks=30, model=model)
    pipe = PerceptionPipeline(BuiltinSegmenter(), SimDepth())
    rgb, ids, depth = frames[0]
    prompts, _ = auto_prompt(BuiltinSegmenter(), rgb, oracle_masks(ids))
    pipe.set_prompts(prompts)
    for rgb, ids, depth in frames:
        truth = SceneTruth(ids, Phase.APPROACH, 0.0, None, False, False, depth)
        res = pipe.step(rgb, truth)
        assert res.error is None and res.prompted
        assert res.depth.shape == ids.shape and 0.0 <= res.depth.min() and res.depth.max() == 1.0
        # the objects in the hands are nearer than the background behind them: larger inverse depth
        obj, bg = res.depth[(ids == 2) | (ids == 1)], res.depth[(ids == 0) & (depth > 0)]
        assert np.median(obj) > np.median(bg)
        np.testing.assert_array_equal(res.masked_depth, res.masks * res.depth[None])


def test_an_operator_clicks_again_when_the_mask_misses_the_object(model):
    """A real miss: on this trial's first frame the builtin segmenter grows the foot's clicks into a sliver
    (IoU 0.15). The click is not kept, so the foot is clicked again on a later frame, until its mask
    covers it; demos and builtin evaluations used to keep such a sliver for a whole episode."""
    from console.perception.evaluation import click_new_objects, iou
    from console.perception.segmenter import make_segmenter
    from console.sim.evaluate import observe
    from console.sim.scene import SceneCondition
    from console.sim.world import DressingWorld

    world = DressingWorld(model)
    step = world.reset(SceneCondition(foot_length_cm=19.0, foot_angle_deg=30.0), 3)
    make = lambda: make_segmenter("builtin")  # noqa: E731
    obs = observe(world, step, 128)
    truth = oracle_masks(obs.object_ids)
    kept = click_new_objects(make, obs.rgb, truth, None, accept_iou=0.0)
    assert iou(make().set_prompts(obs.rgb, kept).masks[1], truth[1]) < 0.3  # the sliver, had it been kept
    assert click_new_objects(make, obs.rgb, truth, None) is None  # not kept: nothing clicked on this frame
    for _ in range(30):  # the next frames: clicked once the mask it gives is right
        step = world.step(step.q)
        obs = observe(world, step, 128)
        truth = oracle_masks(obs.object_ids)
        prompts = click_new_objects(make, obs.rgb, truth, None)
        if prompts is not None and not prompts.get("foot").empty:
            break
    assert prompts is not None and not prompts.get("foot").empty
    assert iou(make().set_prompts(obs.rgb, prompts).masks[1], truth[1]) >= 0.7
