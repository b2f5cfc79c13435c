"""A simulated cohort like the paper's: ten participants, five trials each on the known background and
five on unknown ones.

The paper evaluated on ten people with foot lengths between 23.0 and 26.5 cm; what else told them apart
(width, shape, skin, ankle flexibility) it names but does not measure. Here each participant's foot
is drawn once from the cohort seed, so results can be reported per participant and the study's
statistics (Wilcoxon, Shapiro-Wilk, d_z) apply to them as to real people. Per-trial variation
(placement, posture, camera, grip: variation.py) comes on top, from each trial's own seed.
Every spread below is a named constant with its source, or marked assumed.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from console.errors import UserError
from console.sim.scene import SKIN_TONES, UNKNOWN_BACKGROUNDS, SceneCondition

PAPER_PARTICIPANTS = 10  # paper, evaluation section
PAPER_FOOT_LENGTH_CM = (23.0, 26.5)  # paper: the shortest and the longest foot of the ten
COHORT_BREADTH_RATIO_MEAN = 0.389  # breadth / length, East-Asian adults (notes/sim.md section 3, Kouchi 1998)
COHORT_BREADTH_RATIO_SD = 0.017  # assumed (about 4 mm at 25 cm); clipped at +-2 SD
COHORT_HEIGHT_SCALE_SD = 0.06  # assumed spread of the instep/arch height; clipped at +-2 SD
COHORT_ANKLE_STIFFNESS_NM_RAD = (20.0, 120.0)  # assumed, log-uniform (the paper: limited flexibility hurt)
COHORT_SKIN_TONES = ("light", "medium", "tan")  # assumed: tones drawn along this line of SKIN_TONES
COHORT_FOOT_ANGLE_DEG = (35.0, 45.0)  # assumed: each person's natural foot angle (paper: natural posture)
BACKGROUND_GROUPS = ("known", "unknown")


@dataclass(frozen=True)
class SimParticipant:
    """One simulated person: the foot they bring to every trial."""

    participant_id: str  # "S01".."S10"
    foot_length_cm: float
    foot_breadth_ratio: float  # breadth / length
    foot_height_scale: float  # factor on the foot's dorsal heights
    skin_rgb: tuple[float, float, float]
    ankle_stiffness: float  # Nm/rad
    natural_foot_angle_deg: float  # the angle their trials are run at

    def condition(self, background: str, foot_angle_deg: float = 40.0) -> SceneCondition:
        """This person's foot on ``background`` at ``foot_angle_deg``."""
        return SceneCondition(foot_length_cm=self.foot_length_cm, foot_angle_deg=foot_angle_deg,
                              skin_tone=self.skin_rgb, background=background,
                              ankle_stiffness=self.ankle_stiffness, foot_breadth_ratio=self.foot_breadth_ratio,
                              foot_height_scale=self.foot_height_scale)


@dataclass(frozen=True)
class CohortTrial:
    """One planned trial: who, which background group, the exact condition and the episode seed."""

    participant_id: str
    background_group: str  # "known" or "unknown"
    condition: SceneCondition  # background "known" or one of UNKNOWN_BACKGROUNDS (cycled)
    seed: int


@dataclass(frozen=True)
class Cohort:
    name: str
    participants: tuple[SimParticipant, ...]

    def trials(self, per_background: int = 5, seed: int = 0) -> tuple[CohortTrial, ...]:
        """``per_background`` known then as many unknown trials per participant, participant by participant.

        The unknown backgrounds are cycled over the whole cohort, so each is used about equally; every
        trial gets its own seed from (seed, participant, group, trial number).
        """
        if not isinstance(per_background, int) or per_background < 1:
            raise UserError(f"trials per background must be at least 1, got {per_background!r}")
        out: list[CohortTrial] = []
        for p_index, p in enumerate(self.participants):
            for g_index, group in enumerate(BACKGROUND_GROUPS):
                for k in range(per_background):
                    if group == "known":
                        background = "known"
                    else:
                        background = UNKNOWN_BACKGROUNDS[(p_index * per_background + k) % len(UNKNOWN_BACKGROUNDS)]
                    out.append(CohortTrial(p.participant_id, group,
                                           p.condition(background, p.natural_foot_angle_deg),
                                           trial_seed(seed, p_index, g_index, k)))
        return tuple(out)


def trial_seed(seed: int, participant_index: int, group_index: int, trial: int) -> int:
    """A deterministic 31-bit episode seed, different for every (seed, participant, group, trial)."""
    state = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, participant_index, group_index, trial, 0xC0407])
    return int(state.generate_state(1)[0] & 0x7FFFFFFF)


def _skin_along(t: float) -> tuple[float, float, float]:
    """A skin tone at t in 0..1 along COHORT_SKIN_TONES (piecewise linear)."""
    tones = np.array([SKIN_TONES[n] for n in COHORT_SKIN_TONES])
    x = t * (len(tones) - 1)
    i = min(int(x), len(tones) - 2)
    rgb = tones[i] + (tones[i + 1] - tones[i]) * (x - i)
    return tuple(round(float(c), 4) for c in rgb)


def _foot_lengths(rng: np.random.Generator, n: int) -> list[float]:
    """n distinct lengths (0.1 cm) spanning PAPER_FOOT_LENGTH_CM: both ends, the rest drawn between."""
    lo, hi = PAPER_FOOT_LENGTH_CM
    lengths = {lo, hi}
    while len(lengths) < n:  # terminates: 34 free 0.1 cm slots for 8 draws
        lengths.add(round(float(rng.uniform(lo, hi)), 1))
    return sorted(lengths)


def _paper_participants(seed: int) -> tuple[SimParticipant, ...]:
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(b"paper")])
    n = PAPER_PARTICIPANTS
    lengths = rng.permutation(_foot_lengths(rng, n))  # ids do not follow foot size
    lo_k, hi_k = COHORT_ANKLE_STIFFNESS_NM_RAD
    out = []
    for i in range(n):
        z_breadth = float(np.clip(rng.normal(), -2.0, 2.0))
        z_height = float(np.clip(rng.normal(), -2.0, 2.0))
        out.append(SimParticipant(
            participant_id=f"S{i + 1:02d}",
            foot_length_cm=float(lengths[i]),
            foot_breadth_ratio=round(COHORT_BREADTH_RATIO_MEAN + COHORT_BREADTH_RATIO_SD * z_breadth, 4),
            foot_height_scale=round(1.0 + COHORT_HEIGHT_SCALE_SD * z_height, 4),
            skin_rgb=_skin_along(float(rng.uniform())),
            ankle_stiffness=round(math.exp(rng.uniform(math.log(lo_k), math.log(hi_k))), 1),
            natural_foot_angle_deg=round(float(rng.uniform(*COHORT_FOOT_ANGLE_DEG)), 1),
        ))
    return tuple(out)


COHORTS = {"paper": _paper_participants}


def make_cohort(name: str, seed: int = 0) -> Cohort:
    """The named cohort drawn from ``seed`` (the same seed gives the same people)."""
    if name not in COHORTS:
        raise UserError(f"unknown cohort {name!r}; known: {', '.join(COHORTS)}")
    return Cohort(name, COHORTS[name](seed))
