"""The sock: a tube whose opening the two thumb tips hold; its progress along the foot, phase, failure
rules and the thumb tactile forces (notes/sim.md sections 4-5).

All geometry here is in the foot frame (console/sim/scene.py). The opening's centre c is the thumbs'
midpoint, its width w their distance; c projects onto the sock path to give the commanded arc length
s_cmd. The sock's progress s only moves forward, and only while the opening is wide enough for the
part of the foot it is passing. Failure rules latch: the first one that fires ends the dressing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from console.robot.state import Phase
from console.sim.scene import FootModel

# ---- phases
TOE_PHASE_END_M = 0.05  # toe insertion ends 5 cm past the toe tip
DONE_MARGIN_M = 0.01  # done within 1 cm of the end of the path
PROGRESS_SPEED_MPS = 0.4  # fastest the fabric slides along the foot
WINDOW_BACK_M, WINDOW_AHEAD_M = 0.02, 0.05  # projection window around the progress

# ---- failure rules (names are the judge's failure modes)
MISALIGNED_LATERAL_M = 0.025  # at toe contact
MISALIGNED_VERTICAL_M = 0.03  # the centre passes the toe this far above or below the path
MISALIGNED_TILT = 0.35  # |dx| / w at toe contact
SNAG_STALL_LAG_M = 0.03  # the opening runs this far ahead of an under-stretched sock
HEEL_CATCH_BEFORE_M = (0.08, 0.005)  # window before the heel where lifting catches the heel
HEEL_CATCH_LIFT_M = 0.035  # opening centre above the path
ARM_COLLISION_M = 0.01  # closest left-right arm/hand surfaces
DROP_WIDTH_PER_L = 0.52  # thumbs farther apart than 0.52 L: the sock slips off
HOLD_WIDTH_PER_REST = 1.2  # the opening goes on the thumbs once they come this close
FORCE_LIMIT_N = 30.0  # any thumb force
TORQUE_LIMIT_FRACTION = 0.8  # any arm joint torque, of its rating

FAILURES = ("misaligned_approach", "toe_snag", "snag_stall", "heel_catch", "arm_collision", "sock_dropped",
            "excessive_force")

# ---- tactile force model (calibrated on the scripted expert, see tests/unit/test_sim_sock.py)
HOOP_K_N = 15.5  # N per unit strain of the opening (w / w_rest - 1): size-independent tension
FRICTION_MU = 0.55  # friction / tension at full coverage; grows with sqrt(covered fraction)
SNAG_FORCE_N = 8.0  # extra drag while the fabric is caught
FORCE_NOISE_N = 0.05  # per axis, from the episode's rng


@dataclass(frozen=True)
class SockState:
    """The sock after one tick. Lengths in m (foot frame), ``tick`` of the last update."""

    phase: Phase = Phase.APPROACH
    progress: float = -0.15  # s, arc length of the fabric's leading edge past the toe tip
    s_cmd: float = -0.15  # where the opening centre projects onto the path
    width: float = 0.0  # thumb distance w
    stretch: float = 1.0  # w / rest width
    tilt: float = 0.0  # |(p_L - p_R)_x| / w
    lateral: float = 0.0  # centre's sideways error from the path
    lift: float = 0.0  # centre above the path (dorsal side)
    contact: bool = False  # the opening has reached the toe
    held: bool = False  # the opening sits on both thumbs (once they first come within the drop width)
    snagged: bool = False
    failure: str | None = None
    failure_tick: int | None = None
    tick: int = 0


class SockModel:
    """The rules for one foot. Stateless: ``step`` maps (state, thumbs) to the next state.

    How the thumbs grip the opening: ``grip_offset_m`` puts the opening's centre off the thumbs'
    midpoint along the line from the right thumb to the left (one thumb took more fabric), and
    ``rest_width_scale`` is the unstretched opening as gripped over the nominal (more or less fabric
    folded between the thumbs)."""

    def __init__(self, foot: FootModel, grip_offset_m: float = 0.0, rest_width_scale: float = 1.0) -> None:
        self.foot = foot
        self.grip_offset_m = float(grip_offset_m)
        self.rest_width = foot.rest_width * float(rest_width_scale)

    def initial(self, thumbs_foot: np.ndarray) -> SockState:
        """The state with the sock in the hands before any motion."""
        return self._geometry(SockState(), thumbs_foot, contact=False)

    def _geometry(self, st: SockState, thumbs: np.ndarray, contact: bool) -> SockState:
        pl, pr = thumbs
        w = float(np.linalg.norm(pl - pr))
        c = (pl + pr) / 2 + (pl - pr) / max(w, 1e-6) * self.grip_offset_m
        tilt = abs(float(pl[0] - pr[0])) / max(w, 1e-6)
        if contact:
            s_cmd, off = self.foot.project(c, st.progress - WINDOW_BACK_M, st.progress + WINDOW_AHEAD_M)
        else:
            s_cmd, off = self.foot.project(c, -np.inf, TOE_PHASE_END_M)
        lift = float(off @ self.foot.path_up(s_cmd))
        held = st.held or w <= HOLD_WIDTH_PER_REST * self.rest_width
        return replace(st, s_cmd=s_cmd, width=w, stretch=w / self.rest_width, tilt=tilt,
                       lateral=abs(float(off[1])), lift=lift, held=held)

    def phase_of(self, s: float, contact: bool) -> Phase:
        f = self.foot
        if not contact or s < 0:
            return Phase.APPROACH
        if s < TOE_PHASE_END_M:
            return Phase.TOE_INSERTION
        if s < f.s_heel:
            return Phase.TOE_TO_HEEL
        if s < f.s_end - DONE_MARGIN_M:
            return Phase.HEEL_TO_ANKLE
        return Phase.DONE

    def step(self, st: SockState, thumbs_foot: np.ndarray, dt: float) -> SockState:
        """Advance one tick from the thumb-tip positions (2, 3) in the foot frame (left, right)."""
        f = self.foot
        tick = st.tick + 1
        g = self._geometry(st, thumbs_foot, st.contact)
        if st.failure is not None or not g.held:  # latched failure, or not yet on the thumbs: nothing moves
            return replace(g, tick=tick, snagged=False, phase=st.phase)
        fail = None
        contact = st.contact
        s = st.progress
        req = f.required_width(max(g.s_cmd, 0.0))
        under = g.width < req
        snagged = False
        if not contact:
            s = min(g.s_cmd, 0.0)
            if g.s_cmd >= 0.0:
                contact = True
                s = 0.0
                if (g.lateral > MISALIGNED_LATERAL_M or abs(g.lift) > MISALIGNED_VERTICAL_M
                        or g.tilt > MISALIGNED_TILT):
                    fail = "misaligned_approach"
                elif g.width < f.required_width(0.01):
                    fail = "toe_snag"
        if contact and fail is None:
            phase_now = self.phase_of(s, True)
            pushing = g.s_cmd > s
            if pushing and not under:
                s = min(g.s_cmd, s + PROGRESS_SPEED_MPS * dt, f.s_end)
            snagged = pushing and under
            if phase_now == Phase.TOE_INSERTION and snagged and st.contact:
                fail = "toe_snag"
            elif phase_now in (Phase.TOE_TO_HEEL, Phase.HEEL_TO_ANKLE) and under and g.s_cmd - s > SNAG_STALL_LAG_M:
                fail = "snag_stall"
            lo, hi = f.s_heel - HEEL_CATCH_BEFORE_M[0], f.s_heel - HEEL_CATCH_BEFORE_M[1]
            if fail is None and lo < s < hi and g.lift > HEEL_CATCH_LIFT_M:
                fail = "heel_catch"
        if fail is None and g.width > DROP_WIDTH_PER_L * f.length:
            fail = "sock_dropped"
        out = replace(g, progress=s, contact=contact, snagged=snagged, tick=tick,
                      phase=self.phase_of(s, contact))
        return self.fail(out, fail) if fail else out

    @staticmethod
    def fail(st: SockState, name: str) -> SockState:
        """Latch a failure (the first one stays)."""
        if st.failure is not None:
            return st
        return replace(st, failure=name, failure_tick=st.tick)

    def forces(self, st: SockState, thumbs_foot: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(2, 3) N force of the sock on each thumb tip (left, right), foot frame.

        Hoop tension of the stretched opening pulls the thumbs together; once on the foot, friction
        (growing with the square root of the covered fraction) and snags drag against the direction of
        travel. The noise keeps the signal from being piecewise constant.
        """
        if not st.held:
            return rng.normal(0.0, FORCE_NOISE_N, size=(2, 3))
        pl, pr = thumbs_foot
        w = max(float(np.linalg.norm(pl - pr)), 1e-6)
        u = (pr - pl) / w
        strain = max(0.0, w / self.rest_width - 1.0)
        T = HOOP_K_N * strain
        F = np.stack([T * u, -T * u])
        if st.contact and st.failure is None and st.phase != Phase.DONE and st.s_cmd >= st.progress - 0.005:
            covered = min(max(st.progress / self.foot.s_end, 0.0), 1.0)
            drag = FRICTION_MU * T * math.sqrt(covered) + (SNAG_FORCE_N if st.snagged else 0.0)
            F = F - drag * self.foot.path_tangent(st.progress)[None, :]
        return F + rng.normal(0.0, FORCE_NOISE_N, size=(2, 3))
