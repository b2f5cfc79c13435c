"""``serve --camera FILE``: perception runs on an OpenCV camera (here a video file) next to the sim robot."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from benchmarks.stream import ViewerClient  # noqa: E402
from console.errors import UserError  # noqa: E402
from console.perception.prompts import PromptSet  # noqa: E402

pytest.importorskip("transformers")


def write_video(path, frames=20, size=(160, 120)):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 20.0, size)
    w, h = size
    for k in range(frames):
        img = np.full((h, w, 3), (40, 90, 40), np.uint8)
        cv2.circle(img, (40 + k, 60), 18, (40, 40, 220), -1)  # a red "sock" (BGR) drifting right
        cv2.rectangle(img, (100, 30), (140, 100), (120, 180, 230), -1)  # a skin-coloured "foot"
        writer.write(img)
    writer.release()
    return path


def test_console_runs_perception_on_a_video_camera(console_factory, tmp_path, request):
    from console.perception.tiny import save_tiny_dam

    video = write_video(tmp_path / "camera.avi")
    dam = save_tiny_dam(tmp_path / "dam")
    app = console_factory(camera=str(video), depth="dam", dam_model=str(dam), segmenter="builtin")
    assert app.camera_size == (160, 120)
    viewer = ViewerClient(app.port)  # the console perceives only while someone looks
    request.addfinalizer(viewer.close)
    deadline = time.monotonic() + 30
    while app.loop.bus.latest() is None or app.loop.bus.latest().perception.rgb is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert app.loop.bus.latest().perception.rgb.shape == (120, 160, 3)
    prompts = PromptSet((120, 160)).add("sock", 40, 60).add("foot", 120, 65)
    assert app.set_prompts(None, None, prompts)
    deadline = time.monotonic() + 30
    while True:
        p = app.loop.bus.latest().perception
        if p.masks is not None and p.masks[0].any() and p.masks[1].any():
            break
        assert time.monotonic() < deadline, p.error
        time.sleep(0.05)
    assert p.depth.shape == (120, 160) and p.error is None


def test_camera_needs_a_real_depth_backend(console_factory, tmp_path):
    video = write_video(tmp_path / "camera.avi", frames=3)
    with pytest.raises(UserError, match="--depth dam"):
        console_factory(camera=str(video))
