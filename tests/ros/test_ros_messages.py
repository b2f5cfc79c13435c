"""Message conversion: rosbridge JSON (ROS 1 and ROS 2 spellings), DDS CDR, and images to arrays."""

from __future__ import annotations

import base64

import cv2
import numpy as np
import pytest

from console.errors import UserError
from console.robot.ros import images
from console.robot.ros import messages as M
from console.robot.ros.profile import JOINT_STATE, JOINT_TRAJECTORY, Topic
from console.robot.ros.transport import normalize_type, parse_url

TRAJ = M.JointTrajectory(M.Header(12.25, "base"), ("left_arm/joint_1", "left_arm/joint_2"),
                         (M.JointTrajectoryPoint((0.5, -0.25), 0.05),))


def test_rosbridge_json_ros1_spelling():
    out = M.to_json(TRAJ)
    assert out["header"]["stamp"] == {"secs": 12, "nsecs": 250_000_000}
    assert out["points"][0]["time_from_start"] == {"secs": 0, "nsecs": 50_000_000}
    assert out["points"][0]["positions"] == [0.5, -0.25]
    assert M.from_json(JOINT_TRAJECTORY, out) == TRAJ


def test_rosbridge_json_ros2_spelling():
    out = M.to_json(TRAJ, ros2=True)
    assert out["points"][0]["time_from_start"] == {"sec": 0, "nanosec": 50_000_000}
    assert "seq" not in out["header"]
    assert M.from_json(JOINT_TRAJECTORY, out) == TRAJ
    js = {"header": {"stamp": {"sec": 3, "nanosec": 5}, "frame_id": ""}, "name": ["a"], "position": [1],
          "velocity": [], "effort": [2.5]}
    assert M.is_ros2_json(js)
    assert M.from_json(JOINT_STATE, js) == M.JointState(M.Header(3 + 5e-9, ""), ("a",), (1.0,), (), (2.5,))


def test_uint8_arrays_as_base64_or_lists():
    raw = bytes([1, 2, 250])
    b64 = {"header": {}, "format": "jpeg", "data": base64.b64encode(raw).decode()}
    assert M.from_json("sensor_msgs/CompressedImage", b64).data == raw
    assert M.from_json("sensor_msgs/CompressedImage", b64 | {"data": [1, 2, 250]}).data == raw


def test_dds_cdr_round_trip():
    pytest.importorskip("cyclonedds")
    from console.robot.ros.dds_convert import from_dds, to_dds

    for kind, msg in [(JOINT_TRAJECTORY, TRAJ),
                      (JOINT_STATE, M.JointState(M.Header(1.5), ("a", "b"), (1.0, 2.0), (0.0, 0.1), (3.0, 4.0))),
                      ("std_msgs/Float64MultiArray", M.Float64MultiArray((1.0, 2.0), (("x", 2, 2),))),
                      ("sensor_msgs/CameraInfo", M.CameraInfo(M.Header(), 96, 128, tuple(map(float, range(9))),
                                                             "plumb_bob", (0.0,) * 5))]:
        struct = to_dds(msg)
        assert from_dds(kind, type(struct).deserialize(struct.serialize())) == msg
    assert type(to_dds(TRAJ)).__idl_typename__ == "trajectory_msgs::msg::dds_::JointTrajectory_"


def test_images_to_rgb_and_depth():
    rgb = np.zeros((6, 8, 3), np.uint8)
    rgb[:, :, 0] = 200  # red
    png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    assert np.array_equal(images.rgb_from_compressed(M.CompressedImage(M.Header(), "png", png)), rgb)
    for enc in ("rgb8", "bgr8"):
        step, data = images.encode_image(rgb, enc)
        msg = M.Image(M.Header(), 6, 8, enc, 0, step + 4, b"".join(data[r * step:(r + 1) * step] + b"\0" * 4
                                                                  for r in range(6)))  # padded rows
        assert np.array_equal(images.rgb_from_image(msg), rgb), enc
    depth = np.arange(48, dtype=np.uint16).reshape(6, 8) * 100
    msg = M.Image(M.Header(), 6, 8, "16UC1", 0, 16, depth.tobytes())
    assert np.allclose(images.depth_from_image(msg, 0.001), depth * 0.001)
    big = M.Image(M.Header(), 6, 8, "16UC1", 1, 16, depth.astype(">u2").tobytes())
    assert np.allclose(images.depth_from_image(big, 0.001), depth * 0.001)
    with pytest.raises(ValueError, match="yuv422"):
        images.rgb_from_image(M.Image(M.Header(), 6, 8, "yuv422", 0, 16, bytes(96)))
    with pytest.raises(ValueError, match="cannot decode"):
        images.rgb_from_compressed(M.CompressedImage(M.Header(), "jpeg", b"not a jpeg"))


def test_intrinsics_scale_to_the_console_image():
    info = M.CameraInfo(M.Header(), 960, 1280, (463.0, 0, 640.0, 0, 463.0, 480.0, 0, 0, 1))
    K = images.intrinsics(info, 192, 144)
    assert np.allclose(K, [[463 * 0.15, 0, 96], [0, 463 * 0.15, 72], [0, 0, 1]])


def test_type_names_and_urls():
    t = Topic("/torobo/joint_states", JOINT_STATE)
    assert (t.ros2_type, t.dds_type, t.dds_topic) == ("sensor_msgs/msg/JointState",
                                                     "sensor_msgs::msg::dds_::JointState_", "rt/torobo/joint_states")
    assert normalize_type("sensor_msgs::msg::dds_::Image_") == normalize_type("sensor_msgs/msg/Image") == "sensor_msgs/Image"
    assert parse_url("rosbridge", "ws://robot-pc:9090") == "ws://robot-pc:9090"
    assert parse_url("dds", "dds://7") == "dds://7"
    for transport, url in [("rosbridge", "robot-pc:9090"), ("rosbridge", "ws://:9090"), ("dds", "ws://x:1"),
                           ("zenoh", None)]:
        with pytest.raises(UserError):
            parse_url(transport, url)
