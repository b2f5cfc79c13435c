"""A stand-in Dry-AIREC for the ROS tests and ``bench ros``, run as a child process so a test can kill it.

It speaks to the console the way the real robot does, over one of two middlewares:
- ``dds``: a cyclonedds participant with ROS 2 topic and type names (``rt/...``, ``..::dds_::.._``);
- ``rosbridge``: a websocket server on 127.0.0.1 speaking the rosbridge v2 JSON protocol (ops
  advertise, unadvertise, publish, subscribe, unsubscribe, call_service -> service_response), in the
  ROS 1 spelling of rosbridge_server on Noetic, with rosapi's ``/rosapi/topic_type``.

The robot: joint states at 100 Hz following each received JointTrajectory point with a first-order
lag (tau 50 ms), a JPEG head camera at 20 Hz with its CameraInfo, the FSR analog array at 50 Hz. It
counts what it receives (commands per topic, publishers on its command topics) and writes that with
its joint angles to a JSON status file every 50 ms. It exits by itself after ``--lifetime`` seconds.
Its stamps are its monotonic clock (one clock for all processes of a Linux machine): a command whose
header stamp echoes a joint state's stamp gives the state-to-command latency (``bench ros``).

    python -m benchmarks.ros_peer dds --domain 17 --profile P --init Q.json --status S.json
    python -m benchmarks.ros_peer rosbridge --profile P --init Q.json --status S.json   # prints "PORT n"
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import math
import os
import random
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from console.robot.ros.profile import RobotProfile, load_profile

RATE_HZ = 100.0
TAU_S = 0.05
CAMERA_SIZE = (320, 240)
CAMERA_K = (250.0, 0.0, 160.0, 0.0, 250.0, 120.0, 0.0, 0.0, 1.0)


class FakeRobot:
    """Joint dynamics and counters, shared by both middlewares; ``lock`` guards everything."""

    def __init__(self, profile: RobotProfile, q0: dict[str, float], status: Path, claimed_types: dict[str, str]):
        self.profile, self.status_path = profile, status
        self.names = list(q0)
        self.q = np.array([q0[n] for n in self.names], float)
        self.target = self.q.copy()
        self.index = {n: i for i, n in enumerate(self.names)}
        self.lock = threading.Lock()
        self.commands: dict[str, int] = {g.topic.name: 0 for g in profile.groups}
        self.publishers: dict[str, int] = {g.topic.name: 0 for g in profile.groups}
        self.steps = 0
        self.types = {topic.name: topic.type for _, topic in profile.topics()} | claimed_types
        self.start = time.monotonic()
        self.camera_steps: int | None = None  # the camera stops after this many steps (None: never)
        self.latencies_ms: list[float] = []  # commands echoing a joint state's stamp: now - stamp

    def on_echo(self, stamp: float) -> None:
        if stamp > 0:
            with self.lock:
                self.latencies_ms.append((time.monotonic() - stamp) * 1e3)

    def on_command(self, topic: str, joint_names, positions) -> None:
        with self.lock:
            self.commands[topic] = self.commands.get(topic, 0) + 1
            for name, value in zip(joint_names, positions, strict=False):
                if name in self.index:
                    self.target[self.index[name]] = float(value)

    def step(self) -> np.ndarray:
        with self.lock:
            self.q += (self.target - self.q) * (1.0 - math.exp(-1.0 / (RATE_HZ * TAU_S)))
            self.steps += 1
            if self.steps % 5 == 0:
                self.write_status()
            return self.q.copy()

    def write_status(self) -> None:
        status = {"steps": self.steps, "commands": self.commands, "publishers": self.publishers,
                  "latencies_ms": self.latencies_ms[-5000:],
                  "q": dict(zip(self.names, self.q.tolist(), strict=True)),
                  "target": dict(zip(self.names, self.target.tolist(), strict=True))}
        tmp = self.status_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(status))
        os.replace(tmp, self.status_path)

    def camera_on(self, k: int) -> bool:
        return self.camera_steps is None or k < self.camera_steps

    def camera_jpeg(self, k: int) -> bytes:
        w, h = CAMERA_SIZE
        img = np.full((h, w, 3), (40, 90, 40), np.uint8)
        cv2.circle(img, (60 + (k // 10) % 100, 120), 30, (40, 40, 220), -1)  # BGR: a red sock, 10 px/s
        cv2.rectangle(img, (200, 60), (280, 200), (120, 180, 230), -1)
        return cv2.imencode(".jpg", img)[1].tobytes()

    def tactile(self) -> list[float]:
        data = [0.0] * 86
        data[self.profile.tactile.index[0]], data[self.profile.tactile.index[1]] = 1.5, 2.5
        return data


# ---- dds ------------------------------------------------------------------------------------------

def run_dds(robot: FakeRobot, domain: int, lifetime: float) -> None:
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from console.robot.ros import dds_types as D
    from console.robot.ros.dds import ros_qos

    p = robot.profile
    dp = DomainParticipant(domain)
    structs = {"sensor_msgs/JointState": D.JointState, "sensor_msgs/CompressedImage": D.CompressedImage,
               "sensor_msgs/CameraInfo": D.CameraInfo, "std_msgs/Float64MultiArray": D.Float64MultiArray,
               "sensor_msgs/Image": D.Image}

    def writer(topic, sensor=False):
        kind = robot.types.get(topic.name, topic.type)  # a claimed wrong type is what the robot offers
        return DataWriter(dp, Topic(dp, "rt" + topic.name, structs[kind]), qos=ros_qos(sensor))

    js = writer(p.joint_states)
    cam = writer(p.camera.image, sensor=True)
    info = writer(p.camera.info)
    tactile = writer(p.tactile.topic)
    readers = [(g.topic.name, DataReader(dp, Topic(dp, "rt" + g.topic.name, D.JointTrajectory), qos=ros_qos(False)))
               for g in p.groups]
    waitset = WaitSet(dp)
    for _, reader in readers:
        waitset.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))

    def take_commands() -> None:  # on arrival (a waitset), so latencies are not rounded to the 100 Hz step
        while time.monotonic() - robot.start < lifetime:
            waitset.wait(duration(milliseconds=50))
            for name, reader in readers:
                for s in reader.take(N=64):
                    if hasattr(s, "points") and s.points:
                        robot.on_command(name, s.joint_names, s.points[0].positions)
                        robot.on_echo(s.header.stamp.sec + s.header.stamp.nanosec * 1e-9)
                with robot.lock:
                    robot.publishers[name] = len(reader.get_matched_publications())

    threading.Thread(target=take_commands, daemon=True).start()
    period, next_t, k = 1.0 / RATE_HZ, time.monotonic(), 0
    while time.monotonic() - robot.start < lifetime:
        now = time.monotonic()
        header = D.Header(D.Time(int(now), int((now % 1) * 1e9)), "")
        q = robot.step()
        if js.data_type is D.JointState:
            js.write(D.JointState(header, robot.names, q.tolist(), [0.0] * len(q), [0.1] * len(q)))
        else:  # offering another type on the joint state topic: something of that type
            js.write(D.Image(header, 1, 1, "rgb8", 0, 3, [0, 0, 0]))
        if k % 5 == 0 and robot.camera_on(k):
            cam.write(D.CompressedImage(header, "jpeg", robot.camera_jpeg(k)))
        if k % 20 == 0:
            info.write(D.CameraInfo(header, CAMERA_SIZE[1], CAMERA_SIZE[0], "plumb_bob", [0.0] * 5, list(CAMERA_K),
                                    [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], [0.0] * 12, 0, 0,
                                    D.RegionOfInterest(0, 0, 0, 0, False)))
        if k % 2 == 0:
            tactile.write(D.Float64MultiArray(D.MultiArrayLayout([], 0), robot.tactile()))
        k += 1
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))


# ---- rosbridge ------------------------------------------------------------------------------------

def _stamp() -> dict:
    t = time.monotonic()
    return {"secs": int(t), "nsecs": int((t % 1) * 1e9)}


async def rosbridge_server(robot: FakeRobot, lifetime: float, port: int = 0) -> None:
    from websockets.asyncio.server import serve

    p = robot.profile
    subscribers: dict[str, set] = {}

    async def handle(ws) -> None:
        mine: set[str] = set()
        try:
            async for raw in ws:
                msg = json.loads(raw)
                op, topic = msg.get("op"), msg.get("topic")
                if op == "subscribe":
                    subscribers.setdefault(topic, set()).add(ws)
                    mine.add(topic)
                elif op == "unsubscribe":
                    subscribers.get(topic, set()).discard(ws)
                elif op == "advertise" and topic in robot.publishers:
                    with robot.lock:
                        robot.publishers[topic] += 1
                elif op == "publish" and topic in robot.commands:
                    m = msg.get("msg") or {}
                    points = m.get("points") or [{}]
                    robot.on_command(topic, m.get("joint_names", []), points[0].get("positions", []))
                    stamp = (m.get("header") or {}).get("stamp") or {}
                    robot.on_echo(stamp.get("secs", 0) + stamp.get("nsecs", 0) * 1e-9)
                elif op == "call_service":
                    reply = {"op": "service_response", "id": msg.get("id"), "service": msg["service"]}
                    if msg["service"] == "/rosapi/topic_type":
                        name = (msg.get("args") or {}).get("topic", "")
                        reply |= {"values": {"type": robot.types.get(name, "")}, "result": True}
                    else:
                        reply |= {"values": f"service {msg['service']} does not exist", "result": False}
                    await ws.send(json.dumps(reply))
        finally:
            for topic in mine:
                subscribers.get(topic, set()).discard(ws)

    async def send(topic: str, body: dict) -> None:
        for ws in list(subscribers.get(topic, ())):
            try:
                await ws.send(json.dumps({"op": "publish", "topic": topic, "msg": body}))
            except Exception:
                subscribers[topic].discard(ws)

    async with serve(handle, "127.0.0.1", port, max_size=None) as server:
        print(f"PORT {server.sockets[0].getsockname()[1]}", flush=True)
        period, next_t, k = 1.0 / RATE_HZ, time.monotonic(), 0
        while time.monotonic() - robot.start < lifetime:
            q = robot.step()
            header = {"seq": k, "stamp": _stamp(), "frame_id": ""}
            await send(p.joint_states.name, {"header": header, "name": robot.names, "position": q.tolist(),
                                             "velocity": [0.0] * len(q), "effort": [0.1] * len(q)})
            if k % 5 == 0 and robot.camera_on(k):
                await send(p.camera.image.name, {"header": header, "format": "jpeg",
                                                 "data": base64.b64encode(robot.camera_jpeg(k)).decode()})
            if k % 20 == 0:
                await send(p.camera.info.name, {"header": header, "height": CAMERA_SIZE[1], "width": CAMERA_SIZE[0],
                                                "distortion_model": "plumb_bob", "D": [0.0] * 5, "K": list(CAMERA_K),
                                                "R": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], "P": [0.0] * 12})
            if k % 2 == 0:
                await send(p.tactile.topic.name, {"layout": {"dim": [], "data_offset": 0}, "data": robot.tactile()})
            k += 1
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))


# ---- starting one from a test or a benchmark ------------------------------------------------------

LOOPBACK_DDS = (
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers>"
    "</Discovery></Domain></CycloneDDS>"
)
"""CYCLONEDDS_URI for loopback only: no multicast, the one peer address (notes/ros.md)."""


@dataclass
class PeerProcess:
    transport: str
    url: str  # what ``--ros-url`` takes to reach it
    process: subprocess.Popen
    status_path: Path

    def status(self) -> dict:
        """The peer's latest status file (written every 50 ms)."""
        deadline = time.monotonic() + 10
        while not self.status_path.exists():
            if time.monotonic() > deadline:
                raise RuntimeError("the ROS peer wrote no status")
            time.sleep(0.02)
        return json.loads(self.status_path.read_text())

    def commands(self) -> int:
        return sum(self.status()["commands"].values())

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=10)


