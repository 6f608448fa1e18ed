"""Time-optimal timing of a checked path under joint and process limits (TOPP-RA, ``toppra``).

The joint path is the reachability check's (``report.q``), interpolated by a cubic spline in the
TCP's arc length s through every target. Besides the six joints, the spline carries s itself as a
seventh coordinate, so that toppra's joint velocity and acceleration constraints on it are exactly
the process limits: TCP speed ds/dt <= ``speed`` and TCP acceleration along the path
|d2s/dt2| <= ``accel``. The grid is the targets' arc lengths (halved where a stretch is longer
than ``max_grid_step``), so the times at the targets come straight from the solution.

Blends: the path is timed as the continuous motion through every target that blending gives (the
robot does not stop at targets); the small corner cuts of blend radii are not modelled, which
makes the time a slight over-estimate at sharp corners. Approach, retract and the joint moves
between them are timed by :mod:`cadpath.timing.cycle`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray
from cadpath.errors import CadpathError
from cadpath.timing.limits import default_limits

#: Longest grid step of the time parameterisation [m].
MAX_GRID_STEP = 0.005


class TimingError(CadpathError, ValueError):
    """Timing that cannot be computed: bad limits, an unreachable path, an infeasible problem."""


@dataclass(frozen=True, eq=False)
class Timing:
    """A timed path (a frozen result)."""

    t: FloatArray
    """Time at each target [s], shape (N,), t[0] = 0."""
    q: FloatArray
    """Joint positions (N, 6) [rad] (the checked joint path)."""
    qd: FloatArray
    """Joint velocities (N, 6) [rad/s]."""
    qdd: FloatArray
    """Joint accelerations (N, 6) [rad/s^2] (the acceleration of the stretch that starts there)."""
    tcp_speed: FloatArray
    """TCP speed at each target [m/s], shape (N,)."""
    limiting: tuple[str, ...]
    """What holds the speed at each target: "tcp speed", "tcp acceleration", "joint 4 velocity",
    "joint 2 acceleration"..."""
    speed: float
    accel: float
    joint_velocity_limits: FloatArray
    joint_acceleration_limits: FloatArray
    s: FloatArray
    """Arc length of each target [m]."""

    @property
    def duration(self) -> float:
        """Time from the first target to the last [s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def slow_stretches(self, fraction: float = 0.95) -> list[tuple[int, int, str]]:
        """Runs of targets ``(first, last, what limits)`` where the TCP moves slower than
        ``fraction`` of the asked speed for a reason other than the TCP's own acceleration at the
        start and end (a joint's velocity or acceleration)."""
        slow = (self.tcp_speed < fraction * self.speed) & np.array(
            [not name.startswith("tcp") for name in self.limiting], dtype=bool
        )
        out = []
        i = 0
        while i < len(slow):
            if not slow[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(slow) and slow[j + 1]:
                j += 1
            names = [self.limiting[k] for k in range(i, j + 1)]
            out.append((i, j, max(set(names), key=names.count)))
            i = j + 1
        return out


def _check_positive(value: Any, name: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not np.isfinite(value):
        raise TimingError(f"{name} must be a positive number of {unit}, got {value!r}")
    if value <= 0:
        raise TimingError(f"{name} must be positive, got {value!r} {unit}")
    return float(value)


def _limits(values: Any, default: FloatArray, name: str, unit: str) -> FloatArray:
    if values is None:
        return default
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise TimingError(f"{name} must be 6 positive numbers [{unit}], got {values!r}")
    return arr


def plan_timing(
    robot: Any,
    targets: Any,
    *,
    speed: float,
    accel: float,
    report: Any = None,
    q_start: FloatArray | None = None,
    joint_velocity_limits: Any = None,
    joint_acceleration_limits: Any = None,
    force: bool = False,
    max_grid_step: float = MAX_GRID_STEP,
    q: FloatArray | None = None,
) -> Timing:
    """The fastest motion along the targets under the joint and process limits (see the module).

    Args:
        robot: the placed :class:`~cadpath.robot.Robot`.
        targets: the path's :class:`~cadpath.path.targets.Targets` (world frame).
        speed: the process's TCP speed [m/s], > 0.
        accel: the TCP's acceleration along the path [m/s^2], > 0.
        report: the reachability report of these targets; None: checked here from ``q_start``
            (without collisions).
        joint_velocity_limits, joint_acceleration_limits: (6,) [rad/s], [rad/s^2]; None: the
            model's (see :func:`cadpath.timing.limits.default_limits`).
        force: time a path with failing targets anyway (through the joint solution the check
            kept for them); otherwise refused.
        q: the checked joint path (N, 6) [rad] itself, in place of ``report`` (an export's, say).

    Raises:
        TimingError: a speed or acceleration that is not positive, limits of the wrong shape,
            failing targets (named), or a problem toppra cannot solve.
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    speed = _check_positive(speed, "speed", "m/s")
    accel = _check_positive(accel, "accel", "m/s^2")
    vel_default, acc_default = default_limits(robot)
    vmax = _limits(joint_velocity_limits, vel_default, "joint_velocity_limits", "rad/s")
    amax = _limits(joint_acceleration_limits, acc_default, "joint_acceleration_limits", "rad/s^2")
    if q is not None:
        q_given = np.asarray(q, dtype=np.float64)
        if q_given.shape != (len(targets), 6) or not np.all(np.isfinite(q_given)):
            raise TimingError(f"q must be the joint path ({len(targets)}, 6) [rad], got shape {q_given.shape}")
        failing: list[int] = []
    else:
        if report is None:
            from cadpath.reach import check_reachability

            report = check_reachability(robot, targets, q_start=q_start, collisions=False)
        if len(report) != len(targets):
            raise TimingError(f"the report has {len(report)} targets, the path {len(targets)}; check these targets")
        failing = list(map(int, report.failing))
        q_given = np.asarray(report.q, dtype=np.float64)
    if failing and not force:
        shown = ", ".join(map(str, failing[:10])) + (" ..." if len(failing) > 10 else "")
        raise TimingError(
            f"{len(failing)} target{'s' if len(failing) != 1 else ''} fail the reachability check "
            f"({shown}); make the path reachable first, or time it anyway with force=True"
        )
    s_all = np.asarray(targets.s, dtype=np.float64)
    q_all = q_given
    n = len(s_all)
    if n < 2 or s_all[-1] <= 0:
        zeros = np.zeros((n, 6))
        return Timing(np.zeros(n), q_all, zeros, zeros, np.zeros(n), ("",) * n, speed, accel, vmax, amax, s_all)
    keep = np.concatenate([[True], np.diff(s_all) > 1e-12])  # repeated targets are passed at once
    s, q = s_all[keep], q_all[keep]
    way = np.column_stack([q, s])
    path = toppra.SplineInterpolator(s, way)
    vlim = np.column_stack([-np.append(vmax, speed), np.append(vmax, speed)])
    alim = np.column_stack([-np.append(amax, accel), np.append(amax, accel)])
    pieces = np.maximum(1, np.ceil(np.diff(s) / max_grid_step).astype(np.int64))
    first = np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = (np.arange(int(pieces.sum())) - first) / np.repeat(pieces, pieces)
    grid = np.append(np.repeat(s[:-1], pieces) + frac * np.repeat(np.diff(s), pieces), s[-1])
    grid[np.cumsum(pieces) - pieces] = s[:-1]  # the targets exactly
    logging.getLogger("toppra").setLevel(logging.ERROR)
    instance = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(vlim),
            constraint.JointAccelerationConstraint(
                alim, discretization_scheme=constraint.DiscretizationType.Interpolation
            ),
        ],
        path,
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    sdd, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or np.any(~np.isfinite(sd)):
        raise TimingError("no motion along this path satisfies the limits (toppra found none); check the limits")
    sd = np.maximum(np.asarray(sd, dtype=np.float64), 0.0)
    sdd = np.asarray(sdd, dtype=np.float64)
    ds = np.diff(grid)
    dt = np.where(sd[:-1] + sd[1:] > 0, 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300), 0.0)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    at = np.searchsorted(grid, s)  # the targets are grid points
    t = t_grid[at]
    sd_t = sd[at]
    sdd_t = np.append(sdd, sdd[-1])[at]  # the last target: the stretch that ends there
    dq, ddq = path(s, 1)[:, :6], path(s, 2)[:, :6]
    qd = dq * sd_t[:, None]
    qdd = ddq * sd_t[:, None] ** 2 + dq * sdd_t[:, None]
    ratios = np.column_stack(
        [
            np.abs(qd) / vmax,
            np.abs(qdd) / amax,
            sd_t / speed,
            np.abs(sdd_t) / accel,
        ]
    )
    names = [f"joint {j + 1} velocity" for j in range(6)] + [f"joint {j + 1} acceleration" for j in range(6)]
    names += ["tcp speed", "tcp acceleration"]
    limiting = tuple(names[int(k)] for k in np.argmax(ratios, axis=1))
    # back onto every target (repeated ones take the time of the first)
    idx = np.cumsum(keep) - 1
    return Timing(
        t[idx],
        q_all,
        qd[idx],
        qdd[idx],
        sd_t[idx],
        tuple(limiting[i] for i in idx),
        speed,
        accel,
        vmax,
        amax,
        s_all,
    )


def trapezoid_estimate(length: float, speed: float, accel: float) -> float:
    """A trapezoidal speed profile's time over ``length`` [m] (the usual offline estimate):
    ``L / v + v / a`` when the cruise speed is reached, ``2 sqrt(L / a)`` otherwise [s]."""
    if length <= 0:
        return 0.0
    if length >= speed * speed / accel:
        return length / speed + speed / accel
    return float(2.0 * np.sqrt(length / accel))


__all__ = ["Timing", "TimingError", "plan_timing", "trapezoid_estimate"]
