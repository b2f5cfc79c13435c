"""ROS test fixtures: a stand-in robot (benchmarks/ros_peer.py) in a child process on loopback, one per test.

DDS runs loopback-only (no multicast, the peers list) on a random domain id per test, so parallel
runs and other DDS programs on the machine never meet ours.
"""

from __future__ import annotations

import time

import pytest

from benchmarks.ros_peer import LOOPBACK_DDS, PeerProcess, start_peer


@pytest.fixture
def dds_env(monkeypatch):
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_DDS)


@pytest.fixture
def ros_peer(robot_model, tmp_path, dds_env):
    """Start a peer: ``ros_peer("dds" | "rosbridge", profile=PATH, claim=["TOPIC=TYPE"])`` -> PeerProcess."""
    pytest.importorskip("cyclonedds")
    pytest.importorskip("roslibpy")
    peers: list[PeerProcess] = []
    q0 = dict(zip(robot_model.joint_names, robot_model.pose("dressing_home").tolist(), strict=True))

    def start(transport: str, profile="torobo", claim: tuple[str, ...] = (), like: PeerProcess | None = None,
              q: dict | None = None, camera_steps: int | None = None) -> PeerProcess:
        """``like``: where a killed peer was (its domain or port), so the console reaches the new one there."""
        where = {}
        if like is not None:
            number = int(like.url.rsplit(":" if transport == "rosbridge" else "/", 1)[1])
            where = {"port": number} if transport == "rosbridge" else {"domain": number}
        peers.append(start_peer(transport, q or q0, tmp_path / "peers", profile=profile, claim=claim,
                                camera_steps=camera_steps, **where))
        return peers[-1]

    yield start
    for peer in peers:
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

    def start(peer: PeerProcess, **overrides):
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
