"""The ROS messages the console speaks, as plain frozen dataclasses, and their rosbridge JSON form.

Transports convert between these and their wire form (rosbridge JSON here; DDS structs in
dds_types.py), so the robot backend never sees a transport's types. Stamps are float seconds.
rosbridge spells times ``{secs, nsecs}`` on ROS 1 and ``{sec, nanosec}`` on ROS 2 (``ros2=True``);
``uint8[]`` travels as base64 text (what rosbridge sends), a list of ints is accepted too.
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field

from console.robot.ros.profile import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    FLOAT64_ARRAY,
    IMAGE,
    JOINT_STATE,
    JOINT_TRAJECTORY,
)


@dataclass(frozen=True)
class Header:
    stamp: float = 0.0  # s (ROS time of the sender)
    frame_id: str = ""


@dataclass(frozen=True)
class JointState:
    header: Header
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()  # Nm: the joint torques


@dataclass(frozen=True)
class JointTrajectoryPoint:
    positions: tuple[float, ...]
    time_from_start: float  # s
    velocities: tuple[float, ...] = ()


@dataclass(frozen=True)
class JointTrajectory:
    header: Header
    joint_names: tuple[str, ...]
    points: tuple[JointTrajectoryPoint, ...]


@dataclass(frozen=True)
class CompressedImage:
    header: Header
    format: str  # "jpeg", "png", "rgb8; jpeg compressed bgr8", ...
    data: bytes


@dataclass(frozen=True)
class Image:
    header: Header
    height: int
    width: int
    encoding: str  # rgb8, bgr8, mono8, 16UC1, 32FC1
    is_bigendian: int
    step: int  # bytes per row
    data: bytes


@dataclass(frozen=True)
class CameraInfo:
    header: Header
    height: int
    width: int
    k: tuple[float, ...]  # 3x3 row-major intrinsics
    distortion_model: str = ""
    d: tuple[float, ...] = ()


@dataclass(frozen=True)
class Float64MultiArray:
    data: tuple[float, ...]
    dims: tuple[tuple[str, int, int], ...] = field(default=())  # (label, size, stride)


Message = JointState | JointTrajectory | CompressedImage | Image | CameraInfo | Float64MultiArray

BY_TYPE: dict[str, type] = {
    JOINT_STATE: JointState, JOINT_TRAJECTORY: JointTrajectory, COMPRESSED_IMAGE: CompressedImage,
    IMAGE: Image, CAMERA_INFO: CameraInfo, FLOAT64_ARRAY: Float64MultiArray,
}


# ---- rosbridge JSON ------------------------------------------------------------------------------

def _time_from_json(t: dict | None) -> float:
    if not t:
        return 0.0
    if "secs" in t:
        return t["secs"] + t.get("nsecs", 0) * 1e-9
    return t.get("sec", 0) + t.get("nanosec", 0) * 1e-9


def _time_to_json(s: float, ros2: bool) -> dict:
    sec = math.floor(s)
    nsec = min(int(round((s - sec) * 1e9)), 999_999_999)
    return {"sec": sec, "nanosec": nsec} if ros2 else {"secs": sec, "nsecs": nsec}


def _bytes_from_json(data) -> bytes:
    if isinstance(data, str):
        return base64.b64decode(data)
    return bytes(data or b"")


def _header_from_json(h: dict | None) -> Header:
    h = h or {}
    return Header(_time_from_json(h.get("stamp")), h.get("frame_id", ""))


def _header_to_json(h: Header, ros2: bool) -> dict:
    out = {"stamp": _time_to_json(h.stamp, ros2), "frame_id": h.frame_id}
    if not ros2:
        out["seq"] = 0
    return out


def is_ros2_json(msg: dict) -> bool:
    """Whether a received message spells its stamp the ROS 2 way (``sec``/``nanosec``)."""
    stamp = (msg.get("header") or {}).get("stamp") or {}
    return "sec" in stamp or "nanosec" in stamp


def from_json(kind: str, msg: dict) -> Message:
    """A rosbridge message dict of type ``kind`` (``package/Type``) as our dataclass."""
    if kind == JOINT_STATE:
        return JointState(_header_from_json(msg.get("header")), tuple(msg.get("name") or ()),
                          tuple(map(float, msg.get("position") or ())), tuple(map(float, msg.get("velocity") or ())),
                          tuple(map(float, msg.get("effort") or ())))
    if kind == JOINT_TRAJECTORY:
        points = tuple(JointTrajectoryPoint(tuple(map(float, p.get("positions") or ())),
                                            _time_from_json(p.get("time_from_start")),
                                            tuple(map(float, p.get("velocities") or ())))
                       for p in msg.get("points") or ())
        return JointTrajectory(_header_from_json(msg.get("header")), tuple(msg.get("joint_names") or ()), points)
    if kind == COMPRESSED_IMAGE:
        return CompressedImage(_header_from_json(msg.get("header")), msg.get("format", ""),
                               _bytes_from_json(msg.get("data")))
    if kind == IMAGE:
        return Image(_header_from_json(msg.get("header")), int(msg["height"]), int(msg["width"]), msg["encoding"],
                     int(msg.get("is_bigendian", 0)), int(msg["step"]), _bytes_from_json(msg.get("data")))
    if kind == CAMERA_INFO:
        return CameraInfo(_header_from_json(msg.get("header")), int(msg["height"]), int(msg["width"]),
                          tuple(map(float, msg.get("K") or msg.get("k") or ())),
                          msg.get("distortion_model", ""), tuple(map(float, msg.get("D") or msg.get("d") or ())))
    if kind == FLOAT64_ARRAY:
        dims = tuple((d.get("label", ""), int(d.get("size", 0)), int(d.get("stride", 0)))
                     for d in (msg.get("layout") or {}).get("dim") or ())
        return Float64MultiArray(tuple(map(float, msg.get("data") or ())), dims)
    raise ValueError(f"no conversion for message type {kind}")


def to_json(msg: Message, ros2: bool = False) -> dict:
    """Our dataclass as a rosbridge message dict (ROS 1 field spelling unless ``ros2``)."""
    if isinstance(msg, JointState):
        return {"header": _header_to_json(msg.header, ros2), "name": list(msg.name), "position": list(msg.position),
                "velocity": list(msg.velocity), "effort": list(msg.effort)}
    if isinstance(msg, JointTrajectory):
        return {"header": _header_to_json(msg.header, ros2), "joint_names": list(msg.joint_names),
                "points": [{"positions": list(p.positions), "velocities": list(p.velocities), "accelerations": [],
                            "effort": [], "time_from_start": _time_to_json(p.time_from_start, ros2)}
                           for p in msg.points]}
    if isinstance(msg, CompressedImage):
        return {"header": _header_to_json(msg.header, ros2), "format": msg.format,
                "data": base64.b64encode(msg.data).decode("ascii")}
    if isinstance(msg, Image):
        return {"header": _header_to_json(msg.header, ros2), "height": msg.height, "width": msg.width,
                "encoding": msg.encoding, "is_bigendian": msg.is_bigendian, "step": msg.step,
                "data": base64.b64encode(msg.data).decode("ascii")}
    if isinstance(msg, CameraInfo):
        k, d = ("k", "d") if ros2 else ("K", "D")
        return {"header": _header_to_json(msg.header, ros2), "height": msg.height, "width": msg.width,
                "distortion_model": msg.distortion_model, d: list(msg.d), k: list(msg.k)}
    if isinstance(msg, Float64MultiArray):
        return {"layout": {"dim": [{"label": lb, "size": s, "stride": st} for lb, s, st in msg.dims],
                           "data_offset": 0}, "data": list(msg.data)}
    raise ValueError(f"no conversion for {type(msg).__name__}")
