"""One control-loop frame as stored in an episode file, and the episode's metadata.

Shared by the recorder (control), the sim's demo writer, the policy's data loader and the exporter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class EpisodeFrame:
    """One 20 Hz tick. Images are at the camera's resolution (H, W)."""

    t: float  # measured monotonic timestamp, s
    rgb: np.ndarray  # (H, W, 3) uint8
    masks: np.ndarray  # (2, H, W) bool, OBJECTS order (sock, foot)
    depth: np.ndarray  # (H, W) float32, relative inverse depth in [0, 1] (the Depth backend's signal)
    q: np.ndarray  # (14,) float32 rad, ARM_JOINTS order
    tau: np.ndarray  # (14,) float32 Nm, ARM_JOINTS order
    tactile: np.ndarray  # (2,) float32 N, left and right thumb
    command: np.ndarray  # (14,) float32 rad, arm targets sent this tick
    q_all: np.ndarray  # (n,) float32 rad, every actuated joint (RobotModel.joint_names) for replay
    phase: int  # console.robot.state.Phase value
    mode: str  # control mode name when recorded ("TELEOP", "AUTONOMOUS", ...)


@dataclass
class EpisodeMeta:
    """Who, what and under which conditions; stored as the episode file's attributes."""

    kind: str  # "demo" or "trial"
    joint_names: list[str]  # RobotModel.joint_names, the order of q_all
    foot_length_cm: float | None = None
    foot_angle_deg: float | None = None
    background: str = "known"
    motion_pattern: str = "parallel"
    operator: str = ""
    notes: str = ""
    source: str = "teleop"  # "teleop", "expert", "policy"
    seed: int | None = None
    prompts: dict = field(default_factory=dict)  # {object: [[u, v, label], ...]} pixels, label 1/0
    outcome: dict = field(default_factory=dict)  # judge result or operator-confirmed outcome
    safety_trips: list = field(default_factory=list)  # [{"t": s, "reason": str}]
    # False for an episode imported without masks (a rosbag): segment it before training on it.
    segmented: bool = True
    imported: dict = field(default_factory=dict)  # where an imported episode came from (data/rosbag.py)
    # Which masks the frames hold: "oracle" (the renderer's object ids), "builtin" / "sam2" (that segmenter,
    # prompted on the first frame); "" when not recorded (episodes written before this field).
    mask_source: str = ""
