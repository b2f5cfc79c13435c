"""What differs between two trials of one condition, drawn from the trial's seed.

Real trials of one condition never repeat: the person puts the foot down a little elsewhere, the
ankle gives a little more, the sock sits differently between the thumbs, the camera was bumped, the
light changed. ``draw_variation(condition, seed)`` draws all of it at once into a frozen
``TrialVariation`` that ``DressingWorld.reset`` applies (and the scripted expert reads as truth).

The random numbers come from the seed alone and the condition only sets what they are drawn around
(its angle, its skin tone, a shape it fixes): two conditions run with the same seeds get the same
relative perturbations (common random numbers), so comparing conditions is a paired comparison.
``NOMINAL`` is the un-varied trial, for callers that really need the bare condition.

Every range is a named constant with its source: the note (notes/sim.md), the paper, ANSUR II, or
"assumed" where nobody measured it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from console.sim.scene import FOOT_BREADTH_RATIO, SceneCondition

# ---- the foot on the footrest
HEEL_OFFSET_X_M = (-0.02, 0.02)  # assumed; the paper did not measure posture ("natural sitting posture")
HEEL_OFFSET_Y_M = (-0.02, 0.02)  # assumed; sideways on the footrest
# Where the foot is put down, for demos (``placed``): "mark", the heel on the footrest's mark as above;
# "spread", the heel anywhere from 6 cm nearer the robot (the footrest's front edge; the offset is along the
# world x, away from the robot) to 2 cm further away. A 19 cm foot's toes then reach where a 25 cm foot's
# toes are (the heel of every foot rests on the mark), so demos of the one 19 cm foot show toes near the
# robot. The expert dresses the 19 cm foot 12/12 at -3, -5 and -6 cm (three angles, seeds 1-4).
PLACEMENTS = ("mark", "spread")
SPREAD_HEEL_OFFSET_X_M = (-0.06, 0.02)
FOOT_YAW_DEG = (-6.0, 6.0)  # assumed; toes turned in or out about the vertical
FOOT_ANGLE_OFFSET_DEG = (-3.0, 3.0)  # assumed; around the condition's 30/40/50 deg (paper's settings)
ANKLE_STIFFNESS_FACTOR = (0.7, 1.4)  # assumed, log-uniform; on the condition's stiffness (muscle tone)
# ---- the foot's shape for its length (only where the condition does not fix it: a participant's)
BREADTH_RATIO_SD = 0.017  # ANSUR II mean 0.376 (notes/sim.md); the SD is assumed (about 4 mm at 25 cm)
BREADTH_RATIO_RANGE = (FOOT_BREADTH_RATIO - 2 * BREADTH_RATIO_SD, FOOT_BREADTH_RATIO + 2 * BREADTH_RATIO_SD)
HEIGHT_SCALE_RANGE = (0.9, 1.1)  # assumed; instep/arch height (notes/sim.md: arch height a free parameter)
# ---- skin (around the condition's tone)
SKIN_GAIN = (0.94, 1.06)  # assumed; brightness within one named tone
SKIN_CHANNEL_JITTER = 0.02  # assumed; per channel, on 0..1
# ---- the sock in the thumbs
GRIP_OFFSET_M = (-0.004, 0.004)  # assumed; opening centre off the thumbs' midpoint
GRIP_REST_WIDTH_SCALE = (0.95, 1.05)  # assumed; unstretched opening as gripped, over nominal
# ---- the robot
ARM_START_DEG = 1.0  # assumed; +- per arm joint around dressing_home, well inside the 3.4 deg start check
ARM_JOINTS = 14  # both arms' joints 1-7, RobotModel.arm_indices order (notes/airec.md)
CAMERA_RPY_DEG = 1.0  # the issue: the head camera's pose "a degree or so" (+- per axis)
# ---- the image
EXPOSURE_GAIN = (0.85, 1.15)  # assumed; auto-exposure and room light
IMAGE_NOISE_SIGMA = (0.0, 4.0)  # assumed; sensor noise, 8-bit levels, fresh every frame

STREAM = 0x7A1A  # keeps these draws apart from the force noise and the expert's noise of the same seed


@dataclass(frozen=True)
class TrialVariation:
    """One trial's deviations from its condition (the defaults: none). Angles in deg, lengths in m.

    ``foot_breadth_ratio``/``foot_height_scale``/``skin_rgb`` None mean the condition's own (or
    nominal) values; ``arm_offsets_rad`` () means the arms start exactly at dressing_home."""

    heel_offset_m: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 0.0
    angle_offset_deg: float = 0.0
    ankle_stiffness_factor: float = 1.0
    foot_breadth_ratio: float | None = None
    foot_height_scale: float | None = None
    skin_rgb: tuple[float, float, float] | None = None
    grip_offset_m: float = 0.0
    grip_rest_width_scale: float = 1.0
    arm_offsets_rad: tuple[float, ...] = ()
    camera_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    exposure_gain: float = 1.0
    image_noise_sigma: float = 0.0
    noise_seed: int = 0

    def skin(self, condition: SceneCondition) -> tuple[float, float, float]:
        return self.skin_rgb if self.skin_rgb is not None else condition.skin_rgb

    def ankle_stiffness(self, condition: SceneCondition) -> float:
        return float(condition.ankle_stiffness) * self.ankle_stiffness_factor

    def camera_rotation(self) -> np.ndarray:
        """(3, 3) the camera's rotation off its nominal pose, in its own frame (roll, pitch, yaw about x, y, z)."""
        r, p, y = np.radians(self.camera_rpy_deg)
        cx, sx, cy, sy, cz, sz = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        return rz @ ry @ rx


