"""Time-optimal timing of a checked path under joint and process limits (TOPP-RA, ``toppra``).

The joint path is the reachability check's (``report.q``), interpolated by a cubic spline in the
TCP's arc length s through every target. Besides the six joints, the spline carries s itself as a
seventh coordinate, so that toppra's joint velocity and acceleration constraints on it are exactly
the process limits: TCP speed ds/dt <= ``speed`` and TCP acceleration along the path
|d2s/dt2| <= ``accel``.

The grid of the parameterisation is independent of the target spacing: every target, points at
most :data:`GRID_STEP` apart, and halving steps towards both ends, so that start and stop ramps
shorter than a step are resolved. toppra keeps the limits at the grid points only; the motion it
describes (the path velocity squared linear in s on each grid interval, the spline between) is
therefore rebuilt at :data:`CHECK_SAMPLES` points inside every interval, and intervals where a
joint passes a limit are bisected and the problem solved again, until the rebuilt motion keeps
every limit everywhere it is sampled (or, past :data:`MAX_GRID_POINTS`, the offending limits are
scaled down by their excess). The per-target results are that motion's values at the targets.

Blends: the path is timed as the continuous motion through every target that blending gives (the
robot does not stop at targets); the small corner cuts of blend radii are not modelled, which
makes the time a slight over-estimate at sharp corners. Approach, retract and the joint moves
between them are timed by :mod:`cadpath.timing.cycle`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.budget import MAX_TIMING_TARGETS, refuse_over
from cadpath.checks import FloatArray
from cadpath.errors import TimingError
from cadpath.timing.limits import default_limits

#: Longest grid step of the time parameterisation [m] (finer at both ends, see :func:`time_grid`).
GRID_STEP = 0.0005
#: Kept for callers of the earlier name.
MAX_GRID_STEP = GRID_STEP
#: Smallest grid step at the path's ends [m].
END_STEP = 1e-6
#: Grid points closer than this are one [m].
MERGE = 1e-9
#: Most grid points; a longer path gets a coarser grid (the limits still hold, see the module).
MAX_GRID_POINTS = 400_000
#: Points inside each grid interval where the rebuilt motion is checked against the limits.
CHECK_SAMPLES = 8
#: Rounds of splitting the intervals that pass a limit.
MAX_ROUNDS = 8
#: Pieces each such interval is split into per round.
SPLIT = 2
#: Targets on each side of a segments' junction that are grid points.
JUNCTION_KNOTS = 8
#: Relative excess over a limit tolerated by the dense check (rounding).
DENSE_TOLERANCE = 1e-4
_CHECK_BLOCK = 20_000


@dataclass(frozen=True)
class Slowdown:
    """A run of targets where the TCP moves slower than asked (see :meth:`Timing.slowdowns`)."""

    first: int
    """First target of the run."""
    last: int
    """Last target of the run."""
    min_speed: float
    """The lowest TCP speed anywhere in the run [m/s]: on the timing's fine grid between its
    first and last target, not only at the targets."""
    at: int
    """The target nearest where that lowest speed is."""
    limits: tuple[str, ...]
    """Everything that holds the speed in the run, in the order met ("joint 4 acceleration",
    "tcp acceleration"...)."""
    where: str
    """"start" (from rest at the first target), "stop" (to rest at the last) or "path"."""

    def describe(self, speed: float) -> str:
        """One line for a summary, in mm/s: what the user reads beside the speed plot."""
        limits = ", then ".join(name.replace("tcp", "TCP") for name in self.limits)
        span = f"target {self.first}" if self.first == self.last else f"targets {self.first}-{self.last}"
        if self.where == "start":
            return f"{span}: starting from rest up to {speed * 1e3:g} mm/s, held back by {limits}"
        if self.where == "stop":
            return f"{span}: stopping from {speed * 1e3:g} mm/s to rest, held back by {limits}"
        return f"{span}: down to {self.min_speed * 1e3:.1f} mm/s (at target {self.at}), held back by {limits}"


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
    grid_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    """The parameterisation's grid along the path [m], shape (K,): the ends and the segments'
    junctions among it, at most a grid step apart."""
    grid_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    """Time at each grid point [s], shape (K,)."""
    grid_sd: FloatArray = field(default_factory=lambda: np.zeros(0))
    """TCP speed ds/dt at each grid point [m/s], shape (K,); between grid points ds/dt squared is
    linear in s (constant acceleration along the path)."""

    @property
    def duration(self) -> float:
        """Time from the first target to the last [s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def slowdowns(self, fraction: float = 0.95) -> list[Slowdown]:
        """Every run of targets where the TCP moves slower than ``fraction`` of the asked speed,
        the start and stop ramps included, each with its real minimum speed (on the fine grid)
        and every limit that holds it back."""
        slow = self.tcp_speed < fraction * self.speed
        out: list[Slowdown] = []
        n, i = len(slow), 0
        while i < n:
            if not slow[i]:
                i += 1
                continue
            j = i
            while j + 1 < n and slow[j + 1]:
                j += 1
            limits = tuple(dict.fromkeys(self.limiting[i : j + 1]))
            where = "start" if i == 0 else "stop" if j == n - 1 else "path"
            low, at = float(np.min(self.tcp_speed[i : j + 1])), i + int(np.argmin(self.tcp_speed[i : j + 1]))
            if len(self.grid_s) and where == "path":  # between the targets too (the first/last reach 0)
                lo, hi = self.s[max(i - 1, 0)], self.s[min(j + 1, n - 1)]
                inside = (self.grid_s >= lo) & (self.grid_s <= hi)
                if inside.any():
                    k = int(np.argmin(np.where(inside, self.grid_sd, np.inf)))
                    if self.grid_sd[k] < low:
                        low = float(self.grid_sd[k])
                        at = int(np.argmin(np.abs(self.s - self.grid_s[k])))
            out.append(Slowdown(i, j, low, at, limits, where))
            i = j + 1
        return out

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
    try:
        number = float(value) if isinstance(value, (int, float, np.floating)) and not isinstance(value, bool) else None
    except OverflowError:  # an integer too large for a float
        number = None
    if number is None or not np.isfinite(number):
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
    max_grid_step: float = GRID_STEP,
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
    from cadpath.errors import GeometryError
    from cadpath.path.targets import as_targets

    try:
        targets = as_targets(targets)
    except GeometryError as err:
        raise TimingError(str(err)) from None
    refuse_over("targets to time", len(targets), MAX_TIMING_TARGETS, "time the path with a larger step")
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
        empty = np.zeros(max(n, 1)) if n else np.zeros(0)
        return Timing(
            np.zeros(n), q_all, zeros, zeros, np.zeros(n), ("",) * n, speed, accel, vmax, amax, s_all,
            empty, empty, empty,
        )  # fmt: skip
    keep = np.concatenate([[True], np.diff(s_all) > 1e-12])  # repeated targets are passed at once
    s, q = s_all[keep], q_all[keep]
    if len(s) < 2:
        zeros = np.zeros((n, 6))
        return Timing(
            np.zeros(n), q_all, zeros, zeros, np.zeros(n), ("",) * n, speed, accel, vmax, amax, s_all,
            s[:1], np.zeros(1), np.zeros(1),
        )  # fmt: skip
    path = toppra.SplineInterpolator(s, np.column_stack([q, s]))
    key = grid_keys(s, np.asarray(targets.segment)[keep], max_grid_step)
    grid = time_grid(s[key], max_grid_step)
    logging.getLogger("toppra").setLevel(logging.ERROR)
    scale_v, scale_a = np.ones(7), np.ones(7)
    for _ in range(MAX_ROUNDS):
        sd = _solve(
            toppra, algo, constraint, path, grid, np.append(vmax, speed) * scale_v, np.append(amax, accel) * scale_a
        )
        worst_v, worst_a, bad = _dense_check(path, grid, sd, np.append(vmax, speed), np.append(amax, accel), s)
        if not bad.any():
            break
        if len(grid) + (SPLIT - 1) * int(bad.sum()) <= MAX_GRID_POINTS:
            # split the intervals where the motion passes a limit between grid points in
            # SPLIT (halves)
            cut = (np.arange(1, SPLIT) / SPLIT)[None, :]
            lo, hi = grid[:-1][bad, None], grid[1:][bad, None]
            grid = np.unique(np.concatenate([grid, (lo + cut * (hi - lo)).ravel()]))  # a cut can round onto an end
        else:
            scale_v = scale_v / np.maximum(worst_v, 1.0) * np.where(worst_v > 1.0, 1.0 - 1e-4, 1.0)
            scale_a = scale_a / np.maximum(worst_a, 1.0) * np.where(worst_a > 1.0, 1.0 - 1e-4, 1.0)
    else:
        sd = _solve(
            toppra, algo, constraint, path, grid, np.append(vmax, speed) * scale_v, np.append(amax, accel) * scale_a
        )
        worst_v, worst_a, bad = _dense_check(path, grid, sd, np.append(vmax, speed), np.append(amax, accel), s)
        if bad.any():  # last resort: every limit scaled by its worst excess, which the check then meets
            factor = float(max(worst_v.max(), np.sqrt(worst_a.max())))
            sd = _solve(
                toppra, algo, constraint, path, grid,
                np.append(vmax, speed) * scale_v / factor, np.append(amax, accel) * scale_a / factor**2,
            )  # fmt: skip
    ds = np.diff(grid)
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)  # constant along each grid interval
    dt = np.where(sd[:-1] + sd[1:] > 0, 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300), 0.0)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    # each target inside its grid interval (the stretch that starts there; the last target: the
    # stretch that ends there), where ds/dt squared is linear in s
    at = np.clip(np.searchsorted(grid, s, side="right") - 1, 0, len(grid) - 2)
    u = s - grid[at]
    sdd_t = sdd[at]
    sd_t = np.where(u > 0, np.sqrt(np.maximum(sd[at] ** 2 + 2.0 * sdd_t * u, 0.0)), sd[at])
    moving = sd[at] + sd_t
    t = t_grid[at] + np.where(moving > 0, 2.0 * u / np.maximum(moving, 1e-300), 0.0)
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
        grid,
        t_grid,
        sd,
    )


