"""Tiny random SAM2 and Depth Anything, saved and loaded back offline through the users' code path."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # before transformers is imported: never reach the hub

import json  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from console.errors import UserError  # noqa: E402
from console.perception.depth import make_depth  # noqa: E402
from console.perception.pipeline import PerceptionPipeline  # noqa: E402
from console.perception.prompts import PromptSet  # noqa: E402
from console.perception.segmenter import make_segmenter  # noqa: E402
from console.perception.tiny import save_tiny_dam, save_tiny_sam2  # noqa: E402
from tests.unit.test_perception_builtin import synthetic_frame  # noqa: E402


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("models")
    return save_tiny_sam2(root / "sam2", image_size=128), save_tiny_dam(root / "dam")


def prompts_for(shape):
    return PromptSet(shape[:2]).add("sock", 30, 55).add("sock", 10, 10, positive=False).add("foot", 80, 55)


def test_sam2_and_dam_stream_two_objects(models):
    sam2_dir, dam_dir = models
    pipe = PerceptionPipeline(make_segmenter("sam2", model=str(sam2_dir), device="cpu"),
                              make_depth("dam", model=str(dam_dir), input_size=126, device="cpu"))
    seg = pipe.segmenter
    assert seg.image_size == 128 and seg.device.type == "cpu"
    rgb, _ = synthetic_frame(0, w=160)  # 160x120: not the model's square size
    assert not pipe.step(rgb).masks.any()  # no click yet: the model is not called
    assert seg.session is None
    pipe.set_prompts(prompts_for(rgb.shape))
    for t in range(6):
        rgb, _ = synthetic_frame(t, w=160)
        res = pipe.step(rgb)
        assert res.error is None and res.prompted
        assert res.masks.shape == (2, 120, 160) and res.masks.dtype == bool
        assert res.depth.shape == (120, 160) and res.depth.dtype == np.float32
        assert 0.0 <= res.depth.min() and res.depth.max() <= 1.0
        assert res.masked_depth.shape == (2, 120, 160)
    assert seg.session.obj_ids == [1, 2] and seg.t == 6
    # both objects were prompted on frame 0 in one call: both have a conditioning output there
    assert all(0 in seg.session.output_dict_per_obj[i]["cond_frame_outputs"] for i in (0, 1))
    # a correction of one object mid-stream becomes a new conditioning frame for that object only
    pipe.set_prompts(prompts_for(rgb.shape).add("foot", 90, 60))
    pipe.step(rgb)
    assert 6 in seg.session.output_dict_per_obj[1]["cond_frame_outputs"]
    assert 6 not in seg.session.output_dict_per_obj[0]["cond_frame_outputs"]
    # a box prompt goes in as two corner points labelled 2 and 3 before the clicks
    pipe.set_prompts(prompts_for(rgb.shape).with_box("sock", (10, 30, 60, 80)))
    assert pipe.step(rgb).error is None
    labels = seg.session.point_inputs_per_obj[0][seg.t - 1]["point_labels"]
    assert labels.tolist() == [[[2, 3, 1, 0]]]
    # clearing one object starts a new session with the other alone
    pipe.set_prompts(prompts_for(rgb.shape).clear("foot"))
    res = pipe.step(rgb)
    assert seg.session.obj_ids == [1] and not res.masks[1].any() and seg.t == 1


def test_sam2_memory_stays_flat_over_100_frames(models):
    seg = make_segmenter("sam2", model=str(models[0]), device="cpu", keep_last=16)
    rgb, _ = synthetic_frame(0)
    seg.set_prompts(rgb, prompts_for(rgb.shape))
    sizes = []
    for t in range(1, 101):
        rgb, _ = synthetic_frame(t % 40)
        seg.track(rgb)
        s = seg.session
        sizes.append((len(s.processed_frames), max(len(o["non_cond_frame_outputs"]) for o in s.output_dict_per_obj.values()),
                      max(len(f) for f in s.frames_tracked_per_obj.values())))
    assert seg.t == 101
    assert max(x[0] for x in sizes) == 1  # only the current frame is stored
    assert sizes[-1] == sizes[30] and max(x[1] for x in sizes) <= 17 and max(x[2] for x in sizes) <= 17


def test_loading_errors_are_one_line_user_errors(models, tmp_path):
    sam2_dir, dam_dir = models
    cases = [
        (lambda: make_segmenter("sam2", model=str(tmp_path / "nope")), "SAM2 video model folder not found"),
        (lambda: make_segmenter("sam2", model=str(dam_dir)), "holds a 'depth_anything' model, expected SAM2"),
        (lambda: make_depth("dam", model=str(sam2_dir)), "holds a 'sam2_video' model, expected Depth Anything"),
        (lambda: make_segmenter("sam2", model="nobody/no-such-model"), "cannot load SAM2 video model"),
    ]
    empty = tmp_path / "empty"
    empty.mkdir()
    cases.append((lambda: make_depth("dam", model=str(empty)), "has no config.json"))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.json").write_text(json.dumps({"model_type": "sam2_video"}))
    cases.append((lambda: make_segmenter("sam2", model=str(broken)), "cannot load SAM2 video model"))
    for build, message in cases:
        with pytest.raises(UserError, match=message) as err:
            build()
        assert "\n" not in str(err.value)
