"""A control loop on the real sim robot, stepped synchronously by the test (no threads of our own)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.recorder import Recorder
from console.control.roles import Roles
from console.control.safety import SafetyConfig, SafetySupervisor
from console.control.settings import LoopConfig
from console.perception.depth import make_depth
from console.perception.pipeline import PerceptionPipeline
from console.perception.prompts import PromptSet
from console.perception.segmenter import make_segmenter
from console.perception.worker import PerceptionWorker
from console.policy.runner import PolicyOutput
from console.robot.ik import DualArmIK
from console.robot.teleop import JogCommand, Pattern, TeleopMapper
from console.sim.robot import SimRobot
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld


class ScriptedPolicy:
    """A stand-in policy with the runner's interface: proposes ``target(tick, q_arm)`` each step."""

    name = "scripted-test-policy"

    def __init__(self, target, delay_s: float = 0.0):
        self.target, self.delay_s, self.tick = target, delay_s, 0

    def reset(self):
        self.tick = 0

    def step(self, obs):
        if self.delay_s:
            time.sleep(self.delay_s)
        kp = np.full((2, 5, 3), 0.5, np.float32)
        out = PolicyOutput(np.asarray(self.target(self.tick, obs.q_arm), float), kp, kp, self.tick, 0.1)
        self.tick += 1
        return out


@pytest.fixture
def make_loop(robot_model, tmp_path):
    robots = []

    def make(safety: SafetyConfig | None = None, policy=None, render: bool = True, segmenter: str = "oracle",
             overrun_watchdog: bool = False):
        world = DressingWorld(robot_model, SceneCondition(), seed=0)
        robot = SimRobot(robot_model, world=world, camera_size=(64, 48), render=render)
        robots.append(robot)
        pipeline = PerceptionPipeline(make_segmenter(segmenter), make_depth("sim"))
        # Stepped by hand, ticks are as slow as the (shared) machine: only the overrun test itself
        # asks for the real overrun watchdog, and no test here depends on perception's wall-clock rate
        # (the start refusal below 15 Hz is tested with a fake clock).
        safety = safety or SafetyConfig()
        if not overrun_watchdog:
            safety = dataclasses.replace(safety, overrun_ticks=1000.0)
        safety = dataclasses.replace(safety, min_perception_hz=0.0)
        loop = ControlLoop(robot, robot_model, SafetySupervisor(robot_model, safety, 0.05),
                           TeleopMapper(robot_model, DualArmIK(robot_model)), Roles(),
                           Recorder(tmp_path / "sessions", list(robot_model.joint_names)),
                           perception=PerceptionWorker(pipeline, inline=True), policy=policy, image_size=(48, 64), config=LoopConfig())
        return loop

    yield make
    for robot in robots:
        robot.close()


def jog(loop, d, pattern=Pattern.PARALLEL, hand="both", client_id=None):
    return loop.post(I.Jog(client_id, JogCommand(hand, np.asarray(d, float)), pattern))


def prompt_both(loop, size=(48, 64)):
    prompts = PromptSet(size).add("sock", 10, 10).add("foot", 30, 30)
    loop.post(I.SetPrompts(None, prompts))


def wait_for_camera(loop, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        snap = loop.step()
        if snap.perception.rgb is not None:
            return snap
        time.sleep(0.05)
    raise AssertionError("the sim camera never delivered a frame")

