"""Robot profiles: the shipped torobo profile loads; each kind of mistake names its key in one line."""

from pathlib import Path

import numpy as np
import pytest

from console.errors import UserError
from console.robot.model import CANONICAL_JOINTS
from console.robot.ros.profile import PROFILE_DIR, load_profile

TOROBO = (PROFILE_DIR / "torobo.toml").read_text()


def test_torobo_profile_by_name_and_by_path():
    by_name = load_profile("torobo")
    by_path = load_profile(PROFILE_DIR / "torobo.toml")
    assert by_name == by_path
    assert by_name.joint_states.name == "/torobo/joint_states"
    assert by_name.joint_states.dds_type == "sensor_msgs::msg::dds_::JointState_"
    assert by_name.joint_states.dds_topic == "rt/torobo/joint_states"
    assert set(by_name.commanded_joints) == set(CANONICAL_JOINTS)  # every actuated joint of ours, once
    assert by_name.command_rate_hz == 20.0
    assert by_name.safety.joint_state_stale_ticks == 3
    assert by_name.camera.image.type == "sensor_msgs/CompressedImage"
    assert by_name.camera.depth is None


def test_tactile_calibration_to_newtons():
    tactile = load_profile("torobo").tactile
    data = np.zeros(86)
    data[10], data[48] = 3.0, 7.5
    assert tactile.newtons(data).tolist() == [3.0, 7.5]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old, new, key", [
    ('"left_arm/joint_1", "left_arm/joint_2"', '"left_arm/joint_9", "left_arm/joint_2"', "command.groups.body.joints"),
    ('topic = "/torobo/joint_states"', 'topic = "torobo joint states"', "joint_states.topic"),
    ('type = "sensor_msgs/JointState"', 'type = "sensor_msgs/Imu"', "joint_states.type"),
    ("rate_hz = 20.0", 'rate_hz = "fast"', "command.rate_hz"),
    ("index = [10, 48]", "index = [10]", "tactile.index"),
    ('type = "sensor_msgs/CompressedImage"', 'type = "sensor_msgs/Imu"', "camera.type"),
    ("[joint_states]\n", "[joint_states]\nqos = 1\n", "joint_states.qos"),
    ("joint_state_stale_ticks = 3", "joint_state_stale_ticks = 3.5", "safety.joint_state_stale_ticks"),
    ('"head/joint_1", "head/joint_2"', '"torso/joint_1", "head/joint_2"', "command.groups.head.joints"),
])
def test_profile_mistakes_name_the_key(tmp_path, old, new, key):
    assert old in TOROBO
    path = _write(tmp_path, TOROBO.replace(old, new, 1))
    with pytest.raises(UserError) as err:
        load_profile(path)
    message = str(err.value)
    assert key in message and str(path) in message
    assert "\n" not in message


def test_missing_key_is_named(tmp_path):
    text = TOROBO.replace('topic = "/torobo/joint_states"', "", 1)
    with pytest.raises(UserError, match=r"joint_states\.topic is missing"):
        load_profile(_write(tmp_path, text))


def test_unknown_profile_and_bad_toml(tmp_path):
    with pytest.raises(UserError, match="neither a shipped profile"):
        load_profile("nosuchrobot")
    with pytest.raises(UserError, match="not valid TOML"):
        load_profile(_write(tmp_path, "name = "))


def test_joint_renames_and_model_check(tmp_path):
    text = TOROBO.replace("[joint_states]", '[joint_names]\n"l_arm_j1" = "left_arm/joint_1"\n\n[joint_states]', 1)
    profile = load_profile(_write(tmp_path, text))
    assert profile.our_name("l_arm_j1") == "left_arm/joint_1"
    assert profile.robot_name("left_arm/joint_1") == "l_arm_j1"
    assert profile.our_name("torso/joint_1") == "torso/joint_1"
    fingerless = tuple(j for j in CANONICAL_JOINTS if "finger" not in j)
    with pytest.raises(UserError, match="finger/joint_1', which the robot model lacks"):
        profile.check_joints(fingerless)
