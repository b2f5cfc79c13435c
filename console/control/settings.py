"""The control loop's settings (rates, deadman, ramped moves): read by the loop, its modes and the console's config."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float = 20.0
    jog_timeout_s: float = 0.15  # deadman: a jog not renewed within this stops moving (3 ticks)
    home_speed_fraction: float = 0.3  # of the velocity rating, for ramped moves to poses
    home_tolerance_rad: float = 0.01
    tick_log_size: int = 4000
    # The control thread asks for the FIFO real-time class (granted to root or CAP_SYS_NICE; otherwise it
    # stays at normal priority): then a busy core cannot delay the tick's wake-up or its compute.
    realtime_priority: bool = True
