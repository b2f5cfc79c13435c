"""The dressing scene: condition, parametric foot on its footrest, and the floor/wall backgrounds.

Frames: the world is the robot's (floor under the base, x forward, y left, z up). The **foot frame**
has its origin at the heel contact on the footrest, x along the foot toward the toes, z up from the
sole, y = z cross x (the robot's right). The toes point at the robot and are raised by the foot angle,
a rotation about the lateral axis through the heel contact. Foot proportions come from ANSUR II ratios
(notes/sim.md section 3); everything scales with the foot length L. The sock does not: one sock
(sock.py, the paper's) dresses every foot, and the foot only sets the girths it must pass.
"""

from __future__ import annotations

import functools
import math
import zlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from console.errors import UserError
from console.robot.state import ObjectId
from console.sim.shapes import Shape, frame_from_axis

if TYPE_CHECKING:
    from console.sim.variation import TrialVariation

FOOTREST_TOP_Z = 0.45  # m, the paper's seat and footrest height
HEEL_X = 0.52  # m, heel contact in front of the base centre (reachable band 0.45-0.65, notes/airec.md)
FOOT_LENGTH_RANGE_CM = (15.0, 32.0)
FOOT_ANGLE_RANGE_DEG = (0.0, 80.0)
ANKLE_STIFFNESS_RANGE = (5.0, 1000.0)  # Nm/rad
FOOT_BREADTH_RATIO = 0.376  # foot breadth / foot length, ANSUR II mean (notes/sim.md section 3)
HEEL_BREADTH_RATIO = 0.269  # heel breadth / foot length, ANSUR II mean
FOOT_BREADTH_RATIO_RANGE = (0.33, 0.43)  # accepted per participant: ANSUR II mean +-3 SD (SD assumed 0.017)
FOOT_HEIGHT_SCALE_RANGE = (0.8, 1.2)  # accepted factor on the foot's dorsal heights (assumed: arch/instep spread)
SHIN_TILT_DEG = 15.0  # the shin leans back from the foot's z axis (ankle a little plantar-flexed)
# ---- girths the sock passes over (mm = a + b * L_mm, ANSUR II fits, notes/sim.md section 3)
BALL_GIRTH_MM = (45.8, 0.754)  # ANSUR II
HEEL_ANKLE_GIRTH_MM = (30.0, 1.150)  # ANSUR II; the diagonal round the heel, the largest the opening passes
ANKLE_GIRTH_MM = (82.6, 0.541)  # ANSUR II
BALL_X_PER_L = 0.74  # ball of the foot from the heel, ANSUR II ball-of-foot length / foot length
INSTEP_X_PER_L = 0.55  # assumed: where the instep girth (about the ball's) is reached
INSTEP_PER_BALL_GIRTH = 1.02  # assumed: instep girth over ball girth (not in ANSUR II's foot set)
TOE_PER_BALL_GIRTH = 0.6  # the toes' section at the path's toe point: the note's 0.25 L toe width and an
#                          assumed 0.08 L toe height, as an ellipse's perimeter, over the ball girth's
HEEL_ZONE_M = 0.03  # assumed: the opening passes the heel-ankle girth while its rim rounds the heel
# ---- how an opening held by two thumbs passes a girth (the geometry of any thumb-held opening)
OPENING_PERIMETER_PER_WIDTH = 2.55  # the opening is an ellipse w/2 x 0.3 w (as world.sock_shapes draws it):
#                                     perimeter 2.55 w (Ramanujan)
SLIDE_STRETCH = 0.15  # the prototype's allowance: the foot pushes the sliding rim out 15 % past what the thumbs hold

SOCK_RGB = (0.15, 0.25, 0.75)
SKIN_TONES: dict[str, tuple[float, float, float]] = {
    "mannequin": (0.86, 0.74, 0.62),
    "light": (0.92, 0.76, 0.66),
    "medium": (0.78, 0.58, 0.45),
    "tan": (0.66, 0.47, 0.33),
    "brown": (0.48, 0.32, 0.22),
    "dark": (0.32, 0.21, 0.15),
}


