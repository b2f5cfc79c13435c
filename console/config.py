"""Typed defaults for the console, with optional TOML overrides.

The dataclasses are the single source of defaults: the CLI, the GUI and the loop read them.
A TOML file mirrors the sections, e.g.::

    [loop]
    rate_hz = 20.0
    [safety]
    tactile_limit_n = 30.0
    [camera]
    width = 192
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path

from console.control.safety import SafetyConfig
from console.control.settings import LoopConfig
from console.errors import UserError


@dataclass(frozen=True)
class CameraConfig:
    width: int = 192  # px; the sim renders 4:3, so height = 3/4 width
    fps: float = 20.0


@dataclass(frozen=True)
class TeleopConfig:
    step_m: float = 0.004  # hand displacement per tick while a jog is held (8 cm/s at 20 Hz)
    step_choices_m: tuple[float, ...] = (0.001, 0.002, 0.004, 0.008)


@dataclass(frozen=True)
class UiConfig:
    publish_hz: float = 20.0  # robot pose, status, thumbnail
    camera_plane_hz: float = 10.0  # the clickable 3D camera image
    environment_map: bool = True  # the HDR lighting map; tests turn it off (see notes/e2e.md)


@dataclass(frozen=True)
class ConsoleConfig:
    loop: LoopConfig = field(default_factory=LoopConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    teleop: TeleopConfig = field(default_factory=TeleopConfig)
    ui: UiConfig = field(default_factory=UiConfig)


def _override(obj, table: dict, where: str):
    known = {f.name: f for f in fields(obj)}
    changes = {}
    for key, value in table.items():
        if key not in known:
            raise UserError(f"unknown config key {where}{key!r} (known: {', '.join(sorted(known))})")
        current = getattr(obj, key)
        if is_dataclass(current):
            if not isinstance(value, dict):
                raise UserError(f"config [{where}{key}] must be a table")
            changes[key] = _override(current, value, f"{where}{key}.")
        else:
            if isinstance(current, tuple):
                value = tuple(value)
            elif isinstance(current, float) and isinstance(value, int):
                value = float(value)
            if type(value) is not type(current):
                raise UserError(f"config {where}{key} must be {type(current).__name__}, got {value!r}")
            changes[key] = value
    return replace(obj, **changes)


def load_config(path: str | Path | None) -> ConsoleConfig:
    """Defaults, overridden by the TOML file when given."""
    config = ConsoleConfig()
    if path is None:
        return config
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"config file not found: {path}") from None
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"config file {path} is not valid TOML: {err}") from None
    return _override(config, table, "")
