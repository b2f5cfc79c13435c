"""ROS test fixtures: a stand-in robot (tests/ros/peer.py) in a child process on loopback, one per test.

DDS runs loopback-only (no multicast, the peers list) on a random domain id per test, so parallel
runs and other DDS programs on the machine never meet ours.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LOOPBACK_DDS = (
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers>"
    "</Discovery></Domain></CycloneDDS>"
)


@dataclass
class Peer:
    transport: str
    url: str
    process: subprocess.Popen
    status_path: Path

    def status(self) -> dict:
        """The peer's latest status file (written every 50 ms)."""
        deadline = time.monotonic() + 10
        while not self.status_path.exists():
            assert time.monotonic() < deadline, "the peer wrote no status"
            time.sleep(0.02)
        return json.loads(self.status_path.read_text())

    def commands(self) -> int:
        return sum(self.status()["commands"].values())

    def kill(self) -> None:
        self.process.kill()
        self.process.wait(timeout=10)


@pytest.fixture
def dds_env(monkeypatch):
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_DDS)


@pytest.fixture
def ros_peer(robot_model, tmp_path, dds_env):
    """Start a peer: ``ros_peer("dds" | "rosbridge", profile=PATH, claim=["TOPIC=TYPE"])`` -> Peer."""
    pytest.importorskip("cyclonedds")
    pytest.importorskip("roslibpy")
    peers: list[Peer] = []

    def start(transport: str, profile: str | Path = "torobo", claim: tuple[str, ...] = ()) -> Peer:
        n = len(peers)
        init = tmp_path / f"peer{n}-q0.json"
        q0 = robot_model.pose("dressing_home")
        init.write_text(json.dumps(dict(zip(robot_model.joint_names, q0.tolist(), strict=True))))
        status = tmp_path / f"peer{n}-status.json"
        domain = random.randint(1, 200)
        cmd = [sys.executable, "-m", "tests.ros.peer", transport, "--profile", str(profile), "--init", str(init),
               "--status", str(status), "--domain", str(domain), "--lifetime", "300"]
        for c in claim:
            cmd += ["--claim-type", c]
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True, env=dict(os.environ))
        line = proc.stdout.readline().strip()  # bounded: the peer prints first thing, or dies
        assert line, f"the {transport} peer did not start (exit {proc.poll()})"
        url = f"dds://{domain}" if transport == "dds" else f"ws://127.0.0.1:{line.split()[1]}"
        peer = Peer(transport, url, proc, status)
        peers.append(peer)
        return peer

    yield start
    for peer in peers:
        if peer.process.poll() is None:
            peer.kill()


@pytest.fixture(scope="session")
def tiny_dam(tmp_path_factory):
    """A tiny random Depth Anything (no download): the ROS robot needs a real depth backend."""
    pytest.importorskip("transformers")
    from console.perception.tiny import save_tiny_dam

    return save_tiny_dam(tmp_path_factory.mktemp("dam") / "dam")


@pytest.fixture
def ros_console(console_factory, tiny_dam):
    """A real console (ConsoleApp, web server on a free port) on the ROS robot backend, on a peer."""

    def start(peer: Peer, **overrides):
        options = dict(robot="ros", ros_transport=peer.transport, ros_url=peer.url, robot_profile="torobo",
                       segmenter="builtin", depth="dam", dam_model=str(tiny_dam)) | overrides
        return console_factory(**options)

    return start


def wait_ticks(loop, n: int, timeout: float = 20.0) -> int:
    """Wait until the loop has ticked ``n`` more times; the tick reached."""
    target = loop.tick + n
    deadline = time.monotonic() + timeout
    while loop.tick < target:
        assert time.monotonic() < deadline, f"the loop stalled at tick {loop.tick}"
        time.sleep(0.005)
    return loop.tick