@dataclass(frozen=True)
class BackgroundSpec:
    """A procedural floor/wall texture: pattern kind, colours, pattern period (texels), noise sigma.

    ``distract`` adds patches near the sock colour and/or near the episode's skin colour (hue +-10 deg)
    so RGB-only segmentation is challenged; ground truth still comes from the renderer's ids.
    """

    pattern: str  # "checker", "stripes", "noise", "patches"
    colours: tuple[tuple[float, float, float], ...]
    period: int = 16
    noise: float = 0.0
    distract: tuple[str, ...] = ()  # subset of ("sock", "skin")


BACKGROUNDS: dict[str, BackgroundSpec] = {
    "known": BackgroundSpec("checker", ((0.62, 0.62, 0.60), (0.45, 0.45, 0.44)), period=32),
    "unknown_1": BackgroundSpec("checker", ((0.80, 0.20, 0.15), (0.95, 0.85, 0.30)), period=64, noise=0.05),
    "unknown_2": BackgroundSpec("checker", ((0.10, 0.45, 0.20), (0.70, 0.75, 0.70)), period=8, noise=0.15),
    "unknown_3": BackgroundSpec("stripes", ((0.90, 0.90, 0.92), SOCK_RGB), period=24, noise=0.05,
                                distract=("sock",)),
    "unknown_4": BackgroundSpec("noise", ((0.35, 0.25, 0.20), (0.75, 0.60, 0.45)), period=16, noise=0.10,
                                distract=("skin",)),
    "unknown_5": BackgroundSpec("patches", ((0.25, 0.25, 0.30), (0.55, 0.50, 0.45)), period=32, noise=0.08,
                                distract=("sock", "skin")),
    "unknown_6": BackgroundSpec("stripes", ((0.55, 0.35, 0.20), (0.70, 0.50, 0.30)), period=6, noise=0.15,
                                distract=("skin",)),
}
UNKNOWN_BACKGROUNDS: tuple[str, ...] = tuple(n for n in BACKGROUNDS if n.startswith("unknown_"))
TEXTURE_SIZE = 256  # texels per side
TEXTURE_METRES = 2.0  # one texture tile covers this many metres of floor or wall


def expand_backgrounds(names: list[str] | tuple[str, ...]) -> list[str]:
    """Expand the group name ``unknown`` to every unknown background; check each name."""
    out: list[str] = []
    for name in names:
        if name == "unknown":
            out.extend(UNKNOWN_BACKGROUNDS)
        elif name in BACKGROUNDS:
            out.append(name)
        else:
            raise UserError(f"unknown background {name!r}; known: known, unknown, {', '.join(UNKNOWN_BACKGROUNDS)}")
    return out


