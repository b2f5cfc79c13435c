"""The sock: a tube whose opening the two thumb tips hold; its progress along the foot, phase, failure
rules and the thumb tactile forces (notes/sim.md sections 4-5; docs/sim.md "Why trials fail").

One sock dresses every foot, as in the paper: ``SockSpec`` (the paper's 24-26 cm sock) sets the relaxed
opening, how far it stretches before it slips off the thumbs and its tension; the foot (scene.py) sets
only the girths the opening must pass. All geometry here is in the foot frame. The opening's centre c
is the thumbs' midpoint, its width w their distance; c projects onto the sock path to give the
commanded arc length s_cmd. The rim's progress s only moves forward, and only while the opening is
wide enough for the section it is pushed onto. Failure rules latch: the first one that fires ends the
dressing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from console.robot.state import Phase
from console.sim.scene import HEEL_ZONE_M, OPENING_PERIMETER_PER_WIDTH, FootModel

# ---- phases
TOE_PHASE_END_M = 0.05  # toe insertion ends 5 cm past the toe tip
DONE_MARGIN_M = 0.01  # done within 1 cm of the end of the path
PROGRESS_SPEED_MPS = 0.4  # fastest the fabric slides along the foot
WINDOW_BACK_M, WINDOW_AHEAD_M = 0.02, 0.05  # projection window around the progress
TOE_CONTACT_S_M = 0.01  # the toes' section the opening must clear as it reaches the toe


@dataclass(frozen=True)
class SockSpec:
    """One sock, whatever foot it goes on. The paper's (experimental setup): size 24-26 cm, 0.9 mm thick,
    transverse modulus 0.497 MPa at 100 % elongation, longitudinal 0.103 MPa at 90.9 %.

    Lengths in m. The derived widths are thumb distances (scene.OPENING_PERIMETER_PER_WIDTH converts a
    thumb-held opening's width to its perimeter)."""

    size_cm: tuple[float, float] = (24.0, 26.0)  # paper
    thickness_m: float = 0.9e-3  # paper
    transverse_modulus_pa: float = 0.497e6  # paper, at 100 % elongation
    transverse_elongation: float = 1.0  # paper: the elongation the transverse modulus was measured at
    longitudinal_elongation: float = 0.909  # paper: 0.103 MPa at 90.9 % elongation
    # assumed: the relaxed opening (cuff) of a 24-26 cm sock, 185 mm round (9 cm laid flat); at the
    # paper's 100 % it passes the heel-ankle girth (330-375 mm) of the largest feet of its size and
    # of the cohort with the slide's 15 %
    relaxed_opening_m: float = 0.185
    band_height_m: float = 0.037  # assumed: the cuff's depth the thumbs stretch (a cuff is 3-5 cm deep)
    cuff_hold_m: float = 0.033  # assumed: fabric between the thumbs' hold and the rim that can give

    @property
    def rest_width(self) -> float:
        """Thumb distance (m) of the relaxed opening."""
        return self.relaxed_opening_m / OPENING_PERIMETER_PER_WIDTH

    @property
    def drop_strain(self) -> float:
        """Strain of the opening past which it slips off the thumbs: the paper's transverse elongation,
        taken as the usable limit of the knit (assumed: beyond the tested 100 % it is not elastic)."""
        return self.transverse_elongation

    @property
    def hoop_k_n(self) -> float:
        """Force (N) on each thumb per unit strain of the opening: the two strands of the loop round a
        thumb, each carrying modulus x thickness x band height x strain."""
        return 2.0 * self.transverse_modulus_pa * self.thickness_m * self.band_height_m

    @property
    def longitudinal_give_m(self) -> float:
        """How far the thumbs can pull ahead of a caught rim before the fabric stops giving: the held
        cuff at the paper's longitudinal elongation (3.0 cm)."""
        return self.longitudinal_elongation * self.cuff_hold_m


PAPER_SOCK = SockSpec()

# ---- failure rules (names are the judge's failure modes); the sources beside each
MISALIGNED_LATERAL_M = 0.025  # prototype: at toe contact
MISALIGNED_VERTICAL_M = 0.03  # prototype-style: the centre passes the toe this far above or below the path
MISALIGNED_TILT = 0.35  # prototype: |dx| / w at toe contact
TOENAIL_CATCH_M = 0.015  # assumed (a big toe's nail is about 1.5 cm long): a too-narrow opening pushed
#                          this far past where its rim stopped on the toes rides onto the nail and catches
TOE_PUSH_N = 4.0  # assumed: the rim's push on the toes while they go in (the insertion drag, 3-5 N)
MAX_ANKLE_DEFLECTION_RAD = math.radians(6.0)  # assumed: the most the foot pitches under the sock's pull
SNAG_STALL_LAG_M = PAPER_SOCK.longitudinal_give_m  # 3.0 cm: the opening runs this far ahead of a caught rim
HEEL_CATCH_BEFORE_M = (0.08, 0.005)  # prototype: window before the heel where lifting catches the heel
HEEL_CATCH_LIFT_M = 0.035  # prototype: opening centre above the sole's path at the rim
ARM_COLLISION_M = 0.01  # closest left-right arm/hand surfaces
HOLD_WIDTH_PER_REST = 1.2  # the opening goes on the thumbs once they come this close
FORCE_LIMIT_N = 35.0  # assumed: any thumb force; above the sock's own 33 N at its 100 % (so the rule flags
#                      pulling against the foot or the arms, while overstretching drops the sock); paper peak 22 N
TORQUE_LIMIT_FRACTION = 0.8  # any arm joint torque, of its rating

FAILURES = ("misaligned_approach", "toe_snag", "snag_stall", "heel_catch", "arm_collision", "sock_dropped",
            "excessive_force")

# ---- tactile force model: hoop tension from the sock's modulus (SockSpec.hoop_k_n), friction
FRICTION_MU = 0.58  # friction / tension at full coverage; grows with sqrt(covered fraction), fitted to 21/22 N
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
    rim_lift: float = 0.0  # centre above the sole's path at the rim (the progress)
    contact: bool = False  # the opening has reached the toe
    held: bool = False  # the opening sits on both thumbs (once they first come within the drop width)
    snagged: bool = False
    failure: str | None = None
    failure_tick: int | None = None
    tick: int = 0


class SockModel:
    """The rules for one sock on one foot. Stateless: ``step`` maps (state, thumbs) to the next state.

    The sock is ``spec`` (the paper's for every foot); the foot sets the girths it must pass. How the
    thumbs grip the opening: ``grip_offset_m`` puts the opening's centre off the thumbs' midpoint along
    the line from the right thumb to the left (one thumb took more fabric), and ``rest_width_scale`` is
    the unstretched opening as gripped over the spec's (more or less fabric folded between the thumbs).
    ``ankle_stiffness`` (Nm/rad) sets how far the toes give toward an opening that meets them off centre."""

    def __init__(self, foot: FootModel, grip_offset_m: float = 0.0, rest_width_scale: float = 1.0,
                 ankle_stiffness: float = 40.0, spec: SockSpec = PAPER_SOCK) -> None:
        self.foot = foot
        self.spec = spec
        self.grip_offset_m = float(grip_offset_m)
        self.rest_width = spec.rest_width * float(rest_width_scale)
        self.drop_width = self.rest_width * (1.0 + spec.drop_strain)
        self.ankle_stiffness = float(ankle_stiffness)
        toe_lever = float(np.linalg.norm(foot.path[0]))
        # how far the toes follow an off-centre opening: the rim's push bends the ankle (capped at its give)
        self.toe_give = min(TOE_PUSH_N * toe_lever ** 2 / self.ankle_stiffness, toe_lever * math.sin(MAX_ANKLE_DEFLECTION_RAD))

    def required_width(self, s: float) -> float:
        return self.foot.required_width(s)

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
        # the height above the sole's path at the rim, whatever leg the centre projects onto: a lifted
        # opening can never skip the heel by projecting onto the shin
        s_rim = min(max(st.progress, 0.0), self.foot.s_heel)
        rim_lift = float((c - self.foot.path_point(s_rim)) @ self.foot.path_up(min(s_rim, self.foot.s_heel - 1e-6)))
        held = st.held or w <= HOLD_WIDTH_PER_REST * self.rest_width
        return replace(st, s_cmd=s_cmd, width=w, stretch=w / self.rest_width, tilt=tilt,
                       lateral=abs(float(off[1])), lift=lift, rim_lift=rim_lift, held=held)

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

    def usable_width(self, g: SockState, s: float) -> float:
        """The opening's width that clears the section at s: at the toe, an opening off the toes' centre
        line (up or down) loses twice the offset the toes cannot follow (a stiff ankle gives less)."""
        if s >= TOE_PHASE_END_M:
            return g.width
        return g.width - 2.0 * max(0.0, abs(g.lift) - self.toe_give)

    def step(self, st: SockState, thumbs_foot: np.ndarray, dt: float) -> SockState:
        """Advance one tick from the thumb-tip positions (2, 3) in the foot frame (left, right).

        The rim moves forward only while the opening clears the section it is pushed onto; a caught rim
        (pushed on while too narrow) fails by where it is caught: on the toes past a nail's length
        (toe_snag), at the heel past the fabric's give (heel_catch), elsewhere past the fabric's give
        (snag_stall). Lifting the opening before the rim has passed the heel catches the heel too."""
        f = self.foot
        tick = st.tick + 1
        g = self._geometry(st, thumbs_foot, st.contact)
        if st.failure is not None or not g.held:  # latched failure, or not yet on the thumbs: nothing moves
            return replace(g, tick=tick, snagged=False, phase=st.phase)
        fail = None
        contact = st.contact
        s = st.progress
        snagged = False
        if not contact:
            s = min(g.s_cmd, 0.0)
            if g.s_cmd >= 0.0:
                contact = True
                s = 0.0
                if (g.lateral > MISALIGNED_LATERAL_M or abs(g.lift) > MISALIGNED_VERTICAL_M
                        or g.tilt > MISALIGNED_TILT):
                    fail = "misaligned_approach"
                elif self.usable_width(g, 0.0) < f.required_width(TOE_CONTACT_S_M):
                    fail = "toe_snag"
        if contact and fail is None:
            pushing = g.s_cmd > s
            under = self.usable_width(g, g.s_cmd) < f.required_width(max(g.s_cmd, 0.0))
            if pushing and not under:
                s = min(g.s_cmd, s + PROGRESS_SPEED_MPS * dt, f.s_end)
            snagged = pushing and under
            lag = g.s_cmd - s
            phase_now = self.phase_of(s, True)
            at_heel = g.s_cmd >= f.s_heel - HEEL_ZONE_M and s < f.s_heel
            lo, hi = f.s_heel - HEEL_CATCH_BEFORE_M[0], f.s_heel - HEEL_CATCH_BEFORE_M[1]
            if phase_now == Phase.TOE_INSERTION and snagged and lag > TOENAIL_CATCH_M:
                fail = "toe_snag"
            elif lo < s < hi and g.rim_lift > HEEL_CATCH_LIFT_M:
                fail = "heel_catch"  # lifted before the heel had passed
            elif snagged and at_heel and lag > SNAG_STALL_LAG_M:
                fail = "heel_catch"  # the heel holds the rim while the arms go on
            elif phase_now in (Phase.TOE_TO_HEEL, Phase.HEEL_TO_ANKLE) and snagged and lag > SNAG_STALL_LAG_M:
                fail = "snag_stall"
        if fail is None and g.width > self.drop_width:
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
        T = self.spec.hoop_k_n * strain
        F = np.stack([T * u, -T * u])
        if st.contact and st.failure is None and st.phase != Phase.DONE and st.s_cmd >= st.progress - 0.005:
            covered = min(max(st.progress / self.foot.s_end, 0.0), 1.0)
            drag = FRICTION_MU * T * math.sqrt(covered) + (SNAG_FORCE_N if st.snagged else 0.0)
            F = F - drag * self.foot.path_tangent(st.progress)[None, :]
        return F + rng.normal(0.0, FORCE_NOISE_N, size=(2, 3))
