"""A counterbalanced trial schedule: condition blocks ordered per participant by a balanced Latin square.

A condition is (method, background); each block holds ``trials_per_condition`` consecutive trials.
The block order of participant ``n`` is row ``n`` of a Williams design, so across participants every
condition appears in every position equally often and follows every other condition equally often
(first-order carry-over balance; an odd number of conditions needs 2k rows, the square and its mirror).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from console.errors import UserError
from console.trials.store import BACKGROUNDS, METHODS


@dataclass(frozen=True)
class ScheduledTrial:
    method: str  # METHODS
    background: str  # BACKGROUNDS
    trial_index: int  # 1-based within its block
    variant: str = ""  # the ablation variant for method "ablation"

    @property
    def label(self) -> str:
        name = f"{self.method}:{self.variant}" if self.variant else self.method
        return f"{name} / {self.background} #{self.trial_index}"


def williams_row(k: int, row: int) -> list[int]:
    """Row ``row`` of a balanced Latin square over conditions 0..k-1 (rows repeat every k, or 2k if k odd)."""
    if k < 1:
        raise UserError("a schedule needs at least one condition")
    first = [0]
    lo, hi = 1, k - 1
    for j in range(1, k):
        if j % 2 == 1:
            first.append(lo)
            lo += 1
        else:
            first.append(hi)
            hi -= 1
    period = k if k % 2 == 0 else 2 * k
    r = row % period
    seq = [(c + r) % k for c in first]
    return seq[::-1] if r >= k else seq


def _parse_method(text: str) -> tuple[str, str]:
    method, _, variant = text.partition(":")
    if method not in METHODS:
        raise UserError(f"unknown method {method!r}; methods: {', '.join(METHODS)}")
    if variant and method != "ablation":
        raise UserError(f"only 'ablation' takes a variant, got {text!r}")
    return method, variant


@dataclass
class TrialSchedule:
    """The ordered trials of one participant and how far the participant has come.

    Mutable on purpose (the Trials panel advances it); ``slots`` never changes."""

    participant_id: str
    slots: tuple[ScheduledTrial, ...]
    position: int = 0

    @property
    def current(self) -> ScheduledTrial | None:
        return self.slots[self.position] if self.position < len(self.slots) else None

    @property
    def done(self) -> bool:
        return self.position >= len(self.slots)

    @property
    def remaining(self) -> tuple[ScheduledTrial, ...]:
        return self.slots[self.position :]

    def next(self) -> ScheduledTrial:
        """The trial to run now; advances the position."""
        if self.done:
            raise UserError(f"participant {self.participant_id} has finished all {len(self.slots)} trials")
        slot = self.slots[self.position]
        self.position += 1
        return slot

    def resume(self, logged: Iterable) -> TrialSchedule:
        """Set the position to the first slot without a logged trial (objects with method, background,
        trial_index and variant, e.g. ``Trial``); returns self."""
        seen = {(t.method, t.variant, t.background, t.trial_index) for t in logged}
        self.position = len(self.slots)
        for i, s in enumerate(self.slots):
            if (s.method, s.variant, s.background, s.trial_index) not in seen:
                self.position = i
                break
        return self


def make_schedule(
    participant_id: str,
    participant_number: int,
    methods: Sequence[str] = ("ours", "ACT"),
    backgrounds: Sequence[str] = BACKGROUNDS,
    trials_per_condition: int = 5,
) -> TrialSchedule:
    """The schedule of the ``participant_number``-th participant (0-based, in enrolment order).

    ``methods`` are METHODS names, ``"ablation:<variant>"`` for an ablated model."""
    if not methods or not backgrounds:
        raise UserError("a schedule needs at least one method and one background")
    if (
        isinstance(trials_per_condition, bool)
        or not isinstance(trials_per_condition, int)
        or trials_per_condition < 1
    ):
        raise UserError(f"trials per condition must be a positive integer, got {trials_per_condition!r}")
    if participant_number < 0:
        raise UserError("participant number must be >= 0")
    parsed = [_parse_method(m) for m in methods]
    for b in backgrounds:
        if b not in BACKGROUNDS:
            raise UserError(f"unknown background {b!r}; backgrounds: {', '.join(BACKGROUNDS)}")
    conditions = [(m, v, b) for m, v in parsed for b in backgrounds]
    if len(set(conditions)) != len(conditions):
        raise UserError("a method or background is listed twice")
    slots = tuple(
        ScheduledTrial(conditions[c][0], conditions[c][2], i, conditions[c][1])
        for c in williams_row(len(conditions), participant_number)
        for i in range(1, trials_per_condition + 1)
    )
    return TrialSchedule(participant_id, slots)