@dataclass(frozen=True)
class SceneCondition:
    """One experimental condition of the scene. Validated on construction (UserError naming the field).

    ``skin_tone`` is an (r, g, b) triple in 0..1 or a name of ``SKIN_TONES``; ``ankle_stiffness`` Nm/rad
    is how much the foot pitches about the heel under the sock's pull. ``foot_breadth_ratio`` (breadth
    / length) and ``foot_height_scale`` (factor on the dorsal heights) fix one person's foot shape;
    None (the default) lets each trial draw them from the anthropometric spread (variation.py).
    """

    foot_length_cm: float = 19.0
    foot_angle_deg: float = 40.0
    skin_tone: tuple[float, float, float] | str = "mannequin"
    background: str = "known"
    ankle_stiffness: float = 40.0
    foot_breadth_ratio: float | None = None
    foot_height_scale: float | None = None

    def __post_init__(self) -> None:
        lo, hi = FOOT_LENGTH_RANGE_CM
        if not isinstance(self.foot_length_cm, (int, float)) or not lo <= float(self.foot_length_cm) <= hi:
            raise UserError(f"foot_length_cm must be within {lo:g}-{hi:g} cm, got {self.foot_length_cm!r}")
        lo, hi = FOOT_ANGLE_RANGE_DEG
        if not isinstance(self.foot_angle_deg, (int, float)) or not lo <= float(self.foot_angle_deg) <= hi:
            raise UserError(f"foot_angle_deg must be within {lo:g}-{hi:g} deg, got {self.foot_angle_deg!r}")
        if self.background not in BACKGROUNDS:
            raise UserError(f"background {self.background!r} is not one of {', '.join(BACKGROUNDS)}")
        lo, hi = ANKLE_STIFFNESS_RANGE
        if not isinstance(self.ankle_stiffness, (int, float)) or not lo <= float(self.ankle_stiffness) <= hi:
            raise UserError(f"ankle_stiffness must be within {lo:g}-{hi:g} Nm/rad, got {self.ankle_stiffness!r}")
        for name, (lo, hi) in (("foot_breadth_ratio", FOOT_BREADTH_RATIO_RANGE),
                               ("foot_height_scale", FOOT_HEIGHT_SCALE_RANGE)):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= float(v) <= hi):
                raise UserError(f"{name} must be within {lo:g}-{hi:g} (or None: drawn per trial), got {v!r}")
        if isinstance(self.skin_tone, str):
            if self.skin_tone not in SKIN_TONES:
                raise UserError(f"skin_tone {self.skin_tone!r} is not one of {', '.join(SKIN_TONES)} or (r, g, b)")
        else:
            rgb = tuple(self.skin_tone)
            if len(rgb) != 3 or not all(isinstance(c, (int, float)) and 0.0 <= c <= 1.0 for c in rgb):
                raise UserError(f"skin_tone must be a name or three values in 0..1, got {self.skin_tone!r}")
            object.__setattr__(self, "skin_tone", tuple(float(c) for c in rgb))

    @property
    def skin_rgb(self) -> tuple[float, float, float]:
        return SKIN_TONES[self.skin_tone] if isinstance(self.skin_tone, str) else self.skin_tone

    @property
    def foot_length_m(self) -> float:
        return float(self.foot_length_cm) / 100.0

    def label(self) -> dict:
        """The condition as flat JSON-able values (for by-condition tables)."""
        return {"foot_length_cm": float(self.foot_length_cm), "foot_angle_deg": float(self.foot_angle_deg),
                "background": self.background}


