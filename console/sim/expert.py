"""The scripted expert: thumb-tip waypoints in the foot frame, turned into joint targets by IK.

The motion follows notes/sim.md section 8 stretched to the demos' 210 ticks: gather the thumbs into
the opening, approach the toe, stretch the opening, slide it from the toe to the heel and up to the
ankle, then hold. The gather ends at one pre-pose for every condition (in front of a reference foot),
and the approach from there bends toward this foot's toe: the large, fast first motion is then the
same in every demo, and what differs between foot angles and sizes is a slower approach that a
policy can steer from what it sees (docs/policy.md: with a gather that differed per foot angle, the
learned policy ignored the camera). Both of the paper's motion patterns appear: the main motion is
``parallel`` (both thumbs advance together); around the heel, where the friction is highest, the
thumbs ``alternate`` (one leads by a centimetre or two, swapping every half second). A seeded rng adds
waypoint and timing noise. ``ExpertKnobs`` perturb the motion so each failure rule of the sock model can be provoked.

The expert reads the trial's truth: the foot frame of every world step (placement, yaw, angle and the
ankle's give), and the trial's ``TrialVariation`` (the foot's shape, where the thumbs grip the
opening), drawn from the same (condition, seed) as the world's unless it is handed one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from console.robot.ik import DualArmIK
from console.robot.state import THUMB_TIP_FRAMES
from console.sim.joints import DT
from console.sim.scene import FootModel, SceneCondition
from console.sim.sock import PAPER_SOCK
from console.sim.variation import TrialVariation, draw_variation

# segment durations in ticks (before timing noise and the speed knob)
GATHER_TICKS, APPROACH_TICKS, STRETCH_TICKS, TOE_HEEL_TICKS, HEEL_ANKLE_TICKS = 25, 25, 20, 85, 45
APPROACH_START_M, APPROACH_END_M = -0.15, -0.05  # arc length of the opening centre (beyond the toe)
STRETCH_OVER_REQUIRED = 1.12  # the expert's opening width over the largest required width
MIN_STRETCH_OVER_REQUIRED = 1.05  # a tight sock (a wide foot) is stretched less, never below this margin
WORKING_FOOT_CM = 24.0  # the smallest foot of the sock's size (paper: 24-26 cm)
# How wide the expert opens the sock: "foot", the margin over this foot's need (capped at the sock's working
# width); "sock", the sock's working width on every foot, as a person opens a sock to what it takes, more
# only where a foot needs it (docs/sim.md "The demos' opening and the larger feet").
OPENINGS = ("foot", "sock")
FINAL_OVERSHOOT_M = 0.006  # the slide aims this far past the end of the sock path
FEEDBACK_GAIN = 0.3  # of the measured thumb-tip error added to the aim each tick, from the stretch on
FEEDBACK_MAX_M = 0.02  # the most the aim moves off the plan
ALTERNATE_LEAD_M = 0.016  # thumb lead in the alternating pattern
ALTERNATE_SWAP_TICKS = 10
ALTERNATE_BAND_M = (0.05, 0.04)  # alternate from this far before the heel to this far after it
WAYPOINT_NOISE_M = 0.005
ANGLE_NOISE_DEG = 2.0
TIMING_NOISE = 0.10
IK_ITERS = 4  # per tick; the targets move a few mm a tick
PRE_IK_ITERS = 300
GATHER_WIDE_M = 0.25  # the gather passes through a wide posture so the hands never cross
HAND_PITCH_DEG = 30.0  # the hands lean this far back from pointing along the sock path
GATHER_REFERENCE = {"foot_length_cm": 19.0, "foot_angle_deg": 40.0}  # the foot the common pre-pose is in front of
HAND_FRAMES = ("left_hand/base_link", "right_hand/base_link")
PALM_FRAMES = ("left_hand/palm_link", "right_hand/palm_link")


@dataclass(frozen=True)
class ExpertKnobs:
    """Perturbations of the expert (defaults: the expert itself).

    stretch: factor on the opening width (0.8 under-stretches: toe snag; 1.35 overstretches: the sock
    drops). narrow_after_toe: factor on the width once the toe is in (under-stretch later: snag stall).
    lift_early_m: extra lift of the opening over the last 40 % of the toe-to-heel slide (heel catch).
    lateral_m: sideways offset of the opening (misaligned approach). tilt_deg: the opening's tilt
    about the foot's z axis (misaligned). speed: factor on the sliding speed. squeeze_m: pull both
    thumbs this far toward each other's side during the approach (the arms collide).
    """

    stretch: float = 1.0
    narrow_after_toe: float = 1.0
    lift_early_m: float = 0.0
    lateral_m: float = 0.0
    tilt_deg: float = 0.0
    speed: float = 1.0
    squeeze_m: float = 0.0


@dataclass(frozen=True)
class ThumbPlan:
    """Where the opening should be at a tick: centre arc length s, width w (m), lateral offset, lift,
    thumb lead (m, + = left ahead), tilt (rad)."""

    s: float
    width: float
    lateral: float
    lift: float
    lead: float
    tilt: float
    pattern: str


def _smooth(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


class ScriptedExpert:
    """The expert for one episode: ``act(step)`` -> joint targets (n,) each tick, then it holds."""

    def __init__(self, model, condition: SceneCondition, seed: int = 0, knobs: ExpertKnobs | None = None,
                 ik: DualArmIK | None = None, variation: TrialVariation | None = None, opening: str = "foot") -> None:
        if opening not in OPENINGS:
            raise ValueError(f"unknown opening {opening!r}; choose one of {', '.join(OPENINGS)}")
        self.model = model
        self.opening = opening
        self.ik = ik or DualArmIK(model)
        self.knobs = knobs or ExpertKnobs()
        self.reset(condition, seed, variation)

    def reset(self, condition: SceneCondition, seed: int = 0, variation: TrialVariation | None = None) -> None:
        self.condition = condition
        self.variation = draw_variation(condition, seed) if variation is None else variation
        self.foot = FootModel.of(condition, self.variation)
        self.rest_width = PAPER_SOCK.rest_width * self.variation.grip_rest_width_scale
        self.full_width = self._full_width()
        # the nominal reference foot: the pre-pose is the same whatever the trial drew
        self.reference_foot = FootModel.of(replace(condition, foot_breadth_ratio=None, foot_height_scale=None,
                                                   **GATHER_REFERENCE))
        rng = np.random.default_rng([int(seed), 0x5EC])
        k = self.knobs
        durations = np.array([GATHER_TICKS, APPROACH_TICKS, STRETCH_TICKS,
                              TOE_HEEL_TICKS / k.speed, HEEL_ANKLE_TICKS / k.speed])
        durations = durations * (1.0 + rng.uniform(-TIMING_NOISE, TIMING_NOISE, size=5))
        self.bounds = np.concatenate([[0.0], np.cumsum(np.maximum(durations, 2.0))])
        self.offset = rng.normal(0.0, WAYPOINT_NOISE_M, size=3) * np.array([0.5, 1.0, 0.6])
        self.angle_noise = math.radians(rng.normal(0.0, ANGLE_NOISE_DEG))
        self.tick = 0
        self._last_q: np.ndarray | None = None
        self._T_world_foot: np.ndarray | None = None
        self._held: np.ndarray | None = None
        self._thumb_in_hand: np.ndarray | None = None
        self._pre_q: np.ndarray | None = None
        self._start_q: np.ndarray | None = None
        self._mid_q: np.ndarray | None = None
        self._reference: dict[str, np.ndarray] | None = None
        self._aimed: np.ndarray | None = None  # (2, 3) the plan's thumb tips of the last tick
        self._correction = np.zeros((2, 3))  # what the aim adds to the plan

    def _full_width(self) -> float:
        """The stretched opening's width: the usual margin over this foot's widest girth, but no wider
        than the sock's working width (the usual margin over the smallest foot of its size) as long as
        a 5 % margin remains. The one sock then pulls about equally on the thumbs on 24-26 cm feet (the
        paper's 19-22 N); a smaller foot needs, and gets, a narrower opening. With the "sock" opening every
        foot gets the working width, or the 5 % margin where that is wider."""
        need = self.foot.max_required_width
        working = STRETCH_OVER_REQUIRED * FootModel(WORKING_FOOT_CM / 100.0, self.foot.angle_rad).max_required_width
        if self.opening == "sock":
            return max(working, MIN_STRETCH_OVER_REQUIRED * need)
        return max(min(STRETCH_OVER_REQUIRED * need, working), MIN_STRETCH_OVER_REQUIRED * need)

    @property
    def finish_tick(self) -> int:
        return int(math.ceil(self.bounds[-1]))

    def plan(self, tick: int) -> ThumbPlan:
        """The opening's plan at a tick (a pure function of the tick, the foot and the noise)."""
        f, k, b = self.foot, self.knobs, self.bounds
        w_rest = self.rest_width
        w_full = self.full_width * k.stretch
        s_toe_end, s_final = f.s_heel + 0.005, f.s_end + FINAL_OVERSHOOT_M
        lift, lead, pattern = 0.0, 0.0, "parallel"
        width = w_full
        if tick < b[1]:
            s, width = APPROACH_START_M, w_rest
        elif tick < b[2]:
            s = APPROACH_START_M + (APPROACH_END_M - APPROACH_START_M) * _smooth((tick - b[1]) / (b[2] - b[1]))
            width = w_rest
        elif tick < b[3]:
            s = APPROACH_END_M
            width = w_rest + (w_full - w_rest) * _smooth((tick - b[2]) / (b[3] - b[2]))
        elif tick < b[4]:
            u = (tick - b[3]) / (b[4] - b[3])
            s = APPROACH_END_M + (s_toe_end - APPROACH_END_M) * (0.5 * _smooth(u) + 0.5 * u)
            if k.lift_early_m and u > 0.6:
                lift = k.lift_early_m * min((u - 0.6) / 0.3, 1.0)
        else:
            u = (tick - b[4]) / (b[5] - b[4])
            s = s_toe_end + (s_final - s_toe_end) * _smooth(u)
        if s > 0.06 and tick >= b[3]:
            width *= k.narrow_after_toe
        if f.s_heel - ALTERNATE_BAND_M[0] < s < f.s_heel + ALTERNATE_BAND_M[1] and tick < b[5]:
            pattern = "alternating"
            lead = ALTERNATE_LEAD_M * (1 if (tick // ALTERNATE_SWAP_TICKS) % 2 == 0 else -1)
        return ThumbPlan(s, width, k.lateral_m, lift, lead, math.radians(k.tilt_deg) + self.angle_noise, pattern)

    def thumb_targets(self, tick: int, T_world_foot: np.ndarray, foot: FootModel | None = None) -> np.ndarray:
        """(2, 3) world targets of the left and right thumb tips at a tick (on ``foot``'s path, default
        this episode's foot; ``T_world_foot`` is that foot's frame)."""
        p = self.plan(tick)
        f = foot or self.foot
        c = f.path_point(p.s) + self.offset + np.array([0.0, p.lateral, 0.0]) + f.path_up(p.s) * p.lift
        # left thumb is on the world's +y side, which is the foot frame's -y
        side = np.array([math.sin(p.tilt), -math.cos(p.tilt), 0.0])
        c = c - side * self.variation.grip_offset_m  # the opening sits off the thumbs' midpoint
        half = p.width / 2
        if self.knobs.squeeze_m and tick < self.bounds[2]:
            half = max(half - self.knobs.squeeze_m, -half)
        tangent = f.path_tangent(max(p.s, 0.0))
        left = c + side * half + tangent * (p.lead / 2)
        right = c - side * half - tangent * (p.lead / 2)
        pts = np.stack([left, right])
        return pts @ T_world_foot[:3, :3].T + T_world_foot[:3, 3]

    def hand_targets(self, thumbs: np.ndarray, T_world_foot: np.ndarray, foot: FootModel | None = None) -> np.ndarray:
        """(2, 3) world targets of the hand bases: each hand upright over its thumb, the thumb pointing
        inward, so the hands stay clear of each other while the thumbs are a few centimetres apart."""
        if self._thumb_in_hand is None:
            q = self.model.pose("dressing_home")
            self._thumb_in_hand = np.stack([
                (np.linalg.inv(self.model.frame_pose(q, h)) @ self.model.frame_pose(q, t))[:3, 3]
                for h, t in zip(HAND_FRAMES, THUMB_TIP_FRAMES, strict=True)])
            self._palm_in_hand = np.stack([
                (np.linalg.inv(self.model.frame_pose(q, h)) @ self.model.frame_pose(q, t))[:3, 3]
                for h, t in zip(HAND_FRAMES, PALM_FRAMES, strict=True)])
        f = foot or self.foot
        y = np.array([0.0, 1.0, 0.0])
        b = math.radians(HAND_PITCH_DEG)
        z = T_world_foot[:3, :3] @ (-math.cos(b) * f.path_tangent(0.0) + math.sin(b) * f.path_up(0.0))
        z = z - (z @ y) * y
        z /= np.linalg.norm(z)
        R = np.stack([np.cross(y, z), y, z], axis=1)
        base = thumbs - self._thumb_in_hand @ R.T
        return base, base + self._palm_in_hand @ R.T

    def act(self, step) -> np.ndarray:
        """Joint targets (n,) for this tick from a WorldStep (or anything with ``q``, and ideally
        ``T_world_foot`` and ``thumbs``)."""
        q_meas = np.asarray(step.q, dtype=float)
        if self._last_q is None:
            self._last_q = q_meas.copy()
        T = getattr(step, "T_world_foot", None)
        if T is None:
            T = self.foot.T_world_foot(0.0)
        tick = self.tick
        self.tick += 1
        if tick > self.finish_tick:
            if self._held is None:
                self._held = self._last_q.copy()
            return self._held.copy()
        if tick < self.bounds[1]:  # gather: joint-space blend through postures solved once, offline
            if self._pre_q is None:
                self._start_q = self._last_q.copy()
                self._mid_q = self.ik.solve(self._last_q, self._reference_goal(GATHER_WIDE_M), max_iters=PRE_IK_ITERS).q
                self._pre_q = self.ik.solve(self._mid_q, self._reference_goal(), max_iters=PRE_IK_ITERS).q
            u = (tick + 1) / self.bounds[1]
            if u < 0.5:
                q = self._start_q + (self._mid_q - self._start_q) * _smooth(2 * u)
            else:
                q = self._mid_q + (self._pre_q - self._mid_q) * _smooth(2 * u - 1)
            self._last_q = q
            return q.copy()
        goal = self._goal(tick, T)
        if tick < self.bounds[2]:  # approach: bend from the common pre-pose onto this foot's path
            u = _smooth((tick + 1 - self.bounds[1]) / (self.bounds[2] - self.bounds[1]))
            if self._reference is None:  # the same every approach tick of the episode
                self._reference = self._reference_goal()
            goal = {k: (1.0 - u) * self._reference[k] + u * v for k, v in goal.items()}
        else:
            goal = self._corrected(goal, getattr(step, "thumbs", None))
        res = self.ik.solve(self._last_q, goal, max_iters=IK_ITERS, dt=DT)
        self._last_q = res.q
        return res.q.copy()

    def _corrected(self, goal: dict[str, np.ndarray], thumbs: np.ndarray | None) -> dict[str, np.ndarray]:
        """The goal moved by the integral of the thumb tips' tracking error (measured against the last
        tick's plan): under the sock's pull the compliant joint 7 gives way, and near the top of the
        shin the friction can hold a tighter sock's opening back short of the ankle, as a
        demonstrator's hands would feel and push through."""
        if thumbs is not None and self._aimed is not None:
            self._correction += FEEDBACK_GAIN * (self._aimed - np.asarray(thumbs, dtype=float))
            norms = np.linalg.norm(self._correction, axis=1, keepdims=True)
            self._correction *= np.minimum(1.0, FEEDBACK_MAX_M / np.maximum(norms, 1e-12))
        self._aimed = np.stack([goal[f] for f in THUMB_TIP_FRAMES])
        out = dict(goal)
        for k, frames in enumerate(zip(THUMB_TIP_FRAMES, HAND_FRAMES, PALM_FRAMES, strict=True)):
            for f in frames:
                out[f] = goal[f] + self._correction[k]
        return out

    def _reference_goal(self, width: float | None = None) -> dict[str, np.ndarray]:
        """The common pre-pose: where the gather ends in front of the reference foot (this foot's opening width)."""
        end = int(math.ceil(self.bounds[1]))
        return self._goal(end, self.reference_foot.T_world_foot(0.0), width, self.reference_foot)

    def _goal(self, tick: int, T_world_foot: np.ndarray, width: float | None = None,
              foot: FootModel | None = None) -> dict[str, np.ndarray]:
        """IK targets of a tick: both thumb tips, and the hand bases and palms that fix the hands'
        orientation; ``width`` overrides the opening width (the wide first stage of the gather)."""
        thumbs = self.thumb_targets(tick, T_world_foot, foot)
        if width is not None:
            c, half = thumbs.mean(axis=0), (thumbs[0] - thumbs[1]) / 2
            thumbs = c + np.stack([half, -half]) * (width / max(2 * float(np.linalg.norm(half)), 1e-6))
        base, palm = self.hand_targets(thumbs, T_world_foot, foot)
        goal = dict(zip(THUMB_TIP_FRAMES, thumbs, strict=True))
        goal.update(zip(HAND_FRAMES, base, strict=True))
        goal.update(zip(PALM_FRAMES, palm, strict=True))
        return goal


class ExpertController:
    """The expert as an evaluation controller (``reset(condition, seed)``, ``act(observation)``)."""

    needs_images = False

    def __init__(self, model, knobs: ExpertKnobs | None = None) -> None:
        self.model = model
        self.knobs = knobs or ExpertKnobs()
        self.ik = DualArmIK(model)
        self._expert: ScriptedExpert | None = None

    def reset(self, condition: SceneCondition, seed: int) -> None:
        self._expert = ScriptedExpert(self.model, condition, seed, self.knobs, self.ik)

    def act(self, observation) -> np.ndarray:
        if self._expert is None:
            raise RuntimeError("ExpertController.act before reset")
        return self._expert.act(observation)


def expert_controller_factory(model=None, knobs: ExpertKnobs | None = None):
    """A zero-argument factory of ExpertControllers (loads the robot model once if not given)."""
    if model is None:
        from console.robot.model import RobotModel

        model = RobotModel.load()

    def make() -> ExpertController:
        return ExpertController(model, knobs)

    return make
