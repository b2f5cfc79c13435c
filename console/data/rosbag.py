"""Bag import: a lab's rosbags (ROS 1 ``.bag``, rosbag2 sqlite3 or MCAP) as our episode files.

``rosbags`` (pure Python, imported only here and only when a bag is read) opens all three formats.
A robot profile (``console.robot.ros.profile``) says which topic carries which signal. Every stream
is resampled to the 20 Hz ticks of our episodes by taking its latest sample at or before each tick,
which is what the control loop would have read; where a stream's samples lie further apart than
``GAP_S`` the episode's metadata lists the gap, per stream.

- Time is the bag's record time: one clock for every topic (header stamps in lab bags are often zero
  or on another clock). Ticks run from the first moment the joint states have named every arm
  joint and the camera has an image to the last sample of the earlier-ending of the two.
- A frame holds: the camera image (decoded as the ROS robot's camera is, ``robot/ros/images.py``:
  CompressedImage through ``cv2.imdecode``, raw rgb8/bgr8/mono8), arm angles and efforts (torques)
  from JointState by joint name (renamed by the profile), every joint of ours the bag has as
  ``q_all``, thumb forces by the profile's tactile map, the arm targets of the latest JointTrajectory
  of each command group as ``command`` (the measured angle before any command: the robot holds),
  phase 0 and mode ``IMPORTED``.
- Depth: an aligned depth topic (16UC1 in ``depth_m_per_unit``, or 32FC1 m) is converted by the
  caller's ``depth_signal`` (the depth backends' relative inverse depth, perception's definition);
  without one the depth is zero and the metadata says so.
- Bags carry no masks: the episode is written *unsegmented* (``EpisodeMeta.segmented`` False, empty
  masks) until ``console.perception.imported`` segments it from clicks on its first frame.

Two passes over each bag: the first reads record times and the first samples (every topic's type,
the joint names and the image size are checked before anything is written), the second decodes and
writes frame by frame, so memory holds one image per stream whatever the bag's length. Episodes are
written with ``EpisodeWriter`` (crash-safe); a failure discards the partial file.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from console.data.episodes import SUFFIX, EpisodeWriter
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.robot.model import CANONICAL_JOINTS
from console.robot.ros.images import depth_from_image, rgb_from_compressed, rgb_from_image
from console.robot.ros.profile import RobotProfile, Topic
from console.robot.state import ARM_JOINTS, OBJECTS

TICK_HZ = 20
TICK_NS = 1_000_000_000 // TICK_HZ
GAP_S = 2.0 / TICK_HZ  # samples further apart than two ticks are a gap
IMPORTED_MODE = "IMPORTED"
MAX_GAPS_LISTED = 50  # per stream in the metadata (the count and the longest are always there)
NAME_SAMPLES = 20  # joint-state messages read to learn the joint names (a robot may split them)


@dataclass(frozen=True)
class Stream:
    """One signal of the profile: ``role`` names it in messages and in the metadata."""

    role: str  # "joint_states", "camera", "depth", "tactile", "command.<group>"
    topic: Topic
    required: bool


@dataclass(frozen=True)
class BagPlan:
    """A bag opened and checked against the profile: what its import will write (nothing written yet)."""

    bag: Path
    episode: Path
    format: str  # "ros1", "rosbag2"
    streams: tuple[Stream, ...]  # the profile's streams the bag has
    missing: tuple[str, ...]  # optional roles the bag lacks (their values stay zero / held)
    ticks_ns: np.ndarray  # (T,) int64 record times of the frames
    joint_names: tuple[str, ...]  # ours, CANONICAL_JOINTS order: the q_all layout
    image_size: tuple[int, int]  # (H, W)
    messages: dict[str, int]  # role -> messages in the bag
    gaps: dict[str, dict]  # role -> {"count", "longest_s", "gaps": [{"from_s", "to_s", "s"}, ...]}
    efforts: bool  # the joint states carry efforts
    take: dict | None = None  # a marked take of the bag: {"marker", "index", "from_s", "to_s"} (s from the bag start)


@dataclass(frozen=True)
class BagImport:
    bag: Path
    episode: Path
    frames: int
    duration_s: float
    gaps: dict[str, dict]
    missing: tuple[str, ...]


def profile_streams(profile: RobotProfile) -> tuple[Stream, ...]:
    """The streams an episode is made of; command groups that drive no arm joint are left out."""
    if profile.camera is None:
        raise UserError(f"robot profile {profile.source} has no [camera]: an episode needs the head camera")
    out = [Stream("joint_states", profile.joint_states, True), Stream("camera", profile.camera.image, True)]
    if profile.camera.depth is not None:
        out.append(Stream("depth", profile.camera.depth, False))
    if profile.tactile is not None:
        out.append(Stream("tactile", profile.tactile.topic, False))
    out += [Stream(f"command.{g.name}", g.topic, False) for g in profile.groups if set(g.joints) & set(ARM_JOINTS)]
    return tuple(out)


# -- opening a bag --------------------------------------------------------------------------------
def _bag_source(path: Path) -> tuple[Path, str]:
    """What ``AnyReader`` opens for ``path``, and the format's name."""
    if not path.exists():
        raise UserError(f"bag {path} does not exist")
    if path.is_dir():
        if not (path / "metadata.yaml").is_file() and not any(path.glob("*.mcap")):
            raise UserError(f"{path} is a folder but not a rosbag2 recording (no metadata.yaml)")
        return path, "rosbag2"
    if path.suffix == ".bag":
        return path, "ros1"
    if path.suffix == ".mcap":
        return path, "rosbag2"
    if path.suffix == ".db3":
        return path.parent, "rosbag2"
    raise UserError(f"{path} is not a bag: expected a ROS 1 .bag file, a rosbag2 folder or an .mcap file")