def grid_keys(s: FloatArray, segment: NDArray[np.int64], step: float) -> NDArray[np.int64]:
    """Which targets (arc lengths ``s`` (K,), their segments) are grid points of the timing: the
    path's ends, :data:`JUNCTION_KNOTS` targets each side of every segments' junction (where the
    joint path may bend, and its spline rings for a few knots) and a target every half grid step.
    Not every target where they are much closer: 10^4 targets 37 um apart would be 10^4 solver
    steps for no accuracy. The motion is still checked between grid points at every target."""
    junctions = np.flatnonzero(np.diff(segment) != 0) + 1
    near = (junctions[:, None] + np.arange(-JUNCTION_KNOTS, JUNCTION_KNOTS + 1)[None, :]).ravel()
    thin = np.flatnonzero(np.diff(np.floor((s - s[0]) / (0.5 * step))) != 0) + 1
    return np.unique(np.concatenate([[0, len(s) - 1], np.clip(near, 0, len(s) - 1), thin]))


def time_grid(s: FloatArray, step: float) -> FloatArray:
    """The grid of the time parameterisation through arc lengths ``s`` (K,) [m] (the
    :func:`grid_keys` targets): every one of them, at most ``step`` apart, and finer towards both ends (halving down to 1 micrometre), where the motion
    starts and stops within far less than a step at slow speeds."""
    length = float(s[-1] - s[0])
    step = max(step, length / MAX_GRID_POINTS * 4)
    pieces = np.maximum(1, np.ceil(np.diff(s) / step).astype(np.int64))
    first = np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = (np.arange(int(pieces.sum())) - first) / np.repeat(pieces, pieces)
    grid = np.append(np.repeat(s[:-1], pieces) + frac * np.repeat(np.diff(s), pieces), s[-1])
    ends = step * 2.0 ** -np.arange(1, 40)
    ends = ends[ends >= END_STEP]
    ends = ends[ends < 0.5 * length]
    grid = np.unique(np.concatenate([grid, s[0] + ends, s[-1] - ends, s]))
    # the keys exactly, and no two grid points within a nanometre (the pieces and the end
    # refinement can fall a rounding apart; toppra would read the pair as a huge acceleration)
    target = np.isin(grid, s)
    close = np.diff(grid) <= MERGE
    drop = np.zeros(len(grid), dtype=bool)
    drop[1:] |= close & ~target[1:]  # the later point of a close pair, unless it is a target
    drop[:-1] |= close & target[1:] & ~target[:-1]  # else the earlier one, unless both are
    return grid[~drop]


