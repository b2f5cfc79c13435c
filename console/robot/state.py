"""Data that crosses module boundaries about the robot and the scene.

Units: rad, rad/s, Nm, N, seconds (monotonic). Joint vectors follow ``RobotModel.joint_names``
(all actuated, non-mimic joints) unless a field says "arm": then it is ``ARM_JOINTS`` order,
left arm joints 1-7 then right arm joints 1-7 (14 values).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

OBJECTS: tuple[str, ...] = ("sock", "foot")
"""The objects the operator prompts and the policy attends to, in this order everywhere."""

ARM_JOINTS: tuple[str, ...] = tuple(
    f"{side}_arm/joint_{i}" for side in ("left", "right") for i in range(1, 8)
)

THUMB_TIP_FRAMES: tuple[str, str] = (
    "left_hand_thumb/link_tip_fsr_gpai_port",
    "right_hand_thumb/link_tip_fsr_gpai_port",
)
CAMERA_FRAME = "head/see3cam_right_optical"


class ObjectId(IntEnum):
    """Per-pixel ids of the renderer (ground truth in sim)."""

    BACKGROUND = 0
    FOOT = 1
    SOCK = 2
    ROBOT = 3


class Phase(IntEnum):
    """Dressing phases of the paper, in order."""

    APPROACH = 0
    TOE_INSERTION = 1
    TOE_TO_HEEL = 2
    HEEL_TO_ANKLE = 3
    DONE = 4


@dataclass(frozen=True)
class SceneTruth:
    """What only a simulator knows; real backends leave ``RobotState.truth`` as None."""

    object_ids: np.ndarray | None  # (H, W) uint8 ObjectId per pixel of ``RobotState.rgb``, or None
    phase: Phase
    progress: float  # metres of sock travel along the foot path
    failure: str | None  # name of the failure rule that fired, None while fine
    insert_success: bool
    dress_success: bool
    depth_m: np.ndarray | None = None  # (H, W) float32 metric z-depth of ``RobotState.rgb``, m; 0 = no hit


@dataclass(frozen=True)
class RobotState:
    """One reading of the robot, taken at the start of a control tick."""

    t: float  # monotonic seconds when read
    q: np.ndarray  # (n,) rad, RobotModel.joint_names order
    dq: np.ndarray  # (n,) rad/s
    tau: np.ndarray  # (n,) Nm measured joint torque
    tactile: np.ndarray  # (2,) N, left and right thumb-tip FSR
    rgb: np.ndarray | None = None  # (H, W, 3) uint8 head-camera image, when the backend has one
    truth: SceneTruth | None = None
    fault: str | None = None  # a real backend's link problem (stale joint states, camera stopped, connection lost)
