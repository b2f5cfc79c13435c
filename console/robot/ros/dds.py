"""The dds transport: cyclonedds talking to ROS 2 nodes directly (topics ``rt/<name>``, ROS 2 type names).

QoS as ROS 2 uses it: commands and joint states Reliable, Volatile, KeepLast(10); sensor streams
(camera) BestEffort, KeepLast(5), which also matches a reliable writer. One reader thread waits on
all subscriptions (no GIL work on DDS's own receive threads) and skips ``InvalidSample`` entries
(a writer that went away). DDS has no connection to lose: a robot that stops is seen as stale data.
Network interfaces and peers come from ``CYCLONEDDS_URI`` (README: against a Fast DDS robot set
``IgnoreTypeInformation``, see notes). ROS 2 services over DDS differ between vendors' rmw layers:
this transport calls none, and the robot backend needs none.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from console.errors import UserError
from console.robot.ros import messages as M
from console.robot.ros.profile import Topic
from console.robot.ros.transport import RosTransport, normalize_type

try:
    from cyclonedds.builtin import (
        BuiltinDataReader,
        BuiltinTopicDcpsPublication,
        BuiltinTopicDcpsSubscription,
    )
    from cyclonedds.core import InstanceState, Qos, ReadCondition, SampleState, ViewState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.internal import InvalidSample
    from cyclonedds.pub import DataWriter
    from cyclonedds.qos import Policy
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic as DdsTopic
    from cyclonedds.util import duration

    from console.robot.ros.dds_convert import STRUCTS, from_dds, to_dds
except ImportError:  # the optional extra
    DomainParticipant = None

WAIT_S = 0.05  # the reader thread's wake-up period (it also wakes on every sample)


def ros_qos(sensor: bool):
    if sensor:
        return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))
    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
               Policy.History.KeepLast(10))


class DdsTransport(RosTransport):
    def __init__(self, url: str) -> None:
        if DomainParticipant is None:
            raise UserError("--ros-transport dds needs cyclonedds: pip install 'dressing-console[ros]'")
        self.url = url
        self.domain_id = int(url.removeprefix("dds://"))
        self._dp = None
        self._topics: dict[str, DdsTopic] = {}
        self._writers: dict[str, DataWriter] = {}
        self._readers: list[tuple[DataReader, str, Callable[[M.Message], None]]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def connect(self, timeout_s: float) -> None:
        try:
            self._dp = DomainParticipant(self.domain_id)
        except Exception as err:  # DDSException: bad CYCLONEDDS_URI, no usable interface
            raise UserError(f"cannot join DDS domain {self.domain_id}: {err} (check CYCLONEDDS_URI)") from None
        self._waitset = WaitSet(self._dp)
        self._publications = BuiltinDataReader(self._dp, BuiltinTopicDcpsPublication)
        self._subscriptions = BuiltinDataReader(self._dp, BuiltinTopicDcpsSubscription)
        self._thread = threading.Thread(target=self._read_loop, name="dds-reader", daemon=True)
        self._thread.start()

    @property
    def connected(self) -> bool:
        return self._dp is not None

    def _topic(self, topic: Topic) -> DdsTopic:
        t = self._topics.get(topic.name)
        if t is None:
            t = self._topics[topic.name] = DdsTopic(self._dp, topic.dds_topic, STRUCTS[topic.type])
        return t

    def subscribe(self, topic: Topic, callback: Callable[[M.Message], None], sensor: bool = False) -> None:
        reader = DataReader(self._dp, self._topic(topic), qos=ros_qos(sensor))
        self._waitset.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
        with self._lock:
            self._readers.append((reader, topic.type, callback))

    def _read_loop(self) -> None:
        timeout = duration(seconds=WAIT_S)
        while not self._stop.is_set():
            self._waitset.wait(timeout)
            with self._lock:
                readers = list(self._readers)
            for reader, kind, callback in readers:
                for sample in reader.take(N=32):
                    if isinstance(sample, InvalidSample):
                        continue
                    callback(from_dds(kind, sample))

    def advertise(self, topic: Topic) -> None:
        if topic.name not in self._writers:
            self._writers[topic.name] = DataWriter(self._dp, self._topic(topic), qos=ros_qos(False))

    def publish(self, topic: Topic, msg: M.Message) -> bool:
        self._writers[topic.name].write(to_dds(msg))
        return True

    def call_service(self, name: str, service_type: str, request: dict, timeout_s: float) -> dict:
        raise UserError(f"service {name}: the dds transport calls no ROS 2 services (use --ros-transport rosbridge)")

    def topic_type(self, name: str, timeout_s: float) -> str | None:
        """The type a discovered writer or reader of ``rt<name>`` registered (other than ours).

        Reads what discovery knows now, without waiting: the robot asks after its first joint state
        arrived, when the robot's participants (and their endpoints) have been discovered."""
        ours = self._dp.guid
        for reader in (self._publications, self._subscriptions):
            for e in reader.read(N=1024):
                if not isinstance(e, InvalidSample) and e.topic_name == "rt" + name and e.participant_key != ours:
                    return normalize_type(e.type_name)
        return None

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._readers, self._writers, self._topics = [], {}, {}
        self._dp = None  # cyclonedds deletes the entities with their last reference
