"""``serve --robot ros`` refuses what it cannot run with one line and exit code 2, bounded in time."""

from __future__ import annotations

import socket
import subprocess
import sys

from console.robot.ros.profile import PROFILE_DIR
from tests.integration.test_cli_errors import assert_one_line_error

EXE = [sys.executable, "-m", "console.cli", "serve", "--robot", "ros", "--port", "0", "--depth", "dam"]


def serve(tmp_path, *args, timeout=60):
    return subprocess.run([*EXE, "--data", str(tmp_path / "sessions"), *args], capture_output=True, text=True,
                          timeout=timeout)


def fast_profile(tmp_path, extra: str = "") -> str:
    """The torobo profile with a 2 s connect timeout (the default is 5 s)."""
    text = (PROFILE_DIR / "torobo.toml").read_text().replace("connect_timeout_s = 5.0", "connect_timeout_s = 2.0")
    path = tmp_path / "robot.toml"
    path.write_text(text + extra)
    return str(path)


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_bad_urls(tmp_path):
    assert_one_line_error(serve(tmp_path, "--ros-url", "http://robot:9090"), "is not a rosbridge address")
    assert_one_line_error(serve(tmp_path, "--ros-url", "ws://robot"), "ws://HOST:9090")
    assert_one_line_error(serve(tmp_path, "--ros-transport", "dds", "--ros-url", "dds://999"), "DDS domain")


def test_unreachable_rosbridge(tmp_path):
    proc = serve(tmp_path, "--ros-url", f"ws://127.0.0.1:{closed_port()}", "--robot-profile", fast_profile(tmp_path))
    assert_one_line_error(proc, "cannot reach rosbridge", "within 2 s")


def test_silent_dds_domain(tmp_path, dds_env):
    proc = serve(tmp_path, "--ros-transport", "dds", "--ros-url", "dds://211", "--robot-profile", fast_profile(tmp_path))
    assert_one_line_error(proc, "no joint state on /torobo/joint_states within 2 s")


def test_profile_naming_unknown_joints(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((PROFILE_DIR / "torobo.toml").read_text().replace('"head/joint_3"', '"head/joint_9"'))
    assert_one_line_error(serve(tmp_path, "--robot-profile", str(bad)), "command.groups.head.joints",
                          "unknown joint 'head/joint_9'")
    assert_one_line_error(serve(tmp_path, "--robot-profile", "nosuch"), "neither a shipped profile")


def test_sim_only_backends_are_refused(tmp_path):
    proc = subprocess.run([*EXE[:-2], "--data", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert_one_line_error(proc, "--robot ros needs --depth dam")
    proc = subprocess.run([sys.executable, "-m", "console.cli", "serve", "--read-only", "--port", "0", "--data",
                           str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert_one_line_error(proc, "--read-only is for the real robot")


def test_topic_of_another_type(tmp_path, ros_peer):
    for transport in ("rosbridge", "dds"):
        peer = ros_peer(transport, claim=("/torobo/joint_states=sensor_msgs/Image",))
        proc = serve(tmp_path, "--ros-transport", transport, "--ros-url", peer.url,
                     "--robot-profile", fast_profile(tmp_path))
        assert_one_line_error(proc, "topic /torobo/joint_states carries sensor_msgs/Image on the robot",
                              "(joint_states) says sensor_msgs/JointState")
        peer.kill()