@dataclass(frozen=True)
class FootModel:
    """The parametric foot of one trial: dimensions (m), the sock path, and the pose on the footrest.

    The sock path runs in the foot frame from the toe tip (s = 0) back to the heel (s = ``s_heel``), then
    up the shin to ``s_end``; it extends straight beyond the toe for s < 0 (the approach). It passes
    through the middle of each cross-section, where the opening's centre goes. ``breadth_ratio`` and
    ``height_scale`` shape the foot for its length (the girth the sock must pass grows with both);
    ``heel_offset`` (x, y m on the footrest) and ``yaw_rad`` (about the vertical) place it.
    """

    length: float  # L, m
    angle_rad: float
    breadth_ratio: float = FOOT_BREADTH_RATIO
    height_scale: float = 1.0
    heel_offset: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    breadth: float = field(init=False)
    heel_breadth: float = field(init=False)
    girth_scale: float = field(init=False)  # the cross-sections' girth over the nominal foot's
    ball_girth: float = field(init=False)  # m, the sections' girths (ANSUR II fits for L, times girth_scale)
    heel_ankle_girth: float = field(init=False)
    ankle_girth: float = field(init=False)  # the leg's, not scaled with the foot's breadth
    ankle_radius: float = field(init=False)
    calf_radius: float = field(init=False)
    path: np.ndarray = field(init=False)  # (3, 3) toe tip, heel, shin end in the foot frame
    shin_dir: np.ndarray = field(init=False)  # (3,) unit, foot frame
    s_heel: float = field(init=False)
    s_end: float = field(init=False)

    SHIN_TRAVEL = 0.13  # m of sock travel up the shin past the heel (notes/sim.md section 4)

    def __post_init__(self) -> None:
        L = self.length
        mm = L * 1000.0
        h = self.height_scale
        widen = self.breadth_ratio / FOOT_BREADTH_RATIO
        put = functools.partial(object.__setattr__, self)
        put("breadth", self.breadth_ratio * L)
        put("heel_breadth", HEEL_BREADTH_RATIO * L * widen)
        put("girth_scale", 0.5 * (widen + h))  # an ellipse's girth grows about with the mean of its axes
        put("ball_girth", (BALL_GIRTH_MM[0] + BALL_GIRTH_MM[1] * mm) / 1000.0 * self.girth_scale)
        put("heel_ankle_girth", (HEEL_ANKLE_GIRTH_MM[0] + HEEL_ANKLE_GIRTH_MM[1] * mm) / 1000.0 * self.girth_scale)
        put("ankle_girth", (ANKLE_GIRTH_MM[0] + ANKLE_GIRTH_MM[1] * mm) / 1000.0)
        put("ankle_radius", (82.6 + 0.541 * mm) / 1000.0 / (2 * math.pi))
        put("calf_radius", (168.7 + 0.826 * mm) / 1000.0 / (2 * math.pi))
        tilt = math.radians(SHIN_TILT_DEG)
        shin = np.array([-math.sin(tilt), 0.0, math.cos(tilt)])
        toe = np.array([0.92 * L, 0.0, 0.05 * L * h])
        heel = np.array([0.04 * L, 0.0, 0.15 * L * h])
        put("shin_dir", shin)
        put("path", np.stack([toe, heel, heel + self.SHIN_TRAVEL * shin]))
        put("s_heel", float(np.linalg.norm(heel - toe)))
        put("s_end", self.s_heel + self.SHIN_TRAVEL)

    @classmethod
    def of(cls, condition: SceneCondition, variation: TrialVariation | None = None) -> FootModel:
        """The foot of a condition; with a trial's variation, placed and shaped as that trial drew it.

        A shape the condition fixes (a participant's) wins over the nominal one; without a variation
        the foot is nominal: on the footrest's mark at the condition's angle."""
        breadth = condition.foot_breadth_ratio or FOOT_BREADTH_RATIO
        height = condition.foot_height_scale or 1.0
        if variation is None:
            return cls(condition.foot_length_m, math.radians(condition.foot_angle_deg), breadth, height)
        lo, hi = FOOT_ANGLE_RANGE_DEG
        angle = min(max(condition.foot_angle_deg + variation.angle_offset_deg, lo), hi)
        return cls(condition.foot_length_m, math.radians(angle), variation.foot_breadth_ratio or breadth,
                   variation.foot_height_scale or height, variation.heel_offset_m, math.radians(variation.yaw_deg))

    # ------------------------------------------------------------------ path
    def path_point(self, s: float) -> np.ndarray:
        """(3,) foot-frame point at arc length s (m; s < 0 beyond the toe, clipped at s_end)."""
        p0, p1, p2 = self.path
        if s <= self.s_heel:
            return p0 + (p1 - p0) * (s / self.s_heel)
        return p1 + self.shin_dir * min(s - self.s_heel, self.SHIN_TRAVEL)

    def path_tangent(self, s: float) -> np.ndarray:
        """(3,) unit direction of travel at s (foot frame)."""
        if s < self.s_heel:
            d = self.path[1] - self.path[0]
            return d / np.linalg.norm(d)
        return self.shin_dir.copy()

    def path_up(self, s: float) -> np.ndarray:
        """(3,) unit normal of the path in the foot's sagittal plane, pointing dorsal (away from the sole)."""
        t = self.path_tangent(s)
        n = np.array([-t[2], 0.0, t[0]])  # t rotated +90 deg about y': the instep side for the toe-heel leg
        if n[2] < 0:
            n = -n
        return n / np.linalg.norm(n)

    def project(self, p_foot: np.ndarray, s_lo: float = -np.inf, s_hi: float = np.inf) -> tuple[float, np.ndarray]:
        """Closest path arc length to a foot-frame point within [s_lo, s_hi], and the offset point - path(s).

        The window keeps a lifted opening from projecting onto the shin leg and skipping the heel.
        """
        p0, p1, p2 = self.path
        s_lo, s_hi = min(s_lo, self.s_end), min(s_hi, self.s_end)
        if s_hi < s_lo:
            s_hi = s_lo
        best_s, best_d = s_lo, np.inf
        for a, d, s0, s1 in ((p0, p1 - p0, -np.inf, self.s_heel), (p1, p2 - p1, self.s_heel, self.s_end)):
            lo, hi = max(s_lo, s0), min(s_hi, s1)
            if lo > hi:
                continue
            ln = float(np.linalg.norm(d))
            base = 0.0 if s0 == -np.inf else s0
            s = base + float((p_foot - a) @ d) / ln
            s = min(max(s, lo), hi)
            dist = float(np.linalg.norm(p_foot - self.path_point(s)))
            if dist < best_d:
                best_s, best_d = s, dist
        return best_s, p_foot - self.path_point(best_s)

    def girth(self, s: float) -> float:
        """Girth (m) of the foot's cross-section the sock's rim passes at arc length s: the toes'
        section growing to the ball girth, the instep, the heel-ankle girth within HEEL_ZONE_M of the
        heel, then the ankle. The foot's sections grow with its breadth and height (girth_scale)."""
        if abs(s - self.s_heel) <= HEEL_ZONE_M:
            return self.heel_ankle_girth
        if s > self.s_heel:
            return self.ankle_girth
        x = float(self.path_point(max(s, 0.0))[0]) / self.length
        toe_x = float(self.path[0][0]) / self.length
        ball, instep = self.ball_girth, INSTEP_PER_BALL_GIRTH * self.ball_girth
        if x >= BALL_X_PER_L:
            u = (toe_x - x) / (toe_x - BALL_X_PER_L)
            return TOE_PER_BALL_GIRTH * ball + (1.0 - TOE_PER_BALL_GIRTH) * ball * float(np.clip(u, 0.0, 1.0))
        u = (BALL_X_PER_L - x) / (BALL_X_PER_L - INSTEP_X_PER_L)
        return ball + (instep - ball) * float(np.clip(u, 0.0, 1.0))

    @property
    def max_girth(self) -> float:
        return max(self.heel_ankle_girth, INSTEP_PER_BALL_GIRTH * self.ball_girth, self.ankle_girth)

    def required_width(self, s: float) -> float:
        """Thumb distance (m) an opening needs to pass the section at arc length s: the girth over the
        held opening's perimeter per width, less the slide's stretch. The foot sets it, not the sock."""
        return self.girth(s) / (OPENING_PERIMETER_PER_WIDTH * (1.0 + SLIDE_STRETCH))

    @property
    def max_required_width(self) -> float:
        return self.max_girth / (OPENING_PERIMETER_PER_WIDTH * (1.0 + SLIDE_STRETCH))

    # ------------------------------------------------------------------ pose and shapes
    def T_world_foot(self, deflection_rad: float = 0.0) -> np.ndarray:
        """(4, 4) foot frame in the world; ``deflection_rad`` adds toe-down pitch from the sock's pull."""
        a = self.angle_rad - deflection_rad
        T = np.eye(4)
        T[:3, 0] = (-math.cos(a), 0.0, math.sin(a))
        T[:3, 2] = (math.sin(a), 0.0, math.cos(a))
        T[:3, 1] = np.cross(T[:3, 2], T[:3, 0])
        if self.yaw_rad:
            c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
            T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ T[:3, :3]
        T[:3, 3] = (HEEL_X + self.heel_offset[0], self.heel_offset[1], FOOTREST_TOP_Z)
        return T

    def shapes(self, T_world_foot: np.ndarray, skin_rgb: tuple[float, float, float]) -> list[Shape]:
        """The foot, ankle and calf as shapes (object id FOOT); the parts overlap like a soft body."""
        L = self.length
        fid = int(ObjectId.FOOT)

        def at(p, semi, name, kind="ellipsoid", axis=None):
            T = np.eye(4)
            if axis is not None:
                T = frame_from_axis(np.asarray(p, dtype=float), axis, np.array([1.0, 0.0, 0.0]))
            else:
                T[:3, 3] = p
            return Shape(kind, T_world_foot @ T, tuple(float(v) for v in semi), skin_rgb, fid, name)

        sh = self.shin_dir
        h = self.height_scale
        ankle_base = np.array([0.17 * L, 0.0, 0.10 * L * h])
        ankle_len = 0.15
        return [
            at((0.13 * L, 0.0, 0.10 * L * h), (0.15 * L, 0.5 * self.heel_breadth, 0.10 * L * h), "heel"),
            at((0.52 * L, 0.0, 0.095 * L * h), (0.40 * L, 0.5 * self.breadth, 0.095 * L * h), "forefoot"),
            at((0.33 * L, 0.0, 0.15 * L * h), (0.25 * L, 0.42 * self.breadth, 0.11 * L * h), "instep"),
            at(ankle_base + sh * ankle_len / 2, (self.ankle_radius, self.ankle_radius * 1.1, ankle_len / 2),
               "ankle", kind="cylinder", axis=sh),
            at(ankle_base + sh * 0.30, (self.calf_radius, self.calf_radius, 0.17), "calf", axis=sh),
        ]


