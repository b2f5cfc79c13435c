"""Robot profiles: which ROS topic carries which signal of the robot, read from a TOML file.

A profile is the one place that knows the robot's topic names and message types: the ROS robot
backend subscribes and publishes by it, and bag import maps recorded topics by it. ``load_profile``
takes a shipped name (``torobo``, in ``profiles/``) or a path; every mistake in the file is a
one-line ``UserError`` naming the key. See ``profiles/torobo.toml`` for the layout.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from console.errors import UserError
from console.robot.model import CANONICAL_JOINTS

PROFILE_DIR = Path(__file__).resolve().parent / "profiles"

JOINT_STATE = "sensor_msgs/JointState"
JOINT_TRAJECTORY = "trajectory_msgs/JointTrajectory"
FLOAT64_ARRAY = "std_msgs/Float64MultiArray"
COMPRESSED_IMAGE = "sensor_msgs/CompressedImage"
IMAGE = "sensor_msgs/Image"
CAMERA_INFO = "sensor_msgs/CameraInfo"

_TOPIC = re.compile(r"^/[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class Topic:
    """A topic and its message type, ``package/Type`` (ROS 1 spelling; the other spellings derive)."""

    name: str
    type: str

    @property
    def ros2_type(self) -> str:
        """``sensor_msgs/msg/JointState``: rosbridge on ROS 2, rosbag2 and rosbags."""
        package, name = self.type.split("/")
        return f"{package}/msg/{name}"

    @property
    def dds_type(self) -> str:
        """``sensor_msgs::msg::dds_::JointState_``: the type name ROS 2 nodes register in DDS."""
        package, name = self.type.split("/")
        return f"{package}::msg::dds_::{name}_"

    @property
    def dds_topic(self) -> str:
        """``rt/torobo/joint_states``: the DDS topic of a ROS 2 topic."""
        return "rt" + self.name


@dataclass(frozen=True)
class CommandGroup:
    """One online joint trajectory controller and the joints (ours) it drives."""

    name: str
    topic: Topic
    joints: tuple[str, ...]


@dataclass(frozen=True)
class TactileMap:
    """Thumb-tip forces from an analog array: newtons = (data[index] - zero) * newtons_per_unit."""

    topic: Topic
    index: tuple[int, int]  # left, right
    newtons_per_unit: tuple[float, float]
    zero: tuple[float, float]

    def newtons(self, data) -> np.ndarray:
        """(2,) N, left and right; raises IndexError when the array is shorter than the map."""
        raw = np.array([data[self.index[0]], data[self.index[1]]], dtype=float)
        return (raw - np.asarray(self.zero)) * np.asarray(self.newtons_per_unit)


@dataclass(frozen=True)
class CameraTopics:
    """The head camera: an image topic (compressed or raw), its CameraInfo, optional aligned depth."""

    image: Topic
    info: Topic | None
    depth: Topic | None
    depth_m_per_unit: float


@dataclass(frozen=True)
class SafetyTiming:
    joint_state_stale_ticks: int = 3
    camera_stale_ticks: int = 20
    connect_timeout_s: float = 5.0


@dataclass(frozen=True)
class RobotProfile:
    name: str
    source: Path
    joint_states: Topic
    command_rate_hz: float
    groups: tuple[CommandGroup, ...]
    tactile: TactileMap | None
    camera: CameraTopics | None
    safety: SafetyTiming
    joint_names: tuple[tuple[str, str], ...] = ()  # (robot's name, ours) where they differ

    def our_name(self, robot_name: str) -> str:
        """Our joint name for a name in the robot's messages."""
        return dict(self.joint_names).get(robot_name, robot_name)

    def robot_name(self, our_name: str) -> str:
        """The robot's joint name for one of ours."""
        return {ours: theirs for theirs, ours in self.joint_names}.get(our_name, our_name)

    @property
    def commanded_joints(self) -> tuple[str, ...]:
        return tuple(j for g in self.groups for j in g.joints)

    def topics(self) -> tuple[tuple[str, Topic], ...]:
        """Every topic with the profile key that names it (for type checks and error messages)."""
        out = [("joint_states", self.joint_states)]
        out += [(f"command.groups.{g.name}", g.topic) for g in self.groups]
        if self.tactile is not None:
            out.append(("tactile", self.tactile.topic))
        if self.camera is not None:
            out.append(("camera", self.camera.image))
            if self.camera.info is not None:
                out.append(("camera.info_topic", self.camera.info))
            if self.camera.depth is not None:
                out.append(("camera.depth_topic", self.camera.depth))
        return tuple(out)

    def check_joints(self, joint_names: tuple[str, ...]) -> None:
        """Every commanded joint must exist in the loaded model (a manufacturer URDF may lack fingers)."""
        known = set(joint_names)
        for g in self.groups:
            for j in g.joints:
                if j not in known:
                    raise UserError(f"robot profile {self.source}: command.groups.{g.name} names joint {j!r}, "
                                    f"which the robot model lacks")


