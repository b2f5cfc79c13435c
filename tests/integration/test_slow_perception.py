"""A segmenter that blocks never stalls the tick: teleop moves, STOP holds on the next tick, a run is refused.

The segmenter here waits on an event the test controls (a stand-in for a real-size SAM2 on a CPU,
which takes seconds per frame); perception runs in its real worker thread. The loop is stepped by
hand with a fake clock, so everything is counted in ticks, never timed.
"""

from __future__ import annotations

import dataclasses
import re
import threading
import time

import numpy as np
import pytest

from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.recorder import Recorder
from console.control.roles import Roles
from console.control.safety import SafetyConfig, SafetySupervisor
from console.control.settings import LoopConfig
from console.control.snapshot import Mode
from console.perception.depth import make_depth
from console.perception.oracle import OracleSegmenter
from console.perception.pipeline import PerceptionPipeline
from console.perception.segmenter import make_segmenter
from console.perception.worker import PerceptionWorker
from console.robot.ik import DualArmIK
from console.robot.state import Phase, SceneTruth
from console.robot.teleop import TeleopMapper
from console.sim.robot import SimRobot
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld
from tests.integration.conftest import ScriptedPolicy, jog, prompt_both


class BlockedSegmenter(OracleSegmenter):
    """The oracle, but each frame waits until the test releases it."""

    def __init__(self):
        super().__init__()
        self.release = threading.Event()
        self.entered = threading.Event()

    def track(self, frame_rgb, truth=None):
        self.entered.set()
        assert self.release.wait(30), "the test never released the segmenter"
        return super().track(frame_rgb, truth)


class FakeClock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


@pytest.fixture
def slow_loop(robot_model, tmp_path):
    world = DressingWorld(robot_model, SceneCondition(), seed=0)
    robot = SimRobot(robot_model, world=world, camera_size=(64, 48))
    segmenter = BlockedSegmenter()
    clock = FakeClock()
    worker = PerceptionWorker(PerceptionPipeline(segmenter, make_depth("sim")), clock=clock)
    safety = dataclasses.replace(SafetyConfig(), overrun_ticks=1000.0)
    loop = ControlLoop(robot, robot_model, SafetySupervisor(robot_model, safety, 0.05),
                       TeleopMapper(robot_model, DualArmIK(robot_model)), Roles(),
                       Recorder(tmp_path / "sessions", list(robot_model.joint_names)), perception=worker,
                       policy=ScriptedPolicy(lambda k, q: q), image_size=(48, 64), config=LoopConfig(), clock=clock)
    worker.start()
    yield loop, segmenter, clock
    segmenter.release.set()
    worker.stop()
    robot.close()


def step(loop, clock):
    clock.t += loop.dt
    return loop.step()


def test_ticks_teleop_and_stop_go_on_while_perception_is_busy(slow_loop):
    loop, segmenter, clock = slow_loop
    first = step(loop, clock)
    while not segmenter.entered.is_set():  # the sim camera's first frame reaches the blocked segmenter
        snap = step(loop, clock)
        assert snap.tick < 2000, "the segmenter never got a frame"
        segmenter.entered.wait(0.01)
    assert loop.perception.busy
    tip0 = loop.model.thumb_tips(loop.bus.latest().q)[0]
    for _ in range(20):
        jog(loop, (0.0, 0.0, 0.004), hand="left")
        snap = step(loop, clock)
    assert snap.mode == Mode.TELEOP and snap.tick - first.tick >= 20
    assert snap.perception.frame_index == -1 and loop.perception.busy, "perception is still on its first frame"
    assert loop.model.thumb_tips(snap.q)[0][2] - tip0[2] > 0.02, "teleop moved the left hand up meanwhile"
    loop.post(I.Stop(None, "STOP pressed"))
    snap = step(loop, clock)
    assert snap.mode == Mode.HOLD and loop.tick_log[-1].held
    stop = next(r for r in reversed(loop.tick_log) if r.event == "Stop")
    assert stop.tick == snap.tick, "the stop was served on the very next tick"
    segmenter.release.set()
    while loop.bus.latest().perception.frame_index < 0:  # once released, results flow again
        step(loop, clock)
        assert loop.tick < 5000
        threading.Event().wait(0.01)


def test_an_autonomous_start_waits_for_perception_as_fast_as_the_policy_needs(robot_model, tmp_path):
    """Frames are perceived at 2 Hz, then at 20 Hz (fake clock for the loop and the worker, inline worker,
    frames handed over by the test, stamped on the robot's clock and perceived without error)."""
    clock = FakeClock()
    robot = SimRobot(robot_model, world=DressingWorld(robot_model, SceneCondition(), seed=0), camera_size=(64, 48),
                     render=False)  # no camera thread: only the frames below reach perception
    worker = PerceptionWorker(PerceptionPipeline(make_segmenter("builtin"), make_depth("sim")), inline=True,
                              clock=clock)
    loop = ControlLoop(robot, robot_model, SafetySupervisor(robot_model, SafetyConfig(overrun_ticks=1000.0), 0.05),
                       TeleopMapper(robot_model, DualArmIK(robot_model)), Roles(),
                       Recorder(tmp_path / "sessions", list(robot_model.joint_names)), perception=worker,
                       policy=ScriptedPolicy(lambda k, q: q), image_size=(48, 64), config=LoopConfig(), clock=clock)
    rng = np.random.default_rng(0)
    truth = SceneTruth(None, Phase.APPROACH, 0.0, None, False, False, depth_m=np.full((48, 64), 0.6, np.float32))

    def offer():  # the sim robot's state.t (and so a run's start) is on the monotonic clock, not the fake one
        worker.offer(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), truth, time.monotonic())

    try:
        prompt_both(loop)
        for k in range(40):  # 2 s at 20 Hz, a new frame every 10th tick
            if k % 10 == 0:
                offer()
            step(loop, clock)
        loop.post(I.StartAutonomous(None, ticks=300))
        snap = step(loop, clock)
        assert snap.mode == Mode.HOLD and not snap.autonomy.active
        assert re.search(r"perception runs at 1\.[5-9] Hz, the policy needs 15 Hz", snap.message), snap.message
        assert not loop.recorder.active and not list((tmp_path / "sessions").rglob("*.h5")), "refused: nothing written"
        for _ in range(40):  # now every tick
            offer()
            step(loop, clock)
        assert loop.perception.rate_hz() == pytest.approx(20.0, rel=0.01)
        loop.post(I.StartAutonomous(None, ticks=300))
        offer()
        assert step(loop, clock).mode == Mode.AUTONOMOUS
        offer()  # a frame captured after the start, perceived without error, keeps the run going
        snap = step(loop, clock)
        assert snap.mode == Mode.AUTONOMOUS and snap.autonomy.active, snap.message
    finally:
        robot.close()
