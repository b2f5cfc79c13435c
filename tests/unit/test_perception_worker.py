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