def start_peer(transport: str, q0: dict[str, float], folder: Path, profile: str | Path = "torobo",
               domain: int | None = None, claim: tuple[str, ...] = (), lifetime_s: float = 300.0,
               port: int = 0, camera_steps: int | None = None) -> PeerProcess:
    """A peer child process on loopback (DDS on a random domain unless given; CYCLONEDDS_URI loopback-only;
    rosbridge on ``port``, 0: a free one)."""
    folder.mkdir(parents=True, exist_ok=True)
    tag = f"{transport}-{os.getpid()}-{random.randrange(1 << 30)}"
    init, status = folder / f"peer-{tag}-q0.json", folder / f"peer-{tag}-status.json"
    init.write_text(json.dumps(q0))
    domain = random.randint(1, 200) if domain is None else domain
    cmd = [sys.executable, "-m", "benchmarks.ros_peer", transport, "--profile", str(profile), "--init", str(init),
           "--status", str(status), "--domain", str(domain), "--port", str(port), "--lifetime", str(lifetime_s)]
    for c in claim:
        cmd += ["--claim-type", c]
    if camera_steps is not None:
        cmd += ["--camera-steps", str(camera_steps)]
    env = dict(os.environ) | {"CYCLONEDDS_URI": os.environ.get("CYCLONEDDS_URI", LOOPBACK_DDS)}
    proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[1], stdout=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline().strip()  # the peer prints first thing, or dies (EOF): bounded
    if not line:
        raise RuntimeError(f"the {transport} peer did not start (exit {proc.wait(timeout=10)})")
    url = f"dds://{domain}" if transport == "dds" else f"ws://127.0.0.1:{line.split()[1]}"
    return PeerProcess(transport, url, proc, status)


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser()
    a.add_argument("transport", choices=["dds", "rosbridge"])
    a.add_argument("--profile", required=True)
    a.add_argument("--init", required=True, help="JSON {joint name: angle} of the joints the robot reports")
    a.add_argument("--status", required=True)
    a.add_argument("--domain", type=int, default=0)
    a.add_argument("--port", type=int, default=0, help="rosbridge: the port (0: any free one)")
    a.add_argument("--camera-steps", type=int, default=None, help="stop the camera after this many 100 Hz steps")
    a.add_argument("--lifetime", type=float, default=120.0)
    a.add_argument("--claim-type", action="append", default=[], metavar="TOPIC=TYPE",
                   help="offer TOPIC with another type than the profile's")
    args = a.parse_args(argv)
    claimed = dict(c.split("=", 1) for c in args.claim_type)
    robot = FakeRobot(load_profile(args.profile), json.loads(Path(args.init).read_text()), Path(args.status), claimed)
    robot.camera_steps = args.camera_steps
    if args.transport == "dds":
        print("READY", flush=True)
        run_dds(robot, args.domain, args.lifetime)
    else:
        asyncio.run(rosbridge_server(robot, args.lifetime, args.port))
    return 0


if __name__ == "__main__":
    sys.exit(main())
