"""The rosbridge transport: roslibpy speaking the rosbridge v2 JSON protocol to the robot's rosbridge_server.

Works with ROS 1 and ROS 2 robots alike; the time spelling of our outgoing messages follows what
the robot sends (ROS 1 ``secs`` or ROS 2 ``sec``). roslibpy queues what is sent while offline and
replays it on reconnection: ``publish`` therefore sends only while connected, so no stale command
ever reaches the robot late. Topic types are checked through rosapi (started by the stock launch file).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from urllib.parse import urlparse

from console.errors import UserError
from console.robot.ros import messages as M
from console.robot.ros.profile import Topic
from console.robot.ros.transport import RosTransport, normalize_type

try:
    import roslibpy
except ImportError:  # the optional extra
    roslibpy = None


class RosbridgeTransport(RosTransport):
    def __init__(self, url: str) -> None:
        if roslibpy is None:
            raise UserError("--ros-transport rosbridge needs roslibpy: pip install 'dressing-console[ros]'")
        self.url = url
        parsed = urlparse(url)
        self._host, self._port, self._secure = parsed.hostname, parsed.port, parsed.scheme == "wss"
        self._ros = None
        self._topics: dict[str, roslibpy.Topic] = {}
        self._lost = threading.Event()
        self.ros2: bool | None = None  # decided by the first stamped message received

    def connect(self, timeout_s: float) -> None:
        self._ros = roslibpy.Ros(self._host, self._port, is_secure=self._secure)
        try:
            self._ros.run(timeout=timeout_s)
        except Exception:  # RosTimeoutError, or a failure inside twisted
            self._ros.factory.stopTrying()
            raise UserError(f"cannot reach rosbridge at {self.url} within {timeout_s:g} s "
                            f"(is rosbridge_server running on the robot?)") from None
        self._ros.on("close", lambda _proto: self._lost.set())
        self._ros.on("ready", lambda _proto: self._lost.clear())

    @property
    def connected(self) -> bool:
        return self._ros is not None and not self._lost.is_set() and bool(self._ros.is_connected)

    def _topic(self, topic: Topic, queue_length: int = 1) -> roslibpy.Topic:
        t = self._topics.get(topic.name)
        if t is None:
            t = self._topics[topic.name] = roslibpy.Topic(self._ros, topic.name, topic.type, queue_length=queue_length)
        return t

    def subscribe(self, topic: Topic, callback: Callable[[M.Message], None], sensor: bool = False) -> None:
        def on_message(data: dict) -> None:
            if self.ros2 is None and (data.get("header") or {}).get("stamp") is not None:
                self.ros2 = M.is_ros2_json(data)
            try:
                msg = M.from_json(topic.type, data)
            except (KeyError, TypeError, ValueError):
                return  # a malformed message counts as no message (staleness catches a stream of them)
            callback(msg)

        self._topic(topic).subscribe(on_message)

    def advertise(self, topic: Topic) -> None:
        self._topic(topic).advertise()

    def publish(self, topic: Topic, msg: M.Message) -> bool:
        if not self.connected:
            return False
        self._topic(topic).publish(roslibpy.Message(M.to_json(msg, ros2=bool(self.ros2))))
        return True

    def call_service(self, name: str, service_type: str, request: dict, timeout_s: float) -> dict:
        try:
            response = roslibpy.Service(self._ros, name, service_type).call(
                roslibpy.ServiceRequest(request), timeout=timeout_s)
        except Exception as err:
            raise UserError(f"service {name} on {self.url} failed: {str(err).splitlines()[0] if str(err) else type(err).__name__}") from None
        return dict(response)

    def topic_type(self, name: str, timeout_s: float) -> str | None:
        """Asks rosapi; None when rosapi does not know the topic (or does not answer)."""
        try:
            kind = self.call_service("/rosapi/topic_type", "rosapi/TopicType", {"topic": name}, timeout_s).get("type")
        except UserError:
            return None
        return normalize_type(kind) if kind else None

    def close(self) -> None:
        if self._ros is None:
            return
        self._ros.factory.stopTrying()
        if self.connected:  # offline, roslibpy would queue these for a connection that never comes
            for t in self._topics.values():
                if t.is_advertised:
                    t.unadvertise()
                if t.is_subscribed:
                    t.unsubscribe()
            try:
                self._ros.close(timeout=1.0)
            except Exception:  # RosTimeoutError: the socket goes with the process
                pass
        self._ros = None
