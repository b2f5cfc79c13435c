"""OpenCV camera backend: plays a generated video file like a live camera (paced, looping, staleness)."""

import time

import cv2
import numpy as np
import pytest

from console.errors import UserError
from console.perception.camera import open_camera, parse_source


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """Ten 64x48 MJPG frames whose red level encodes the frame number (MJPG needs no ffmpeg codec)."""
    path = tmp_path_factory.mktemp("video") / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 20, (64, 48))
    assert writer.isOpened()
    for i in range(10):
        bgr = np.zeros((48, 64, 3), np.uint8)
        bgr[..., 2] = 20 + 20 * i
        writer.write(bgr)
    writer.release()
    return path


def wait_for(pred, timeout=3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.01)
    return False


def test_video_file_plays_in_rgb_at_its_frame_rate_and_loops(video):
    with open_camera(str(video), loop=True) as cam:
        assert cam.fps == pytest.approx(20.0)
        assert cam.wait_new(2.0)
        frame = cam.read_latest(max_age_ms=1000)
        assert frame.rgb.shape == (48, 64, 3) and frame.rgb.dtype == np.uint8
        red = int(frame.rgb[..., 0].mean())
        assert abs(red - (20 + 20 * (frame.index % 10))) <= 6 and frame.rgb[..., 2].mean() < 8  # RGB order
        t0 = time.monotonic()
        assert wait_for(lambda: cam.frames_read >= 15)  # more than the file holds: it looped
        assert time.monotonic() - t0 > 0.2  # paced at ~20 fps, not as fast as the disk
        assert not cam.ended


def test_a_finished_file_goes_stale(video):
    with open_camera(str(video), fps=500) as cam:
        assert wait_for(lambda: cam.ended)
        assert cam.frames_read == 10
        assert cam.read_latest(max_age_ms=5000).index == 9
        time.sleep(0.05)
        assert cam.read_latest(max_age_ms=10) is None


def test_bad_sources_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="not found"):
        open_camera(str(tmp_path / "missing.avi"))
    bad = tmp_path / "bad.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(UserError, match="cannot open camera"):
        open_camera(str(bad))
    assert parse_source("0") == 0 and parse_source("rtsp://cam/1") == "rtsp://cam/1"