def _solve(
    toppra: Any, algo: Any, constraint: Any, path: Any, grid: FloatArray, vel: FloatArray, acc: FloatArray
) -> FloatArray:
    """toppra's path velocities at the grid points under symmetric limits ``vel``, ``acc`` (7,)."""
    instance = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.column_stack([-vel, vel])),
            constraint.JointAccelerationConstraint(
                np.column_stack([-acc, acc]), discretization_scheme=constraint.DiscretizationType.Interpolation
            ),
        ],
        path,
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or np.any(~np.isfinite(sd)):
        raise TimingError("no motion along this path satisfies the limits (toppra found none); check the limits")
    return np.maximum(np.asarray(sd, dtype=np.float64), 0.0)


def _dense_check(
    path: Any, grid: FloatArray, sd: FloatArray, vel: FloatArray, acc: FloatArray, knots: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """The motion the timing describes, rebuilt at :data:`CHECK_SAMPLES` points inside every grid
    interval and as many more for each of the joint path's ``knots`` (the targets) inside it (the
    path velocity squared is linear in s there, the acceleration constant): the worst ratio of
    each coordinate's velocity and acceleration to its limit, (7,) each, and which grid intervals
    pass a limit anywhere, (K - 1,)."""
    ds = np.diff(grid)
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    worst_v, worst_a = np.zeros(7), np.zeros(7)
    bad = np.zeros(len(ds), dtype=bool)
    inside = np.searchsorted(knots, grid[1:], side="left") - np.searchsorted(knots, grid[:-1], side="right")
    samples = CHECK_SAMPLES * (1 + np.maximum(inside, 0))
    ends = np.cumsum(samples)
    a = 0
    while a < len(ds):  # blocks of about _CHECK_BLOCK intervals' worth of samples
        b = max(a + 1, int(np.searchsorted(ends, ends[a] - samples[a] + _CHECK_BLOCK * CHECK_SAMPLES)))
        b = min(b, len(ds))
        m = samples[a:b]
        interval = np.repeat(np.arange(a, b), m)
        first = np.repeat(np.cumsum(m) - m, m)
        u = ((np.arange(int(m.sum())) - first) + 0.5) / np.repeat(m, m)
        along = u * ds[interval]
        ss = grid[interval] + along
        sd2 = np.maximum(sd[interval] ** 2 + 2.0 * sdd[interval] * along, 0.0)
        acc_s = sdd[interval]
        d1, d2 = path(ss, 1), path(ss, 2)
        v = np.abs(d1) * np.sqrt(sd2)[:, None] / vel
        ac = np.abs(d2 * sd2[:, None] + d1 * acc_s[:, None]) / acc
        worst_v = np.maximum(worst_v, v.max(axis=0))
        worst_a = np.maximum(worst_a, ac.max(axis=0))
        over = (v > 1.0 + DENSE_TOLERANCE).any(axis=1) | (ac > 1.0 + DENSE_TOLERANCE).any(axis=1)
        np.logical_or.at(bad, interval[over], True)
        a = b
    return worst_v, worst_a, bad


def trapezoid_estimate(length: float, speed: float, accel: float) -> float:
    """A trapezoidal speed profile's time over ``length`` [m] (the usual offline estimate):
    ``L / v + v / a`` when the cruise speed is reached, ``2 sqrt(L / a)`` otherwise [s]."""
    if length <= 0:
        return 0.0
    if length >= speed * speed / accel:
        return length / speed + speed / accel
    return float(2.0 * np.sqrt(length / accel))


__all__ = ["Timing", "TimingError", "plan_timing", "trapezoid_estimate"]