def _rosbags_errors() -> tuple[type[BaseException], ...]:
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError

    return AnyReaderError, Reader1Error, Reader2Error, SerdeError, OSError, ValueError, KeyError, EOFError


@contextmanager
def open_bag(path: Path) -> Iterator[object]:
    """An open ``rosbags.highlevel.AnyReader``; unreadable bags raise ``UserError`` naming the file."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise UserError("bag import needs rosbags: pip install 'dressing-console[ros]'") from None
    source, fmt = _bag_source(Path(path))
    store = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    errors = _rosbags_errors()
    try:
        reader = AnyReader([source], default_typestore=store)
        reader.open()
    except errors as err:
        raise UserError(f"bag {path} is not a readable {fmt} bag: {_first_line(err)}") from None
    try:
        yield reader
    except errors as err:
        raise UserError(f"bag {path} is damaged: {_first_line(err)}") from None
    finally:
        try:
            reader.close()
        except errors:
            pass


def _first_line(err: BaseException) -> str:
    text = str(err).strip() or type(err).__name__
    return text.splitlines()[0][:200]


# -- decoding -------------------------------------------------------------------------------------
def decode_image(msg, msgtype: str, bag: Path) -> np.ndarray:
    """A sensor_msgs CompressedImage or Image (rosbags' message) as (H, W, 3) uint8 RGB."""
    try:
        return rgb_from_compressed(msg) if msgtype.endswith("CompressedImage") else rgb_from_image(msg)
    except ValueError as err:
        raise UserError(f"bag {bag}: a camera image does not decode: {err}") from None


def decode_depth_m(msg, m_per_unit: float, bag: Path) -> np.ndarray:
    """A sensor_msgs Image of depth (16UC1 in ``m_per_unit``, 32FC1 in m) as (H, W) float32 m, 0 = none."""
    try:
        return depth_from_image(msg, m_per_unit)
    except ValueError as err:
        raise UserError(f"bag {bag}: a depth image does not decode: {err}") from None


# -- checking a bag (pass 1) ----------------------------------------------------------------------
def episode_path_for(bag: Path, out_dir: Path, take: int | None = None) -> Path:
    """``<out>/<bag name>.h5`` (``<bag name>_<take:02d>.h5`` for a marked take): the folder's name for a
    rosbag2 folder, the file's stem otherwise."""
    bag = Path(bag)
    stem = bag.parent.name if bag.suffix == ".db3" else bag.name if bag.is_dir() else bag.stem
    return Path(out_dir) / f"{stem}{'' if take is None else f'_{take:02d}'}{SUFFIX}"


def plan_import(bag: Path, profile: RobotProfile, out_dir: Path, marker: str | None = None) -> list[BagPlan]:
    """Open ``bag``, check it against ``profile`` and time its ticks; writes nothing.

    One plan per bag, or with ``marker`` (a topic of std_msgs/Bool, true while a take runs, or
    std_msgs/String "start"/"stop") one per marked take, named ``<bag>_01``, ``<bag>_02``, ..."""
    bag = Path(bag)
    with open_bag(bag) as reader:
        fmt = "ros1" if not reader.is2 else "rosbag2"
        by_topic: dict[str, list] = {}
        for conn in reader.connections:
            by_topic.setdefault(conn.topic, []).append(conn)
        present, missing = _streams_in(bag, profile, by_topic)
        scan = _scan(reader, bag, profile, present, by_topic, _marker_connections(bag, by_topic, marker), marker)
    t = scan.times
    start = max(scan.named_at, t["camera"][0])
    end = min(t["joint_states"][-1], t["camera"][-1])
    if end < start:
        raise UserError(f"bag {bag}: the joint states and the camera never overlap in time")
    spans = [(start, end, None)] if marker is None else _takes(scan.marks, start, end, bag, marker)
    plans = []
    for a, b, take in spans:
        episode = episode_path_for(bag, out_dir, None if take is None else take["index"])
        if episode.exists():
            raise UserError(f"episode {episode} already exists; import into another --out or move it away")
        ticks = a + np.arange((b - a) // TICK_NS + 1, dtype=np.int64) * TICK_NS
        plans.append(BagPlan(bag, episode, fmt, present, missing, ticks, scan.joint_names, scan.image_size,
                             {role: len(v) for role, v in t.items()},
                             {role: stream_gaps(v, a, int(ticks[-1])) for role, v in t.items()}, scan.efforts, take))
    return plans


def _streams_in(bag: Path, profile: RobotProfile, by_topic: dict) -> tuple[tuple[Stream, ...], tuple[str, ...]]:
    """The profile's streams the bag has (types checked) and the optional roles it lacks."""
    present, missing = [], []
    for s in profile_streams(profile):
        conns = by_topic.get(s.topic.name, [])
        for conn in conns:
            if conn.msgtype != s.topic.ros2_type:
                raise UserError(f"bag {bag}: topic {s.topic.name} has type {conn.msgtype.replace('/msg/', '/')}"
                                f", the robot profile ({profile.source.name}) says {s.topic.type}")
        if conns:
            present.append(s)
        elif s.required:
            topics = ", ".join(sorted(by_topic)) or "none"
            raise UserError(f"bag {bag} has no {s.role} topic {s.topic.name} (robot profile "
                            f"{profile.source.name}); its topics: {topics[:300]}")
        else:
            missing.append(s.role)
    return tuple(present), tuple(missing)


@dataclass(frozen=True)
class _Scan:
    """Pass 1: what the bag holds, read without decoding more than the first samples."""

    times: dict[str, np.ndarray]  # role -> record times, ns
    marks: list[tuple[int, bool]]  # marker messages: (time, a take runs from here)
    joint_names: tuple[str, ...]  # ours the joint states name, CANONICAL_JOINTS order
    named_at: int  # when every arm joint has had a position (a robot may split them over messages)
    efforts: bool
    image_size: tuple[int, int]


def _scan(reader, bag: Path, profile: RobotProfile, present, by_topic, marker_conns, marker) -> _Scan:
    role_of = {c.id: s.role for s in present for c in by_topic[s.topic.name]}
    role_of.update({c.id: "marker" for c in marker_conns})
    times: dict[str, list[int]] = {s.role: [] for s in present}
    marks: list[tuple[int, bool]] = []
    names: list[str] = []
    named_at, efforts, image_size, depth_size = None, True, None, None
    for conn, t, raw in reader.messages(connections=[*(c for s in present for c in by_topic[s.topic.name]),
                                                     *marker_conns]):
        role = role_of[conn.id]
        if role == "marker":
            marks.append((t, _marker_on(reader.deserialize(raw, conn.msgtype), bag, marker)))
            continue
        times[role].append(t)
        if role == "joint_states" and len(times[role]) <= NAME_SAMPLES:
            msg = reader.deserialize(raw, conn.msgtype)
            names += [n for n in map(profile.our_name, msg.name) if n not in names]
            efforts = efforts and len(msg.effort) == len(msg.name)
            if named_at is None and set(ARM_JOINTS) <= set(names):
                named_at = t
        elif role == "camera" and image_size is None:
            image_size = decode_image(reader.deserialize(raw, conn.msgtype), conn.msgtype, bag).shape[:2]
        elif role == "depth" and depth_size is None:
            depth_size = decode_depth_m(reader.deserialize(raw, conn.msgtype), 1.0, bag).shape
    for role in ("joint_states", "camera"):
        if not times[role]:
            raise UserError(f"bag {bag} has no messages on its {role} topic")
    lacking = [j for j in ARM_JOINTS if j not in names]
    if lacking:
        raise UserError(f"bag {bag}: the joint states on {profile.joint_states.name} lack arm joints "
                        f"{', '.join(lacking[:4])}{' ...' if len(lacking) > 4 else ''} (names like left_arm/joint_1; "
                        f"rename others in the profile's [joint_names])")
    if depth_size is not None and depth_size != image_size:
        raise UserError(f"bag {bag}: depth images are {depth_size[1]}x{depth_size[0]}, the camera's "
                        f"{image_size[1]}x{image_size[0]}: the profile's depth_topic must be aligned to the camera")
    return _Scan({role: np.asarray(v, np.int64) for role, v in times.items()}, marks,
                 tuple(j for j in CANONICAL_JOINTS if j in names), named_at, efforts, tuple(image_size))


def _marker_connections(bag: Path, by_topic: dict, marker: str | None) -> list:
    if marker is None:
        return []
    conns = by_topic.get(marker, [])
    if not conns:
        raise UserError(f"bag {bag} has no marker topic {marker}")
    for conn in conns:
        if conn.msgtype not in ("std_msgs/msg/Bool", "std_msgs/msg/String"):
            raise UserError(f"bag {bag}: marker topic {marker} has type {conn.msgtype.replace('/msg/', '/')}; "
                            f"expected std_msgs/Bool (true while a take runs) or std_msgs/String (start, stop)")
    return conns


def _marker_on(msg, bag: Path, marker: str) -> bool:
    """A marker message: does a take run from here on?"""
    if isinstance(msg.data, bool):
        return msg.data
    word = msg.data.strip().lower()
    if word not in ("start", "stop"):
        raise UserError(f"bag {bag}: marker {marker} says {msg.data!r}; expected start or stop")
    return word == "start"


def _takes(marks: list[tuple[int, bool]], start: int, end: int, bag: Path, marker: str) -> list:
    """(first tick, last time, take info) of every marked take inside [start, end], at least one tick long."""
    spans, opened = [], None
    for t, on in [*marks, (end, False)]:
        if on and opened is None:
            opened = t
        elif not on and opened is not None:
            a, b = max(opened, start), min(t, end)
            if b >= a:
                spans.append((a, b))
            opened = None
    if not spans:
        raise UserError(f"bag {bag}: the marker {marker} marks no take while the joint states and the camera run")
    return [(a, b, {"marker": marker, "index": k + 1, "from_s": round((a - start) / 1e9, 3),
                    "to_s": round((b - start) / 1e9, 3)}) for k, (a, b) in enumerate(spans)]


def stream_gaps(times_ns: np.ndarray, start_ns: int, end_ns: int) -> dict:
    """Where a stream had no new sample for longer than ``GAP_S`` between ``start_ns`` and ``end_ns``.

    Times are from the episode start, s. A stream that starts late has a gap from 0; one that stops
    early, a gap to the end."""
    t = np.asarray(times_ns, np.int64)
    before = t[t <= start_ns]
    points = np.concatenate([[before[-1] if len(before) else start_ns], t[(t > start_ns) & (t <= end_ns)], [end_ns]])
    step = np.diff(points)
    idx = np.nonzero(step > GAP_S * 1e9)[0]
    s = lambda ns: round(float(ns) / 1e9, 3)  # noqa: E731
    gaps = [{"from_s": s(max(points[i], start_ns) - start_ns), "to_s": s(points[i + 1] - start_ns), "s": s(step[i])}
            for i in idx]
    return {"count": len(gaps), "longest_s": max((g["s"] for g in gaps), default=0.0), "gaps": gaps[:MAX_GAPS_LISTED]}


# -- writing (pass 2) -----------------------------------------------------------------------------
class _Latest:
    """The latest sample of every stream, as the next tick reads it. Images are decoded only once
    a tick needs them (a 30 Hz camera at 20 Hz ticks skips a third of its frames undecoded)."""

    def __init__(self, plan: BagPlan, profile: RobotProfile, reader, depth_signal):
        self.plan, self.profile, self.reader, self.depth_signal = plan, profile, reader, depth_signal
        self.position: dict[str, float] = {}
        self.effort: dict[str, float] = {}
        self.target: dict[str, float] = {}
        self.tactile = np.zeros(2, np.float32)
        h, w = plan.image_size
        self._raw: dict[str, tuple] = {}  # role -> (raw bytes, msgtype) not decoded yet
        self._decoded: dict[str, np.ndarray] = {"depth": np.zeros((h, w), np.float32)}
        self._masks = np.zeros((len(OBJECTS), h, w), bool)

    def update(self, role: str, raw, msgtype: str) -> None:
        if role in ("camera", "depth"):
            self._raw[role] = (raw, msgtype)
            return
        msg = self.reader.deserialize(raw, msgtype)
        name = self.profile.our_name
        if role == "joint_states":
            efforts = len(msg.effort) == len(msg.name)
            for i, n in enumerate(msg.name):
                if i < len(msg.position):
                    self.position[name(n)] = float(msg.position[i])
                if efforts:
                    self.effort[name(n)] = float(msg.effort[i])
        elif role == "tactile":
            try:
                self.tactile = self.profile.tactile.newtons(msg.data).astype(np.float32)
            except IndexError:
                raise UserError(f"bag {self.plan.bag}: the tactile array has {len(msg.data)} values, the "
                                f"profile reads index {list(self.profile.tactile.index)}") from None
        elif msg.points:  # a command group's JointTrajectory: its first point is the target sent
            for n, p in zip(msg.joint_names, msg.points[0].positions, strict=False):
                self.target[name(n)] = float(p)

    def _image(self, role: str) -> np.ndarray:
        pending = self._raw.pop(role, None)
        if pending is not None:
            msg = self.reader.deserialize(*pending)
            if role == "camera":
                image = decode_image(msg, pending[1], self.plan.bag)
            else:
                image = self.depth_signal(decode_depth_m(msg, self.profile.camera.depth_m_per_unit, self.plan.bag))
            if image.shape[:2] != self.plan.image_size:
                raise UserError(f"bag {self.plan.bag}: a {role} image is {image.shape[1]}x{image.shape[0]}, "
                                f"the first was {self.plan.image_size[1]}x{self.plan.image_size[0]}")
            self._decoded[role] = image
        return self._decoded[role]

    def frame(self, tick_ns: int) -> EpisodeFrame:
        q = np.array([self.position[j] for j in ARM_JOINTS], np.float32)
        return EpisodeFrame(
            t=tick_ns / 1e9, rgb=self._image("camera"), masks=self._masks, depth=self._image("depth"), q=q,
            tau=np.array([self.effort.get(j, 0.0) for j in ARM_JOINTS], np.float32), tactile=self.tactile,
            command=np.array([self.target.get(j, self.position[j]) for j in ARM_JOINTS], np.float32),
            q_all=np.array([self.position.get(j, 0.0) for j in self.plan.joint_names], np.float32),
            phase=0, mode=IMPORTED_MODE)


def import_bag(plan: BagPlan, profile: RobotProfile, *,
               depth_signal: Callable[[np.ndarray], np.ndarray] | None = None) -> BagImport:
    """Write the episode of a checked bag (``plan_import``): one frame per tick, unsegmented.

    ``depth_signal`` turns metric depth (m, 0 = none) into the episode's depth signal; it is needed
    when the bag has the profile's depth topic. On any failure the partial file is discarded."""
    roles = {s.role for s in plan.streams}
    if "depth" in roles and depth_signal is None:
        raise UserError("this bag has camera depth: pass depth_signal to convert it")
    start, n = int(plan.ticks_ns[0]), len(plan.ticks_ns)
    meta = EpisodeMeta(kind="demo", joint_names=list(plan.joint_names), source="rosbag",
                       notes=f"imported from {plan.bag.name}", segmented=False, imported=_provenance(plan, profile))
    writer = EpisodeWriter(plan.episode, meta)
    try:
        with open_bag(plan.bag) as reader:
            by_topic = {s.topic.name: s.role for s in plan.streams}
            conns = [c for c in reader.connections if c.topic in by_topic]
            latest = _Latest(plan, profile, reader, depth_signal)
            k = 0
            for conn, t, raw in reader.messages(connections=conns):
                while k < n and plan.ticks_ns[k] < t:
                    writer.append(latest.frame(int(plan.ticks_ns[k])))
                    k += 1
                if k == n:
                    break
                latest.update(by_topic[conn.topic], raw, conn.msgtype)
            while k < n:
                writer.append(latest.frame(int(plan.ticks_ns[k])))
                k += 1
        writer.close()
    except BaseException:
        writer.discard()
        raise
    return BagImport(plan.bag, plan.episode, n, (int(plan.ticks_ns[-1]) - start) / 1e9, plan.gaps, plan.missing)


def _provenance(plan: BagPlan, profile: RobotProfile) -> dict:
    """``EpisodeMeta.imported``: where the episode came from and how it was resampled."""
    return {
        "bag": str(plan.bag.resolve()), "format": plan.format, "profile": profile.name,
        "profile_file": str(profile.source), "topics": {s.role: s.topic.name for s in plan.streams},
        "messages": plan.messages, "missing": list(plan.missing), "gaps": plan.gaps, "gap_s": GAP_S,
        "start_record_time_s": int(plan.ticks_ns[0]) / 1e9, "tick_hz": TICK_HZ,
        "resampling": "latest sample at or before each tick, by bag record time",
        "camera_depth": any(s.role == "depth" for s in plan.streams), "efforts": plan.efforts,
        **({"take": plan.take} if plan.take else {}),
    }


def plan_imports(bags: Sequence[Path], profile: RobotProfile, out_dir: Path,
                 marker: str | None = None) -> list[BagPlan]:
    """Check every bag before any is imported (a bad one among several writes nothing)."""
    if not bags:
        raise UserError("no bags given")
    plans, seen = [], {}
    for bag in bags:
        for plan in plan_import(Path(bag), profile, out_dir, marker):
            if plan.episode in seen:
                raise UserError(f"bags {seen[plan.episode]} and {bag} would both become {plan.episode.name}; "
                                f"rename one or import them into different folders")
            seen[plan.episode] = bag
            plans.append(plan)
    return plans


def describe(result: BagImport) -> str:
    """One progress line: frames, seconds, and what was missing or had gaps."""
    gaps = ", ".join(f"{role} {g['count']} (longest {g['longest_s']:.2f} s)"
                     for role, g in result.gaps.items() if g["count"])
    text = f"{result.bag} -> {result.episode}: {result.frames} frames, {result.duration_s:.2f} s at {TICK_HZ} Hz"
    if result.missing:
        text += f"; not in the bag: {', '.join(result.missing)}"
    return text + (f"; gaps over {GAP_S:.2f} s: {gaps}" if gaps else "")