def resolve_profile_path(name_or_path: str | Path) -> Path:
    """A shipped profile's name (``torobo``) or a path to a TOML file."""
    text = str(name_or_path)
    shipped = PROFILE_DIR / f"{text}.toml"
    if "/" not in text and not text.endswith(".toml") and shipped.is_file():
        return shipped
    path = Path(text)
    if not path.is_file():
        names = ", ".join(sorted(p.stem for p in PROFILE_DIR.glob("*.toml")))
        raise UserError(f"robot profile {text!r} is neither a shipped profile ({names}) nor a file")
    return path


def load_profile(name_or_path: str | Path) -> RobotProfile:
    """Read and check a profile; any mistake is a UserError naming the key."""
    path = resolve_profile_path(name_or_path)
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"cannot read robot profile {path}: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"robot profile {path} is not valid TOML: {err}") from None
    return _Reader(path).profile(table)


class _Reader:
    """Typed reads from the parsed TOML, each failure naming ``section.key``."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, problem: str) -> UserError:
        return UserError(f"robot profile {self.path}: {key} {problem}")

    def get(self, table: dict, where: str, key: str, kind: type, default=None, required: bool = True):
        full = f"{where}{key}"
        if key not in table:
            if required:
                raise self.fail(full, "is missing")
            return default
        value = table[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise self.fail(full, f"must be {kind.__name__}, got {value!r}")
        return value

    def only(self, table: dict, where: str, keys: set[str]) -> None:
        for key in table:
            if key not in keys:
                raise self.fail(f"{where}{key}", f"is not a known key (known: {', '.join(sorted(keys))})")

    def topic(self, table: dict, where: str, key: str, types: tuple[str, ...], type_key: str = "type",
              required: bool = True) -> Topic | None:
        name = self.get(table, where, key, str, required=required)
        if name is None:
            return None
        if not _TOPIC.match(name):
            raise self.fail(f"{where}{key}", f"is not a ROS topic name (like /torobo/joint_states): {name!r}")
        kind = self.get(table, where, type_key, str, default=types[0], required=len(types) > 1)
        kind = kind.replace("/msg/", "/")
        if kind not in types:
            raise self.fail(f"{where}{type_key}", f"must be {' or '.join(types)}, got {kind!r}")
        return Topic(name, kind)

    def pair(self, table: dict, where: str, key: str, kind: type) -> tuple:
        value = self.get(table, where, key, list)
        ok = len(value) == 2 and all(
            isinstance(v, kind) or (kind is float and isinstance(v, int)) for v in value
        ) and not any(isinstance(v, bool) for v in value)
        if not ok:
            raise self.fail(f"{where}{key}", f"must be a list of 2 {kind.__name__} (left, right), got {value!r}")
        return tuple(kind(v) for v in value)

    def profile(self, table: dict) -> RobotProfile:
        self.only(table, "", {"name", "joint_states", "command", "tactile", "camera", "safety", "joint_names"})
        name = self.get(table, "", "name", str)
        js = self.get(table, "", "joint_states", dict)
        self.only(js, "joint_states.", {"topic", "type"})
        joint_states = self.topic(js, "joint_states.", "topic", (JOINT_STATE,))

        renames = self.get(table, "", "joint_names", dict, default={}, required=False)
        for theirs, ours in renames.items():
            if not isinstance(ours, str) or ours not in CANONICAL_JOINTS:
                raise self.fail(f"joint_names.{theirs}", f"must name one of our joints, got {ours!r}")

        command = self.get(table, "", "command", dict)
        self.only(command, "command.", {"rate_hz", "groups"})
        rate = self.get(command, "command.", "rate_hz", float)
        if not 1.0 <= rate <= 1000.0:
            raise self.fail("command.rate_hz", f"must be between 1 and 1000, got {rate}")
        groups = []
        seen: dict[str, str] = {}
        for i, g in enumerate(self.get(command, "command.", "groups", list)):
            where = f"command.groups[{i}]."
            if not isinstance(g, dict):
                raise self.fail(f"command.groups[{i}]", "must be a table")
            self.only(g, where, {"name", "topic", "type", "joints"})
            gname = self.get(g, where, "name", str)
            where = f"command.groups.{gname}."
            topic = self.topic(g, where, "topic", (JOINT_TRAJECTORY,))
            joints = self.get(g, where, "joints", list)
            if not joints:
                raise self.fail(f"{where}joints", "is empty")
            for j in joints:
                if not isinstance(j, str) or j not in CANONICAL_JOINTS:
                    raise self.fail(f"{where}joints", f"names unknown joint {j!r} (ours are like left_arm/joint_1)")
                if j in seen:
                    raise self.fail(f"{where}joints", f"repeats {j!r}, already in group {seen[j]!r}")
                seen[j] = gname
            groups.append(CommandGroup(gname, topic, tuple(joints)))

        tactile = None
        if "tactile" in table:
            t = self.get(table, "", "tactile", dict)
            self.only(t, "tactile.", {"topic", "type", "index", "newtons_per_unit", "zero"})
            index = self.pair(t, "tactile.", "index", int)
            if min(index) < 0:
                raise self.fail("tactile.index", f"must be non-negative, got {list(index)}")
            tactile = TactileMap(self.topic(t, "tactile.", "topic", (FLOAT64_ARRAY,)), index,
                                 self.pair(t, "tactile.", "newtons_per_unit", float), self.pair(t, "tactile.", "zero", float))

        camera = None
        if "camera" in table:
            c = self.get(table, "", "camera", dict)
            self.only(c, "camera.", {"topic", "type", "info_topic", "depth_topic", "depth_m_per_unit"})
            image = self.topic(c, "camera.", "topic", (COMPRESSED_IMAGE, IMAGE))
            info = self.topic(c, "camera.", "info_topic", (CAMERA_INFO,), type_key="info_type", required=False)
            depth = self.topic(c, "camera.", "depth_topic", (IMAGE,), type_key="depth_type", required=False)
            scale = self.get(c, "camera.", "depth_m_per_unit", float, default=0.001, required=False)
            if scale <= 0:
                raise self.fail("camera.depth_m_per_unit", f"must be positive, got {scale}")
            camera = CameraTopics(image, info, depth, scale)

        s = self.get(table, "", "safety", dict, default={}, required=False)
        self.only(s, "safety.", {"joint_state_stale_ticks", "camera_stale_ticks", "connect_timeout_s"})
        d = SafetyTiming()
        safety = SafetyTiming(
            self.get(s, "safety.", "joint_state_stale_ticks", int, d.joint_state_stale_ticks, required=False),
            self.get(s, "safety.", "camera_stale_ticks", int, d.camera_stale_ticks, required=False),
            self.get(s, "safety.", "connect_timeout_s", float, d.connect_timeout_s, required=False),
        )
        if safety.joint_state_stale_ticks < 1 or safety.camera_stale_ticks < 1 or safety.connect_timeout_s <= 0:
            raise self.fail("safety", "values must be positive")
        return RobotProfile(name, self.path, joint_states, rate, tuple(groups), tactile, camera, safety,
                            tuple(renames.items()))
