"""The paper's success criteria, judged from the world after an episode of 300 control ticks.

insert_success: the toe insertion succeeded (the sock got past the toe-insertion phase without a
misaligned approach or a toe snag). dress_success: inserted, no failure of any kind (the arms did not
interfere), past the heel, at the ankle, and still there at the last tick. The judge also keeps the
per-phase maximum thumb tactile force (N, the larger of the two thumbs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.robot.state import Phase
from console.sim.sock import SockState

EPISODE_TICKS = 300
TACTILE_PHASES = (Phase.TOE_INSERTION, Phase.TOE_TO_HEEL, Phase.HEEL_TO_ANKLE)
INSERT_FAILURES = ("misaligned_approach", "toe_snag")


def episode_flags(sock: SockState) -> tuple[bool, bool]:
    """(insert_success, dress_success) of a sock state as it stands."""
    insert = sock.contact and sock.phase >= Phase.TOE_TO_HEEL and sock.failure not in INSERT_FAILURES
    if sock.failure in INSERT_FAILURES:
        insert = False
    dress = insert and sock.failure is None and sock.phase == Phase.DONE
    return bool(insert), bool(dress)


@dataclass(frozen=True)
class JudgeResult:
    """Outcome of one episode. ``max_tactile_n``: per phase (toe, toe-heel, heel-ankle) maximum thumb
    force in N (0 where the phase was never reached); ``failure``: the first failure rule that fired."""

    insert_success: bool
    dress_success: bool
    failure: str | None
    failure_tick: int | None
    ticks: int
    final_phase: Phase
    final_progress_m: float
    max_tactile_n: tuple[float, float, float]

    def to_dict(self) -> dict:
        return {"insert_success": self.insert_success, "dress_success": self.dress_success,
                "failure": self.failure, "failure_tick": self.failure_tick, "ticks": self.ticks,
                "final_phase": self.final_phase.name.lower(), "final_progress_m": round(self.final_progress_m, 4),
                "max_tactile_toe_n": round(self.max_tactile_n[0], 3),
                "max_tactile_toe_heel_n": round(self.max_tactile_n[1], 3),
                "max_tactile_heel_ankle_n": round(self.max_tactile_n[2], 3)}


class Judge:
    """Feed it every WorldStep of an episode (``observe``), then ``result()``."""

    def __init__(self, episode_ticks: int = EPISODE_TICKS) -> None:
        self.episode_ticks = episode_ticks
        self._max = np.zeros(3)
        self._last: SockState | None = None
        self._ticks = 0

    def observe(self, step) -> None:
        """One tick's world step (needs ``.sock`` and ``.tactile``)."""
        self._ticks += 1
        self._last = step.sock
        phase = step.sock.phase
        if phase in TACTILE_PHASES:
            k = TACTILE_PHASES.index(phase)
            self._max[k] = max(self._max[k], float(np.max(step.tactile)))

    def result(self) -> JudgeResult:
        if self._last is None:
            raise ValueError("the judge saw no ticks")
        s = self._last
        insert, dress = episode_flags(s)
        dress = dress and self._ticks >= self.episode_ticks
        return JudgeResult(insert, dress, s.failure, s.failure_tick, self._ticks, s.phase, float(s.progress),
                           tuple(float(v) for v in self._max))
