"""The whole program's cycle time: the joint move to the approach point, the approach, the path,
the retract and the joint move back, each under the same limits.

The approach and retract are the straight moves along the tool axis that the exported programs
make (``approach`` [m] before the first target and after the last); they are timed like the path
(:func:`cadpath.timing.plan.plan_timing`), starting and ending at rest. The joint moves are
time-optimal point-to-point moves: each joint's fastest trapezoid (or triangle) under its
velocity and acceleration limits, the move as long as its slowest joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray
from cadpath.timing.plan import Timing, TimingError, plan_timing

#: Spacing of the targets that stand for the approach and retract lines [m].
LINE_STEP = 0.001


def joint_move_time(q0: Any, q1: Any, velocity_limits: Any, acceleration_limits: Any) -> float:
    """The shortest time [s] of a joint move from ``q0`` to ``q1`` (6,) [rad] under the limits."""
    d = np.abs(np.asarray(q1, dtype=np.float64) - np.asarray(q0, dtype=np.float64))
    v = np.asarray(velocity_limits, dtype=np.float64)
    a = np.asarray(acceleration_limits, dtype=np.float64)
    cruise = d >= v * v / a
    t = np.where(cruise, d / v + v / a, 2.0 * np.sqrt(d / a))
    return float(np.max(t)) if len(t) else 0.0


@dataclass(frozen=True, eq=False)
class CycleTime:
    """The program's time and its parts (a frozen result)."""

    parts: tuple[tuple[str, float], ...]
    """``(name, seconds)`` in program order."""
    path: Timing
    """The path's own timing (plots, limiting joints)."""

    @property
    def total(self) -> float:
        """The cycle time [s]."""
        return float(sum(t for _, t in self.parts))

    def summary(self) -> str:
        lines = [f"cycle time {self.total:.3f} s"]
        lines += [f"  {name:<28} {t:8.3f} s" for name, t in self.parts]
        return "\n".join(lines)


def _line(
    robot: Any, start: FloatArray, distance: float, q_at_start: FloatArray, **kw: Any
) -> tuple[float, FloatArray]:
    """Time of the straight move from pose ``start`` back along its tool axis by ``distance``
    (the approach timed backwards takes as long), whose joints start at ``q_at_start``, and the
    joints at its end."""
    from cadpath.export.motion import approach_line
    from cadpath.path.targets import Targets
    from cadpath.reach import check_reachability

    poses = np.concatenate([start[None], approach_line(start, distance, LINE_STEP)])
    s = np.linalg.norm(poses[:, :3, 3] - start[:3, 3], axis=1)
    line = Targets(poses, s, np.zeros(len(poses), dtype=np.int64))
    report = check_reachability(robot, line, q_start=q_at_start, collisions=False)
    if not report.ok.all():
        k = int(report.failing[0])
        raise TimingError(f"the approach or retract line is not reachable at {s[k] * 1e3:.0f} mm ({report.reason[k]})")
    timing = plan_timing(robot, line, report=report, **kw)
    return timing.duration, np.asarray(report.q[-1])


def cycle_time(
    robot: Any,
    targets: Any,
    *,
    speed: float,
    accel: float,
    approach: float = 0.02,
    report: Any = None,
    home: Any = None,
    q_start: Any = None,
    joint_velocity_limits: Any = None,
    joint_acceleration_limits: Any = None,
    force: bool = False,
) -> CycleTime:
    """The cycle time of the program that runs ``targets`` (see the module docstring).

    Args:
        approach: approach and retract distance along the tool axis [m]; 0 for none.
        home: joint position (6,) [rad] the program starts from and returns to; None: no joint
            moves (the program starts at the approach point).
        Others: as for :func:`cadpath.timing.plan.plan_timing`.
    """
    if not (np.isfinite(approach) and 0.0 <= approach <= 1.0):
        raise TimingError(f"approach must be between 0 and 1000 mm, got {approach * 1e3!r} mm")
    path = plan_timing(
        robot,
        targets,
        speed=speed,
        accel=accel,
        report=report,
        q_start=q_start,
        force=force,
        joint_velocity_limits=joint_velocity_limits,
        joint_acceleration_limits=joint_acceleration_limits,
    )
    vmax, amax = path.joint_velocity_limits, path.joint_acceleration_limits  # checked, or the defaults
    kw: dict[str, Any] = {
        "speed": speed,
        "accel": accel,
        "joint_velocity_limits": vmax,
        "joint_acceleration_limits": amax,
    }
    poses = np.asarray(targets.poses)
    parts: list[tuple[str, float]] = []
    q_in, q_out = path.q[0], path.q[-1]
    t_in = t_out = 0.0
    if approach > 0:
        t_in, q_in = _line(robot, poses[0], approach, q_in, **kw)
        t_out, q_out = _line(robot, poses[-1], approach, q_out, **kw)
    if home is not None:
        home = np.asarray(home, dtype=np.float64)
        if home.shape != (6,) or not np.all(np.isfinite(home)):
            raise TimingError(f"home must be 6 joint angles in radians, got {home!r}")
        parts.append(("joint move to the approach", joint_move_time(home, q_in, vmax, amax)))
    if approach > 0:
        parts.append(("approach", t_in))
    parts.append(("path", path.duration))
    if approach > 0:
        parts.append(("retract", t_out))
    if home is not None:
        parts.append(("joint move home", joint_move_time(q_out, home, vmax, amax)))
    return CycleTime(tuple(parts), path)