def footrest_shape() -> Shape:
    """The footrest stool under the heel (object id BACKGROUND: not a prompted object)."""
    T = np.eye(4)
    T[:3, 3] = (HEEL_X + 0.12, 0.0, FOOTREST_TOP_Z / 2)
    return Shape("box", T, (0.18, 0.18, FOOTREST_TOP_Z / 2), (0.30, 0.22, 0.16), int(ObjectId.BACKGROUND),
                 "footrest")


# ---------------------------------------------------------------------- textures
def _hue_shift(rgb: tuple[float, float, float], deg: float) -> np.ndarray:
    """Rotate an RGB colour's hue by ``deg`` (about the grey axis)."""
    c = np.asarray(rgb, dtype=float)
    k = np.ones(3) / math.sqrt(3.0)
    a = math.radians(deg)
    return np.clip(c * math.cos(a) + np.cross(k, c) * math.sin(a) + k * (k @ c) * (1 - math.cos(a)), 0.0, 1.0)


@functools.lru_cache(maxsize=32)
def background_texture(name: str, skin_rgb: tuple[float, float, float]) -> np.ndarray:
    """(TEXTURE_SIZE, TEXTURE_SIZE, 3) float32 texture in 0..1; deterministic from the name (and skin)."""
    spec = BACKGROUNDS[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    n = TEXTURE_SIZE
    yy, xx = np.mgrid[0:n, 0:n]
    c0, c1 = (np.asarray(c, dtype=np.float32) for c in spec.colours)
    if spec.pattern == "checker":
        sel = ((xx // spec.period + yy // spec.period) % 2).astype(np.float32)
    elif spec.pattern == "stripes":
        sel = ((xx + yy // 3) // spec.period % 2).astype(np.float32)
    else:  # value noise (bilinear upsampled random grid); "patches" thresholds it
        g = n // spec.period + 2
        grid = rng.random((g, g)).astype(np.float32)
        fy, fx = yy / spec.period, xx / spec.period
        iy, ix = fy.astype(int), fx.astype(int)
        ty, tx = (fy - iy)[..., None], (fx - ix)[..., None]
        v = (grid[iy, ix][..., None] * (1 - tx) + grid[iy, ix + 1][..., None] * tx) * (1 - ty) + (
            grid[iy + 1, ix][..., None] * (1 - tx) + grid[iy + 1, ix + 1][..., None] * tx) * ty
        sel = v[..., 0] if spec.pattern == "noise" else (v[..., 0] > 0.5).astype(np.float32)
    tex = c0 * (1 - sel[..., None]) + c1 * sel[..., None]
    for kind in spec.distract:
        base = SOCK_RGB if kind == "sock" else skin_rgb
        for _ in range(6):
            colour = _hue_shift(base, rng.uniform(-10.0, 10.0)) * rng.uniform(0.85, 1.1)
            cy, cx = rng.integers(0, n, size=2)
            r = rng.integers(n // 16, n // 7)
            blob = (yy - cy) ** 2 + (xx - cx) ** 2 < r * r
            tex[blob] = np.clip(colour, 0.0, 1.0)
    if spec.noise > 0:
        tex = tex + rng.normal(0.0, spec.noise, tex.shape).astype(np.float32) * 0.5
    return np.clip(tex, 0.0, 1.0).astype(np.float32)
