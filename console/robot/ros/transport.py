"""``RosTransport``: the few things the ROS robot needs from a middleware, and the factory choosing one.

Two implementations: ``rosbridge`` (roslibpy, the rosbridge v2 JSON protocol over a websocket;
reaches ROS 1 and ROS 2 through the robot's stock rosbridge_server) and ``dds`` (cyclonedds,
reaches ROS 2 nodes directly). Their heavy libraries are imported only when chosen. Callbacks run on
the transport's own thread and must be quick (they store the latest message).
"""

from __future__ import annotations

import os
import re
from abc import ABC, abstractmethod
from collections.abc import Callable
from urllib.parse import urlparse

from console.errors import UserError
from console.robot.ros.messages import Message
from console.robot.ros.profile import Topic

TRANSPORTS = ("rosbridge", "dds")
DEFAULT_URLS = {"rosbridge": "ws://127.0.0.1:9090", "dds": "dds://0"}


class RosTransport(ABC):
    """Subscribe, publish and call services by our message dataclasses; ``url`` says where."""

    url: str

    @abstractmethod
    def connect(self, timeout_s: float) -> None:
        """Reach the robot within ``timeout_s`` or raise a one-line UserError."""

    @abstractmethod
    def subscribe(self, topic: Topic, callback: Callable[[Message], None], sensor: bool = False) -> None:
        """Call ``callback`` with each message; ``sensor``: best-effort sensor-data QoS where it exists."""

    @abstractmethod
    def advertise(self, topic: Topic) -> None:
        """Announce a topic we will publish (a read-only robot never calls this)."""

    @abstractmethod
    def publish(self, topic: Topic, msg: Message) -> bool:
        """Send one message on an advertised topic now; False (nothing sent, nothing queued) when offline."""

    @abstractmethod
    def call_service(self, name: str, service_type: str, request: dict, timeout_s: float) -> dict:
        """One service call; UserError when it fails or times out."""

    @abstractmethod
    def topic_type(self, name: str, timeout_s: float) -> str | None:
        """The type (``package/Type``) the robot's graph has for a topic; None when nobody offers it yet."""

    @property
    @abstractmethod
    def connected(self) -> bool:
        """False once the link is lost (a dds transport has no link: always True after connect)."""

    @abstractmethod
    def close(self) -> None:
        """Release sockets and threads (bounded)."""


def normalize_type(kind: str) -> str:
    """``sensor_msgs/msg/JointState`` or ``sensor_msgs::msg::dds_::JointState_`` -> ``sensor_msgs/JointState``."""
    if "::" in kind:
        parts = kind.split("::")
        return f"{parts[0]}/{parts[-1].rstrip('_')}"
    return kind.replace("/msg/", "/")


def parse_url(transport: str, url: str | None) -> str:
    """Check ``--ros-url`` for the transport: ``ws://HOST:PORT`` (rosbridge) or ``dds://DOMAIN`` (dds)."""
    if transport not in TRANSPORTS:
        raise UserError(f"unknown ROS transport {transport!r} (choose {' or '.join(TRANSPORTS)})")
    if url is None:
        url = DEFAULT_URLS[transport] if transport == "rosbridge" else f"dds://{os.environ.get('ROS_DOMAIN_ID', '0')}"
    if transport == "rosbridge":
        parsed = urlparse(url)
        try:
            port = parsed.port
        except ValueError:
            port = None
        if parsed.scheme not in ("ws", "wss") or not parsed.hostname or port is None:
            raise UserError(f"--ros-url {url!r} is not a rosbridge address like ws://HOST:9090")
        return url
    match = re.fullmatch(r"dds://(\d+)", url)
    if match is None or not 0 <= int(match.group(1)) <= 232:
        raise UserError(f"--ros-url {url!r} is not a DDS domain like dds://0 (ROS_DOMAIN_ID, 0..232)")
    return url


def make_transport(transport: str, url: str | None) -> RosTransport:
    """The chosen transport, not yet connected; its library is imported here, only when chosen."""
    url = parse_url(transport, url)
    if transport == "rosbridge":
        from console.robot.ros.rosbridge import RosbridgeTransport

        return RosbridgeTransport(url)
    from console.robot.ros.dds import DdsTransport

    return DdsTransport(url)
