"""Gamepad mapping on synthetic W3C standard-layout samples."""

from __future__ import annotations

import numpy as np
import pytest

from console.robot.gamepad import GamepadMapper, GamepadSample, displacement

NB = 17  # buttons of the standard layout


def pad(lx=0.0, ly=0.0, pressed=(), values=None) -> GamepadSample:
    buttons = tuple(i in pressed for i in range(NB))
    vals = () if values is None else tuple(values.get(i, 1.0 if i in pressed else 0.0) for i in range(NB))
    return GamepadSample(axes=(lx, ly, 0.0, 0.0), buttons=buttons, button_values=vals)


def test_stick_maps_to_world_xy_with_deadzone():
    step = 0.01
    assert displacement(pad(0.1, -0.1), step) == pytest.approx([0, 0, 0])  # inside the deadzone
    assert displacement(pad(0.0, -1.0), step) == pytest.approx([step, 0, 0])  # stick up: forward
    assert displacement(pad(-1.0, 0.0), step) == pytest.approx([0, step, 0])  # stick left: robot's left
    half = displacement(pad(0.0, 0.575), step)  # halfway past the deadzone: half a step backward
    assert half == pytest.approx([-0.5 * step, 0, 0])
    diag = displacement(pad(1.0, 1.0), step)
    assert np.linalg.norm(diag) == pytest.approx(step) and diag[0] == pytest.approx(diag[1])


def test_triggers_move_z_analog_and_digital():
    step = 0.01
    assert displacement(pad(pressed=(7,), values={7: 1.0}), step) == pytest.approx([0, 0, step])  # R2 up
    assert displacement(pad(pressed=(6,), values={6: 1.0}), step) == pytest.approx([0, 0, -step])  # L2 down
    assert displacement(pad(pressed=(6,)), step) == pytest.approx([0, 0, -step])  # no analog values
    assert displacement(pad(values={7: 0.1}), step) == pytest.approx([0, 0, 0])  # resting trigger noise
    assert displacement(pad(values={7: 0.575}), step)[2] == pytest.approx(0.5 * step)
    both = displacement(pad(0.0, -1.0, pressed=(7,)), step)
    assert np.linalg.norm(both) == pytest.approx(step)


def test_hand_selection_and_jog():
    m = GamepadMapper(step_m=0.005)
    c = m.update(pad(0.0, -1.0))
    assert c.hand == "both" and c.jog.hand == "both" and c.jog.displacement == pytest.approx([0.005, 0, 0])
    assert m.update(pad(0.0, -1.0, pressed=(4,))).jog.hand == "left"
    assert m.update(pad(0.0, -1.0, pressed=(5,))).jog.hand == "right"
    assert m.update(pad(0.0, -1.0, pressed=(4, 5))).hand == "both"
    rest = m.update(pad())
    assert rest.jog is None and not (rest.stop or rest.toggle_pattern or rest.toggle_record)


@pytest.mark.parametrize("button, field", [(0, "toggle_pattern"), (1, "stop"), (3, "toggle_record")])
def test_buttons_fire_once_per_press(button, field):
    m = GamepadMapper()
    seq = [(), (button,), (button,), (button,), (), (button,)]
    fired = [getattr(m.update(pad(pressed=p)), field) for p in seq]
    assert fired == [False, True, False, False, False, True]
    m.reset()
    assert getattr(m.update(pad(pressed=(button,))), field)  # after a reconnect a held button is a press


def test_short_or_bad_samples_are_safe():
    m = GamepadMapper()
    c = m.update(GamepadSample(axes=(float("nan"),), buttons=()))
    assert c.jog is None and not c.stop and c.hand == "both"
    assert displacement(GamepadSample(axes=(0.0, -5.0), buttons=()), 0.01) == pytest.approx([0.01, 0, 0])
    with pytest.raises(ValueError):
        GamepadMapper(step_m=0.0)
