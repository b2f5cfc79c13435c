"""Our message dataclasses to and from the DDS structs of dds_types.py (imported with cyclonedds only)."""

from __future__ import annotations

import math

from console.robot.ros import dds_types as D
from console.robot.ros import messages as M
from console.robot.ros.profile import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    FLOAT64_ARRAY,
    IMAGE,
    JOINT_STATE,
    JOINT_TRAJECTORY,
)

STRUCTS: dict[str, type] = {
    JOINT_STATE: D.JointState, JOINT_TRAJECTORY: D.JointTrajectory, COMPRESSED_IMAGE: D.CompressedImage,
    IMAGE: D.Image, CAMERA_INFO: D.CameraInfo, FLOAT64_ARRAY: D.Float64MultiArray,
}


def _split(s: float) -> tuple[int, int]:
    sec = math.floor(s)
    return sec, min(int(round((s - sec) * 1e9)), 999_999_999)


def _header(h: M.Header) -> D.Header:
    return D.Header(D.Time(*_split(h.stamp)), h.frame_id)


def _our_header(h: D.Header) -> M.Header:
    return M.Header(h.stamp.sec + h.stamp.nanosec * 1e-9, h.frame_id)


def to_dds(msg: M.Message):
    if isinstance(msg, M.JointState):
        return D.JointState(_header(msg.header), list(msg.name), list(msg.position), list(msg.velocity),
                            list(msg.effort))
    if isinstance(msg, M.JointTrajectory):
        return D.JointTrajectory(_header(msg.header), list(msg.joint_names), [
            D.JointTrajectoryPoint(list(p.positions), list(p.velocities), [], [], D.Duration(*_split(p.time_from_start)))
            for p in msg.points])
    if isinstance(msg, M.CompressedImage):
        return D.CompressedImage(_header(msg.header), msg.format, msg.data)
    if isinstance(msg, M.Image):
        return D.Image(_header(msg.header), msg.height, msg.width, msg.encoding, msg.is_bigendian, msg.step, msg.data)
    if isinstance(msg, M.CameraInfo):
        k = list(msg.k) if len(msg.k) == 9 else [0.0] * 9
        return D.CameraInfo(_header(msg.header), msg.height, msg.width, msg.distortion_model, list(msg.d), k,
                            [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], k[:3] + [0.0] + k[3:6] + [0.0] + k[6:] + [0.0], 0, 0,
                            D.RegionOfInterest(0, 0, 0, 0, False))
    if isinstance(msg, M.Float64MultiArray):
        return D.Float64MultiArray(D.MultiArrayLayout([D.MultiArrayDimension(*d) for d in msg.dims], 0),
                                   list(msg.data))
    raise ValueError(f"no DDS struct for {type(msg).__name__}")


def from_dds(kind: str, s) -> M.Message:
    if kind == JOINT_STATE:
        return M.JointState(_our_header(s.header), tuple(s.name), tuple(s.position), tuple(s.velocity), tuple(s.effort))
    if kind == JOINT_TRAJECTORY:
        return M.JointTrajectory(_our_header(s.header), tuple(s.joint_names), tuple(
            M.JointTrajectoryPoint(tuple(p.positions), p.time_from_start.sec + p.time_from_start.nanosec * 1e-9,
                                   tuple(p.velocities)) for p in s.points))
    if kind == COMPRESSED_IMAGE:
        return M.CompressedImage(_our_header(s.header), s.format, bytes(s.data))
    if kind == IMAGE:
        return M.Image(_our_header(s.header), s.height, s.width, s.encoding, s.is_bigendian, s.step, bytes(s.data))
    if kind == CAMERA_INFO:
        return M.CameraInfo(_our_header(s.header), s.height, s.width, tuple(s.k), s.distortion_model, tuple(s.d))
    if kind == FLOAT64_ARRAY:
        return M.Float64MultiArray(tuple(s.data), tuple((d.label, d.size, d.stride) for d in s.layout.dim))
    raise ValueError(f"no conversion for message type {kind}")
