"""How long it takes: time-optimal timing of a path and the whole program's cycle time."""

from cadpath.timing.cycle import CycleTime, JointMoves, cycle_time, joint_move_time, programmed_joint_move_time
from cadpath.timing.limits import default_limits
from cadpath.timing.plan import Slowdown, Timing, TimingError, plan_timing, trapezoid_estimate

__all__ = [
    "CycleTime",
    "JointMoves",
    "Slowdown",
    "Timing",
    "TimingError",
    "cycle_time",
    "default_limits",
    "joint_move_time",
    "plan_timing",
    "programmed_joint_move_time",
    "trapezoid_estimate",
]
