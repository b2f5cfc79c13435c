"""ROS image messages to the arrays the console uses: RGB uint8 (H, W, 3) and depth in metres.

CompressedImage goes through ``cv2.imdecode`` (which gives BGR); raw Image handles rgb8, bgr8,
mono8 and, for aligned depth, 16UC1 (units scaled by the profile) and 32FC1 (metres). A frame
that cannot be decoded raises ``ValueError`` naming the encoding: the robot counts it as no frame.
"""

from __future__ import annotations

import numpy as np

from console.robot.ros.messages import CameraInfo, CompressedImage, Image


def rgb_from_compressed(msg: CompressedImage) -> np.ndarray:
    import cv2

    bgr = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot decode a compressed image ({msg.format!r}, {len(msg.data)} bytes)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _rows(msg: Image, channels: int, dtype) -> np.ndarray:
    item = np.dtype(dtype).itemsize
    need = msg.step * msg.height
    if msg.step < msg.width * channels * item or len(msg.data) < need:
        raise ValueError(f"{msg.encoding} image {msg.width}x{msg.height}: {len(msg.data)} bytes, step {msg.step}")
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<") if item > 1 else np.dtype(dtype)
    rows = np.frombuffer(msg.data, np.uint8, count=need).reshape(msg.height, msg.step)
    pixels = rows[:, : msg.width * channels * item].copy().view(dt)
    return pixels.reshape(msg.height, msg.width, channels) if channels > 1 else pixels.reshape(msg.height, msg.width)


def rgb_from_image(msg: Image) -> np.ndarray:
    if msg.encoding == "rgb8":
        return _rows(msg, 3, np.uint8)
    if msg.encoding == "bgr8":
        return np.ascontiguousarray(_rows(msg, 3, np.uint8)[:, :, ::-1])
    if msg.encoding == "mono8":
        return np.repeat(_rows(msg, 1, np.uint8)[:, :, None], 3, axis=2)
    raise ValueError(f"image encoding {msg.encoding!r} is not rgb8, bgr8 or mono8")


def rgb_from_message(msg: CompressedImage | Image) -> np.ndarray:
    return rgb_from_compressed(msg) if isinstance(msg, CompressedImage) else rgb_from_image(msg)


def depth_from_image(msg: Image, m_per_unit: float = 0.001) -> np.ndarray:
    """(H, W) float32 metres; 0 where the sensor has no reading."""
    if msg.encoding in ("16UC1", "mono16"):
        return _rows(msg, 1, np.uint16).astype(np.float32) * np.float32(m_per_unit)
    if msg.encoding == "32FC1":
        depth = _rows(msg, 1, np.float32).astype(np.float32)
        return np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0)
    raise ValueError(f"depth encoding {msg.encoding!r} is not 16UC1 or 32FC1")


def intrinsics(info: CameraInfo, width: int, height: int) -> np.ndarray:
    """The CameraInfo's 3x3 K scaled to an image of ``width`` x ``height`` px."""
    if len(info.k) != 9 or info.width <= 0 or info.height <= 0:
        raise ValueError(f"CameraInfo without a usable K ({len(info.k)} values, {info.width}x{info.height})")
    K = np.array(info.k, dtype=float).reshape(3, 3)
    sx, sy = width / info.width, height / info.height
    return np.array([[K[0, 0] * sx, 0.0, K[0, 2] * sx], [0.0, K[1, 1] * sy, K[1, 2] * sy], [0.0, 0.0, 1.0]])


def encode_image(rgb: np.ndarray, encoding: str = "rgb8") -> tuple[int, bytes]:
    """(step, data) of an RGB array as a raw Image of ``encoding`` (rgb8 or bgr8): for peers and tests."""
    pixels = rgb if encoding == "rgb8" else rgb[:, :, ::-1]
    return rgb.shape[1] * 3, np.ascontiguousarray(pixels, dtype=np.uint8).tobytes()
