"""PlayStation-style gamepad -> teleop commands (the paper teleoperated with such a pad).

Pure functions over the W3C Gamepad API "standard" layout, so the same mapping serves a pad read in
the browser (navigator.getGamepads(), ``mapping == "standard"``) or on the console host:

    axes[0] left stick x (+ right)   axes[1] left stick y (+ down)
    buttons[0] Cross  -> toggle pattern        buttons[1] Circle   -> STOP
    buttons[3] Triangle -> record start/stop   buttons[4] L1 / [5] R1 held -> left / right hand only
    buttons[6] L2 (analog) -> z down           buttons[7] R2 (analog) -> z up

The operator stands behind the robot, looking where it looks: stick up = +x (toward the foot),
stick left = +y (the robot's left). Displacements are m per control tick in the world frame.
Buttons act on the press (edge), never while held, except L1/R1, which select while held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.robot.teleop import JogCommand

CROSS, CIRCLE, SQUARE, TRIANGLE, L1, R1, L2, R2 = range(8)
AXIS_LX, AXIS_LY = 0, 1


@dataclass(frozen=True)
class GamepadSample:
    """One reading of a standard-layout pad. axes in -1..1; buttons pressed flags; button_values the
    analog values 0..1 where the pad reports them (the triggers), else empty (pressed counts as 1)."""

    axes: tuple[float, ...]
    buttons: tuple[bool, ...]
    button_values: tuple[float, ...] = ()

    def axis(self, i: int) -> float:
        v = float(self.axes[i]) if i < len(self.axes) else 0.0
        return float(np.clip(v, -1.0, 1.0)) if np.isfinite(v) else 0.0

    def pressed(self, i: int) -> bool:
        return bool(self.buttons[i]) if i < len(self.buttons) else False

    def value(self, i: int) -> float:
        if i < len(self.button_values):
            v = float(self.button_values[i])
            return float(np.clip(v, 0.0, 1.0)) if np.isfinite(v) else 0.0
        return 1.0 if self.pressed(i) else 0.0


@dataclass(frozen=True)
class GamepadCommand:
    """What one pad reading asks for: a jog (None when the sticks rest), and button presses."""

    jog: JogCommand | None
    toggle_pattern: bool
    stop: bool
    toggle_record: bool
    hand: str  # "left" | "right" | "both"


def dead(v: float, deadzone: float) -> float:
    """Remove the deadzone and rescale so the output still spans 0..1 in magnitude."""
    a = abs(v)
    if a <= deadzone:
        return 0.0
    return float(np.sign(v) * (a - deadzone) / (1.0 - deadzone))


def selected_hand(sample: GamepadSample) -> str:
    left, right = sample.pressed(L1), sample.pressed(R1)
    if left and not right:
        return "left"
    if right and not left:
        return "right"
    return "both"


def displacement(sample: GamepadSample, step_m: float, deadzone: float = 0.15) -> np.ndarray:
    """(3,) m per tick in the world frame; its length is at most ``step_m``."""
    sx, sy = sample.axis(AXIS_LX), sample.axis(AXIS_LY)
    r = float(np.hypot(sx, sy))
    if r > deadzone:  # radial deadzone keeps diagonals honest
        k = dead(min(r, 1.0), deadzone) / r
        sx, sy = sx * k, sy * k
    else:
        sx = sy = 0.0
    z = dead(sample.value(R2), deadzone) - dead(sample.value(L2), deadzone)
    d = np.array([-sy, -sx, z])
    n = float(np.linalg.norm(d))
    if n > 1.0:
        d /= n
    return step_m * d


class GamepadMapper:
    """Keeps the previous sample so buttons fire once per press. One per pad; not thread-safe."""

    def __init__(self, step_m: float = 0.005, deadzone: float = 0.15) -> None:
        if step_m <= 0 or not 0 <= deadzone < 1:
            raise ValueError(f"need step_m > 0 and 0 <= deadzone < 1, got {step_m}, {deadzone}")
        self.step_m = float(step_m)
        self.deadzone = float(deadzone)
        self._prev: GamepadSample | None = None

    def update(self, sample: GamepadSample) -> GamepadCommand:
        prev = self._prev
        self._prev = sample

        def edge(i: int) -> bool:
            return sample.pressed(i) and not (prev is not None and prev.pressed(i))

        hand = selected_hand(sample)
        d = displacement(sample, self.step_m, self.deadzone)
        jog = JogCommand(hand, d) if np.any(d != 0.0) else None
        return GamepadCommand(jog=jog, toggle_pattern=edge(CROSS), stop=edge(CIRCLE),
                              toggle_record=edge(TRIANGLE), hand=hand)

    def reset(self) -> None:
        """Forget the previous sample (pad reconnected): a button held now counts as a new press."""
        self._prev = None
