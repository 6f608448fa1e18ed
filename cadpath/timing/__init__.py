"""How long it takes: time-optimal timing of a path and the whole program's cycle time."""

from cadpath.timing.cycle import CycleTime, cycle_time, joint_move_time
from cadpath.timing.limits import default_limits
from cadpath.timing.plan import Timing, TimingError, plan_timing, trapezoid_estimate

__all__ = [
    "CycleTime",
    "Timing",
    "TimingError",
    "cycle_time",
    "default_limits",
    "joint_move_time",
    "plan_timing",
    "trapezoid_estimate",
]
