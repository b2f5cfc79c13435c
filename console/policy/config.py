"""The policy's architecture configuration (no torch import, so the console can read it cheaply)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

CROP = 3  # pixels lost per side by the encoders' three 3x3 valid convolutions

VARIANTS = ("full", "no_dam", "no_sknet", "no_hlstm", "no_sam_dam")
ANGLE_OUTPUTS = ("absolute", "delta", "hybrid", "reference")


@dataclass(frozen=True)
class PolicyConfig:
    """Architecture and input preparation; the defaults are the paper's network at 64 px.

    Variants: ``full``; ``no_dam`` (binary masks in, z = attention-weighted mask); ``no_sknet`` (raw
    torque and tactile into the LSTMs); ``no_hlstm`` (one LSTM over all inputs, ``flat_hidden`` wide);
    ``no_sam_dam`` (RGB in place of masked depth: one 3-channel encoder, no objects, z = 0).
    """

    variant: str = "full"
    image_size: int = 64  # side of the square network input, px (camera images are resized to it)
    objects: int = 2  # sock, foot (console.robot.state.OBJECTS order)
    keypoints: int = 5  # k per object
    channels: tuple[int, int] = (16, 32)  # hidden channels of the encoder stacks (decoders mirror them)
    joint_dim: int = 14
    torque_dim: int = 14
    torque_groups: int = 2  # SK views the torque vector as arms x joints
    tactile_dim: int = 2  # left and right thumb
    hidden: int = 50  # each bottom LSTM
    union_hidden: int = 20
    flat_hidden: int = 50  # the single LSTM of no_hlstm
    sk_mid: int = 8
    sk_kernels: tuple[int, ...] = (3, 5)
    temperature: float = 1e-4
    heatmap_sigma2: float = 0.1
    blur_sigma_px: float = 0.0  # Gaussian blur of masked depth at camera resolution before resizing
    # What the angle head predicts (docs/policy.md "Why the arms creep"): "absolute" (the paper: the next
    # angles), "delta" (the next target minus the measured angle, normalised on its own range), "hybrid"
    # (both; the target is the delta step pulled toward the absolute prediction by ``angle_anchor``) or
    # "reference" (the target minus the demos' mean target at that tick, ``Normalizer.reference``: at a zero
    # residual the arm replays the demos' mean motion, and what the head learns is how this trial differs).
    angle_output: str = "absolute"
    angle_anchor: float = 0.2
    # The angle head predicts the target ``angle_horizon`` ticks ahead; online the arm's target moves 1/horizon
    # of the way there each tick from the last target, so a head error of e moves it by e/horizon (1: the paper's
    # next step).
    angle_horizon: int = 1
    # One more keypoint per object, not learned: the mask's centre (x, y) and its mean masked depth (z), the
    # spatial softmax with equal logits over the mask. It gives the LSTM where each object is from the first
    # epoch, while the learned keypoints still train (docs/policy.md "The angle input's shortcut").
    mask_centroid: bool = False
    # The angle LSTM also reads the run's clock, min(t, N) / N at tick t since the run started (0: none, the paper).
    # A head whose target is where the arm already is holds the arm there for good (the "not finished" stalls
    # of docs/policy.md); with the clock among its inputs that state moves on in time. N: the demos' length, so
    # the clock never leaves the range the network was trained on.
    clock_ticks: int = 0

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; choose one of {', '.join(VARIANTS)}")
        if self.angle_horizon < 1:
            raise ValueError(f"angle_horizon must be at least 1 tick, got {self.angle_horizon}")
        if self.clock_ticks < 0:
            raise ValueError(f"clock_ticks must be 0 (no clock) or more ticks, got {self.clock_ticks}")
        if not self.temperature > 0:
            raise ValueError(f"temperature must be above 0, got {self.temperature:g}")
        if self.angle_output not in ANGLE_OUTPUTS:
            raise ValueError(f"unknown angle output {self.angle_output!r}; choose one of {', '.join(ANGLE_OUTPUTS)}")
        if self.mask_centroid and self.variant == "no_sam_dam":
            raise ValueError("mask_centroid needs masks: the no_sam_dam variant has none")
        if self.image_size < 2 * CROP + 2:
            raise ValueError(f"image_size {self.image_size} is too small (needs > {2 * CROP + 1})")

    @property
    def num_objects(self) -> int:
        """Encoders (objects attended to): 1 for no_sam_dam."""
        return 1 if self.variant == "no_sam_dam" else self.objects

    @property
    def image_channels(self) -> int:
        return 3 if self.variant == "no_sam_dam" else 1

    @property
    def angle_out_dim(self) -> int:
        """Width of the angle head: the absolute and the delta prediction side by side for ``hybrid``."""
        return 2 * self.joint_dim if self.angle_output == "hybrid" else self.joint_dim

    @property
    def steps_toward_head(self) -> bool:
        """The angle head's target is reached a step at a time (a step from the measured angle, or a
        horizon's 1/H share), not sent as the paper's next angles: the runner then never holds for a
        warm-up, which would lose those steps for good."""
        return self.angle_output != "absolute" or self.angle_horizon > 1

    @property
    def angle_input_dim(self) -> int:
        """Width of the angle LSTM's input: the joint angles, then the clock if there is one."""
        return self.joint_dim + (1 if self.clock_ticks else 0)

    @property
    def map_size(self) -> int:
        return self.image_size - 2 * CROP

    @property
    def keypoint_dim(self) -> int:
        """Length of the flattened keypoint vector: objects x k x (x, y, z)."""
        return self.num_objects * self.points_per_object * 3

    @property
    def points_per_object(self) -> int:
        """Keypoints per object the LSTM reads: the k learned ones, then the mask's centre if enabled."""
        return self.keypoints + (1 if self.mask_centroid else 0)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> PolicyConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown config keys {sorted(unknown)}")
        tuples = {"channels", "sk_kernels"}
        return cls(**{k: tuple(v) if k in tuples else v for k, v in d.items()})
