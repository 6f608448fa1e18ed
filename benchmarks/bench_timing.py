"""Benchmark: timing a 10^4-target path under the UR5's joint limits, beside toppra alone.

Run: ``python benchmarks/bench_timing.py [--targets N] [--speed-mm-s V] [--accel-mm-s2 A]``.

The demo project's seam is discretized to N targets (the tool orientation Slerped between the
key points) and checked. Timed in the same run (best of R):
- ``plan_timing``: TOPP-RA (toppra) under the joint velocity and acceleration limits plus the
  TCP's speed and acceleration, the motion rebuilt between grid points at every target and the
  grid refined where it passes a limit;
- the same with the earlier grid, every target a grid point (the same result, within 0.1 %);
- toppra alone, once, on its own default grid: its time, and how far its motion passes the limits
  between its grid points (rebuilt the same way);
- toppra alone, once, on a uniform grid of as many points as ours, and on a uniform grid of the
  same accuracy: the coarsest of 173 x 2^k points whose path time is within 0.1 % of ours. Goal
  (issue 29): ours within 2x of the latter.
The trapezoid estimate an offline tool gives (L / v + v / a) is printed beside the path times.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from timing import best_of  # benchmarks/timing.py

import cadpath.timing.plan as plan
from cadpath.project import Project
from cadpath.reach import check_reachability
from cadpath.timing import default_limits, plan_timing, trapezoid_estimate

ROOT = Path(__file__).resolve().parents[1]


def toppra_alone(path, grid, vel, acc):  # type: ignore[no-untyped-def]
    """toppra's TOPP-RA on ``grid`` (None: its own default), the limits as plan_timing gives them:
    (grid, path velocities, path time)."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint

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
    grid = np.asarray(instance.gridpoints)
    sd = np.maximum(np.asarray(sd), 0.0)
    return grid, sd, float(np.sum(2 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-300)))


def main() -> None:
    import toppra

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=10_000)
    parser.add_argument("--speed-mm-s", type=float, default=50.0)
    parser.add_argument("--accel-mm-s2", type=float, default=500.0)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    length = float(project.targets("seam").s[-1])
    for seg in project.doc.paths[0].segments:
        seg.step = length / args.targets
        # Slerp between the key orientations: per-target normals of the faceted work-piece mesh
        # turn the tool at every facet, which no controller follows at speed (see the README)
        seg.orientation = "slerp"
    targets = project.targets("seam")
    robot = project.robot()
    report = check_reachability(robot, targets, collisions=False)
    speed, accel = args.speed_mm_s / 1e3, args.accel_mm_s2 / 1e3

    def ours():  # type: ignore[no-untyped-def]
        return plan_timing(robot, targets, speed=speed, accel=accel, report=report)

    timing = ours()
    t_plan = best_of(ours, args.repeat)
    keys = plan.grid_keys
    plan.grid_keys = lambda s, segment, step: np.arange(len(s))  # type: ignore[assignment]
    try:
        earlier = ours()
        t_earlier = best_of(ours, max(1, args.repeat // 2))
    finally:
        plan.grid_keys = keys

    vm, am = default_limits(robot)
    vel, acc = np.append(vm, speed), np.append(am, accel)
    s, q = targets.s, report.q
    spline = toppra.SplineInterpolator(s, np.column_stack([q, s]))
    t0 = time.perf_counter()
    d_grid, d_sd, d_time = toppra_alone(spline, None, vel, acc)
    t_default = time.perf_counter() - t0
    worst_v, worst_a, _ = plan._dense_check(spline, d_grid, d_sd, vel, acc, s)
    same_n = np.linspace(0.0, s[-1], len(timing.grid_s))
    t0 = time.perf_counter()
    _, n_sd, n_time = toppra_alone(spline, same_n, vel, acc)
    t_same_n = time.perf_counter() - t0
    n_v, n_a, _ = plan._dense_check(spline, same_n, n_sd, vel, acc, s)
    points = len(d_grid)
    while True:  # the coarsest uniform grid as accurate as ours
        grid = np.linspace(0.0, s[-1], points)
        t0 = time.perf_counter()
        _, u_sd, u_time = toppra_alone(spline, grid, vel, acc)
        t_uniform = time.perf_counter() - t0
        if abs(u_time / timing.duration - 1.0) <= 1e-3 or points > 2_000_000:
            break
        points *= 2
    u_v, u_a, _ = plan._dense_check(spline, grid, u_sd, vel, acc, s)
    estimate = trapezoid_estimate(length, speed, accel)
    print(
        f"{len(targets):,} targets over {length * 1e3:.1f} mm at {args.speed_mm_s:g} mm/s, "
        f"{args.accel_mm_s2:g} mm/s^2; load {os.getloadavg()[0]:.2f}"
    )
    print(
        f"plan_timing:                       {t_plan * 1e3:8.1f} ms, path time {timing.duration:.4f} s, "
        f"{len(timing.grid_s)} grid points, limits kept between them"
    )
    print(
        f"earlier grid (every target):        {t_earlier * 1e3:8.1f} ms, path time {earlier.duration:.4f} s "
        f"({len(earlier.grid_s)} grid points; {t_earlier / t_plan:.1f}x slower)"
    )
    print(
        f"toppra alone, its default grid:     {t_default * 1e3:8.1f} ms, path time {d_time:.4f} s, {len(d_grid)} points; "
        f"between them it passes the limits by up to {max(worst_v.max(), worst_a.max()) * 100 - 100:.0f} %"
    )
    print(
        f"toppra alone, uniform grid of as many points as ours: {t_same_n * 1e3:8.1f} ms, path time {n_time:.4f} s "
        f"(passes the limits by up to {max(n_v.max(), n_a.max()) * 100 - 100:.1f} % between them)"
    )
    print(
        f"toppra alone, uniform grid of the same accuracy: {t_uniform * 1e3:8.1f} ms, path time {u_time:.4f} s, "
        f"{points} points (passes the limits by up to {max(u_v.max(), u_a.max()) * 100 - 100:.1f} % between them)"
    )
    print(f"ours / toppra on the grid of the same accuracy: {t_plan / t_uniform:.2f}x (goal <= 2x)")
    print(
        f"trapezoid estimate: {estimate:.4f} s ({(timing.duration / estimate - 1) * 100:+.1f} % below the timed path)"
    )
    stretches = timing.slow_stretches()
    print(
        f"stretches slower than asked: {len(stretches)}"
        + (f", the first held back by {stretches[0][2]}" if stretches else "")
    )


if __name__ == "__main__":
    main()
