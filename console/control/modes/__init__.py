"""The loop's modes: one object per way of choosing the next target; the loop holds exactly one.

Each mode is ``enter()`` -> ``target(tick)`` once per tick -> ``exit(end)``. ``target`` returns the
joint target for this tick (rad, all joints) or None to hold, may set ``finished`` when its work is
done (the loop then returns to HOLD), and raises ``Tripped`` when a safety rule of its own fires.
"""

from console.control.modes.autonomy import Autonomy
from console.control.modes.base import ControlMode, TickInput
from console.control.modes.hold import Hold
from console.control.modes.homing import Homing
from console.control.modes.teleop import Teleop

__all__ = ["Autonomy", "ControlMode", "Hold", "Homing", "Teleop", "TickInput"]