NOMINAL = TrialVariation()


def draw_variation(condition: SceneCondition, seed: int) -> TrialVariation:
    """The variation of trial ``seed`` of ``condition`` (the same pair always gives the same one)."""
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, STREAM])
    u = rng.uniform  # one fixed order of draws: adding a quantity appends, never reorders
    heel = (float(u(*HEEL_OFFSET_X_M)), float(u(*HEEL_OFFSET_Y_M)))
    yaw, angle = float(u(*FOOT_YAW_DEG)), float(u(*FOOT_ANGLE_OFFSET_DEG))
    stiff = float(np.exp(u(np.log(ANKLE_STIFFNESS_FACTOR[0]), np.log(ANKLE_STIFFNESS_FACTOR[1]))))
    breadth = FOOT_BREADTH_RATIO + BREADTH_RATIO_SD * float(np.clip(rng.normal(), -2.0, 2.0))
    height = float(u(*HEIGHT_SCALE_RANGE))
    gain, jitter = float(u(*SKIN_GAIN)), u(-SKIN_CHANNEL_JITTER, SKIN_CHANNEL_JITTER, size=3)
    skin = tuple(float(c) for c in np.clip(np.asarray(condition.skin_rgb) * gain + jitter, 0.0, 1.0))
    grip, rest = float(u(*GRIP_OFFSET_M)), float(u(*GRIP_REST_WIDTH_SCALE))
    arms = tuple(float(v) for v in np.radians(u(-ARM_START_DEG, ARM_START_DEG, size=ARM_JOINTS)))
    camera = tuple(float(v) for v in u(-CAMERA_RPY_DEG, CAMERA_RPY_DEG, size=3))
    exposure, noise = float(u(*EXPOSURE_GAIN)), float(u(*IMAGE_NOISE_SIGMA))
    noise_seed = int(rng.integers(0, 2**31 - 1))
    return TrialVariation(
        heel_offset_m=heel, yaw_deg=yaw, angle_offset_deg=angle, ankle_stiffness_factor=stiff,
        foot_breadth_ratio=condition.foot_breadth_ratio or breadth,
        foot_height_scale=condition.foot_height_scale or height, skin_rgb=skin, grip_offset_m=grip,
        grip_rest_width_scale=rest, arm_offsets_rad=arms, camera_rpy_deg=camera, exposure_gain=exposure,
        image_noise_sigma=noise, noise_seed=noise_seed)


def placed(variation: TrialVariation, placement: str, seed: int) -> TrialVariation:
    """``variation`` with the heel put down as ``placement`` says (PLACEMENTS). "spread" redraws only the
    heel's forward offset, from its own stream of ``seed``: everything else stays the trial's own."""
    if placement not in PLACEMENTS:
        raise ValueError(f"unknown placement {placement!r}; choose one of {', '.join(PLACEMENTS)}")
    if placement == "mark":
        return variation
    x = float(np.random.default_rng([int(seed) & 0xFFFFFFFF, STREAM, 1]).uniform(*SPREAD_HEEL_OFFSET_X_M))
    return replace(variation, heel_offset_m=(x, variation.heel_offset_m[1]))


def expose(rgb: np.ndarray, variation: TrialVariation, tick: int) -> np.ndarray:
    """The camera's exposure gain and sensor noise on a rendered (H, W, 3) uint8 image; the noise is
    drawn from the trial's noise seed and the tick, so a frame renders the same every time."""
    if variation.exposure_gain == 1.0 and variation.image_noise_sigma == 0.0:
        return rgb
    img = rgb.astype(np.float32) * np.float32(variation.exposure_gain)
    if variation.image_noise_sigma > 0:
        rng = np.random.default_rng([variation.noise_seed, int(tick)])
        img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(variation.image_noise_sigma)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
