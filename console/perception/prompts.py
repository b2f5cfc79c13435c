"""Operator prompts: clicked points (and an optional box) per object, in image pixels.

A ``PromptSet`` is immutable: the UI thread builds a new one per click (``add``/``undo``/``clear``) and
hands it to the pipeline, which applies it on the control thread. Pixels: ``u`` to the right, ``v`` down,
(0, 0) the top-left corner of the top-left pixel, so a click at pixel column c has ``c <= u < c + 1``.
Stored with episodes and trials as ``{obj: [[u, v, 1|0], ...]}`` (``EpisodeMeta.prompts``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from console.errors import UserError
from console.robot.state import OBJECTS


@dataclass(frozen=True)
class PromptPoint:
    """One click: ``positive`` marks the object, a negative point marks "not this object"."""

    u: float  # px, column coordinate
    v: float  # px, row coordinate
    positive: bool


@dataclass(frozen=True)
class ObjectPrompt:
    """All prompts for one object, in click order."""

    obj: str
    points: tuple[PromptPoint, ...] = ()
    box: tuple[float, float, float, float] | None = None  # (u0, v0, u1, v1) px, or None

    @property
    def has_positive(self) -> bool:
        return any(p.positive for p in self.points) or self.box is not None

    @property
    def empty(self) -> bool:
        return not self.points and self.box is None


def _check_object(obj: str) -> None:
    if obj not in OBJECTS:
        raise UserError(f"unknown object {obj!r}: expected one of {', '.join(OBJECTS)}")


def _check_pixel(u: float, v: float, size: tuple[int, int]) -> None:
    h, w = size
    if not (math.isfinite(u) and math.isfinite(v) and 0.0 <= u < w and 0.0 <= v < h):
        raise UserError(f"click ({u:g}, {v:g}) is outside the {w}x{h} camera image")


@dataclass(frozen=True)
class PromptSet:
    """Prompts for every object of ``OBJECTS``, for an image of ``size`` = (H, W) pixels."""

    size: tuple[int, int]  # (H, W) px of the image the clicks refer to
    objects: tuple[ObjectPrompt, ...] = field(default=())

    def __post_init__(self) -> None:
        h, w = self.size
        if h <= 0 or w <= 0:
            raise UserError(f"image size must be positive, got {w}x{h}")
        given = {p.obj: p for p in self.objects}
        for obj in given:
            _check_object(obj)
        if len(given) != len(self.objects):
            raise UserError("each object may appear only once in a prompt set")
        for p in given.values():
            for pt in p.points:
                _check_pixel(pt.u, pt.v, self.size)
            if p.box is not None:
                u0, v0, u1, v1 = p.box
                _check_pixel(u0, v0, self.size)
                _check_pixel(min(u1, w - 1e-6), min(v1, h - 1e-6), self.size)
                if not (u1 > u0 and v1 > v0):
                    raise UserError(f"box {p.box} for {p.obj!r} must have u1 > u0 and v1 > v0")
        # Canonical form: one entry per object, OBJECTS order.
        object.__setattr__(self, "objects", tuple(given.get(o, ObjectPrompt(o)) for o in OBJECTS))

    # ---- reading -----------------------------------------------------------------------------
    def get(self, obj: str) -> ObjectPrompt:
        _check_object(obj)
        return self.objects[OBJECTS.index(obj)]

    @property
    def empty(self) -> bool:
        return all(p.empty for p in self.objects)

    def missing(self) -> tuple[str, ...]:
        """Objects without a positive prompt (they cannot be tracked)."""
        return tuple(p.obj for p in self.objects if not p.has_positive)

    def require_complete(self) -> None:
        """Raise a ``UserError`` naming the first object that has no positive click."""
        missing = self.missing()
        if missing:
            raise UserError(f"no prompt for {missing[0]!r}: click it on the camera image first")

    # ---- editing (each returns a new set) ------------------------------------------------------
    def _replace(self, prompt: ObjectPrompt) -> PromptSet:
        return PromptSet(self.size, tuple(prompt if p.obj == prompt.obj else p for p in self.objects))

    def add(self, obj: str, u: float, v: float, positive: bool = True) -> PromptSet:
        p = self.get(obj)
        _check_pixel(u, v, self.size)
        return self._replace(ObjectPrompt(obj, (*p.points, PromptPoint(float(u), float(v), bool(positive))), p.box))

    def with_box(self, obj: str, box: tuple[float, float, float, float] | None) -> PromptSet:
        p = self.get(obj)
        return self._replace(ObjectPrompt(obj, p.points, None if box is None else tuple(map(float, box))))

    def undo(self, obj: str) -> PromptSet:
        """Drop the object's last click (no-op when it has none)."""
        p = self.get(obj)
        return self._replace(ObjectPrompt(obj, p.points[:-1], p.box))

    def clear(self, obj: str | None = None) -> PromptSet:
        """Drop the object's prompts, or every object's when ``obj`` is None."""
        if obj is None:
            return PromptSet(self.size)
        self.get(obj)
        return self._replace(ObjectPrompt(obj))

    # ---- storage -----------------------------------------------------------------------------
    def to_json(self) -> dict[str, list[list[float]]]:
        """``{obj: [[u, v, 1|0], ...]}`` for every object that has points (JSON-serialisable)."""
        return {p.obj: [[pt.u, pt.v, 1 if pt.positive else 0] for pt in p.points] for p in self.objects if p.points}

    @classmethod
    def from_json(cls, data: dict | str, size: tuple[int, int]) -> PromptSet:
        """Inverse of ``to_json`` (also accepts the JSON text); bad entries raise ``UserError``."""
        if isinstance(data, str):
            try:
                data = json.loads(data)
            except json.JSONDecodeError as err:
                raise UserError(f"prompts are not valid JSON: {err.msg}") from None
        if not isinstance(data, dict):
            raise UserError("prompts must be a mapping {object: [[u, v, 1|0], ...]}")
        objects = []
        for obj, rows in data.items():
            _check_object(obj)
            points = []
            for row in rows if isinstance(rows, list) else [None]:
                if not (isinstance(row, list | tuple) and len(row) == 3 and row[2] in (0, 1)):
                    raise UserError(f"prompt for {obj!r} must be [u, v, 1|0], got {row!r}")
                points.append(PromptPoint(float(row[0]), float(row[1]), row[2] == 1))
            objects.append(ObjectPrompt(obj, tuple(points)))
        return cls(tuple(size), tuple(objects))
