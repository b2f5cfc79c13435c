"""``bench ros``: state-to-command latency through each ROS transport on loopback, and the loop's tick on ROS.

A stand-in robot (benchmarks/ros_peer.py, a child process) publishes joint states at 100 Hz stamped
with its monotonic clock. Latency: this process answers each joint state at once with a command
whose header echoes the state's stamp, through the real transport and message conversion; the peer
notes the arrival time minus the stamp, so the number spans both directions (robot -> console ->
robot). Tick: a ControlLoop on RosRobot over each transport at 20 Hz while jogging (teleop IK each
tick, no perception worker), ``timer.stats`` as in ``bench loop``.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.ros_peer import LOOPBACK_DDS, start_peer
from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.recorder import Recorder
from console.control.roles import Roles
from console.control.safety import SafetyConfig, SafetySupervisor
from console.robot.ik import DualArmIK
from console.robot.model import RobotModel
from console.robot.ros.messages import Header, JointState, JointTrajectory, JointTrajectoryPoint
from console.robot.ros.profile import load_profile
from console.robot.ros.robot import RosRobot
from console.robot.ros.transport import make_transport
from console.robot.teleop import JogCommand, Pattern, TeleopMapper

TRANSPORTS = ("rosbridge", "dds")


def _echo_latencies(transport: str, url: str, seconds: float, peer) -> list[float]:
    """Answer every joint state with a command echoing its stamp; the peer's measured latencies (ms)."""
    profile = load_profile("torobo")
    body = profile.groups[0]
    link = make_transport(transport, url)
    link.connect(profile.safety.connect_timeout_s)
    link.advertise(body.topic)
    positions: dict[str, float] = {}

    def answer(msg: JointState) -> None:
        if not positions:
            positions.update(zip(msg.name, msg.position, strict=False))
        point = JointTrajectoryPoint(tuple(positions[j] for j in body.joints), 1.0 / profile.command_rate_hz)
        link.publish(body.topic, JointTrajectory(Header(msg.header.stamp), body.joints, (point,)))

    link.subscribe(profile.joint_states, answer)
    time.sleep(1.0 + seconds)  # discovery / subscription settle, then the measured window
    link.close()
    time.sleep(0.2)
    values = peer.status()["latencies_ms"]
    return values[len(values) // 10:]  # the first 10 % include start-up


def _tick_stats(transport: str, url: str, model: RobotModel, seconds: float, data: Path):
    profile = load_profile("torobo")
    robot = RosRobot(model, profile, make_transport(transport, url)).connect()
    safety = SafetySupervisor(model, SafetyConfig(), 1.0 / 20.0)
    loop = ControlLoop(robot, model, safety, TeleopMapper(model, DualArmIK(model)), Roles(),
                       Recorder(data, list(model.joint_names)))
    loop.start()
    try:
        time.sleep(1.0)
        loop.timer.reset_window()
        t_end, sign = time.monotonic() + seconds, 1.0
        while time.monotonic() < t_end:
            sign = -sign if int(time.monotonic() * 0.5) % 2 else sign
            loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002 * sign])), Pattern.PARALLEL))
            time.sleep(0.05)
        stats, fault = loop.timer.stats(), loop.fault
    finally:
        loop.post(I.Stop(None, "bench done"))
        loop.stop()
        robot.close()
    return stats, fault


def _p(values, q) -> float | None:
    return round(float(np.percentile(values, q)), 3) if len(values) else None


def run(args) -> dict:
    seconds = float(getattr(args, "seconds", 10.0))
    os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK_DDS)
    model = RobotModel.load()
    q0 = dict(zip(model.joint_names, model.pose("dressing_home").tolist(), strict=True))
    out: dict = {}
    ticks = []
    with tempfile.TemporaryDirectory() as tmp:
        for transport in TRANSPORTS:
            peer = start_peer(transport, q0, Path(tmp) / "peers", lifetime_s=4 * seconds + 60)
            try:
                lat = _echo_latencies(transport, peer.url, seconds, peer)
                out[f"{transport}_state_to_command_median_ms"] = _p(lat, 50)
                out[f"{transport}_state_to_command_p99_ms"] = _p(lat, 99)
                out[f"{transport}_samples"] = len(lat)
                stats, fault = _tick_stats(transport, peer.url, model, seconds, Path(tmp) / transport)
                out[f"{transport}_tick_p99_ms"] = round(stats.tick_p99_ms, 3)
                out[f"{transport}_tick_median_ms"] = round(stats.tick_median_ms, 3)
                out[f"{transport}_loop_rate_hz"] = round(stats.rate_hz, 3)
                out[f"{transport}_sections_p99_ms"] = {k: round(v, 3) for k, v in stats.sections_p99_ms.items()}
                out[f"{transport}_fault"] = str(fault) if fault is not None else None
                ticks.append(stats.tick_p99_ms)
            finally:
                peer.kill()
    out["tick_p99_ms"] = round(max(ticks), 3)  # the worse of the two transports
    return out
