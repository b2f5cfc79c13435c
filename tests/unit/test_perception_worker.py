"""The perception worker: latest frame wins, offers never block, the rate follows a fake clock."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from console.perception.builtin import BuiltinSegmenter
from console.perception.depth import make_depth
from console.perception.pipeline import PerceptionPipeline
from console.perception.worker import PerceptionWorker


class Gate(BuiltinSegmenter):
    """The builtin segmenter, each frame held until the test opens the gate."""

    def __init__(self):
        super().__init__()
        self.gate, self.seen = threading.Semaphore(0), []

    def track(self, frame_rgb, truth=None):
        self.seen.append(int(frame_rgb[0, 0, 0]))
        assert self.gate.acquire(timeout=30)
        return super().track(frame_rgb, truth)

    @property
    def needs_prompts(self):
        return False


def frame(k: int) -> np.ndarray:
    return np.full((24, 32, 3), k, np.uint8)


def test_offers_never_wait_and_the_latest_frame_wins():
    seg = Gate()
    worker = PerceptionWorker(PerceptionPipeline(seg, make_depth("sim")))
    worker.start()
    try:
        worker.offer(frame(1), None, 1.0)
        while not seg.seen:
            threading.Event().wait(0.005)
        for k in (2, 3, 4):  # frame 1 is still being perceived: these return at once, only 4 survives
            worker.offer(frame(k), None, float(k))
        seg.gate.release()
        seg.gate.release()
        while worker.latest() is None or worker.latest().frame_t != 4.0:
            threading.Event().wait(0.005)
        assert seg.seen == [1, 4]
        assert worker.latest().result.frame_index == 1 and worker.latest().rgb[0, 0, 0] == 4
    finally:
        seg.gate.release()
        assert worker.stop(timeout=10)


def test_the_rate_is_the_recent_period_and_falls_when_perception_stalls():
    now = [0.0]
    worker = PerceptionWorker(PerceptionPipeline(BuiltinSegmenter(), make_depth("sim")), inline=True,
                              clock=lambda: now[0])
    assert worker.rate_hz() == 0.0
    for k in range(10):
        now[0] = k * 0.1
        worker.offer(frame(k), None, now[0])
    assert worker.rate_hz() == pytest.approx(10.0)
    assert worker.rate_hz(now=0.9 + 0.5) == pytest.approx(2.0)  # 0.5 s of silence
    assert worker.rate_hz(now=10.9) == pytest.approx(0.1)  # a stalled segmenter: 10 s of silence
    worker.offer(worker.latest().rgb, None, 10.0)  # the same frame object again is not perceived twice
    assert worker.latest().frame_t == pytest.approx(0.9)


def test_the_loop_hands_its_frame_to_the_worker_after_the_tick():
    """Started mid-tick, the worker's Python competed with the policy for the interpreter lock: the
    camera feed gives the frame over only at ``hand_over`` (end of tick); an inline worker perceives it
    in ``update``, before the tick's mode reads it."""
    import time

    from console.control.camera_feed import CameraFeed
    from console.robot.model import RobotModel
    from console.robot.state import RobotState
    from console.sim.robot import SimRobot

    model = RobotModel.load()
    robot = SimRobot(model, render=False)
    z = np.zeros(model.n)
    seg = Gate()
    worker = PerceptionWorker(PerceptionPipeline(seg, make_depth("sim")))
    worker.start()
    try:
        feed = CameraFeed(robot, worker)
        feed.update(RobotState(1.0, z, z, z, np.zeros(2), frame(7)), needed=True)
        time.sleep(0.3)  # a worker offered the frame would have started on it by now
        assert seg.seen == [] and not worker.busy
        feed.hand_over()
        seg.gate.release()
        deadline = time.monotonic() + 30
        while worker.latest() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert seg.seen == [7] and worker.latest().frame_t == 1.0
        feed.hand_over()  # nothing new: not offered again
    finally:
        worker.stop()

    inline_seg = Gate()
    inline_seg.gate.release()
    inline = PerceptionWorker(PerceptionPipeline(inline_seg, make_depth("sim")), inline=True)
    feed = CameraFeed(robot, inline)
    feed.update(RobotState(2.0, z, z, z, np.zeros(2), frame(9)), needed=True)
    assert inline_seg.seen == [9] and feed.seen is not None and feed.seen.frame_t == 2.0
