"""Benchmark: timing a 10^4-target path under the UR5's joint limits.

Run: ``python benchmarks/bench_timing.py [--targets N] [--speed-mm-s V] [--accel-mm-s2 A]``.

The demo project's seam is discretized to N targets (the tool orientation Slerped between the
key points) and checked; ``plan_timing`` (toppra's
TOPP-RA under the joint velocity and acceleration limits plus the TCP's speed and acceleration)
is timed in the same run as the trapezoid estimate an offline tool gives for the same path
(L / v + v / a), and both path times and their difference are printed. Goal: under 1 s.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from timing import best_of  # benchmarks/timing.py

from cadpath.project import Project
from cadpath.reach import check_reachability
from cadpath.timing import plan_timing, trapezoid_estimate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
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

    timing = plan_timing(robot, targets, speed=speed, accel=accel, report=report)
    t_plan = best_of(lambda: plan_timing(robot, targets, speed=speed, accel=accel, report=report), args.repeat)
    t0 = time.perf_counter()
    estimate = trapezoid_estimate(length, speed, accel)
    t_trap = time.perf_counter() - t0
    print(
        f"{len(targets):,} targets over {length * 1e3:.1f} mm at {args.speed_mm_s:g} mm/s, {args.accel_mm_s2:g} mm/s^2"
    )
    print(f"plan_timing (TOPP-RA):  {t_plan * 1e3:8.1f} ms to compute   goal < 1000 ms")
    print(f"trapezoid estimate:     {t_trap * 1e6:8.1f} us to compute")
    print(
        f"path time: timed {timing.duration:.3f} s, trapezoid {estimate:.3f} s, "
        f"difference {timing.duration - estimate:+.3f} s ({(timing.duration / estimate - 1) * 100:+.1f} %)"
    )
    stretches = timing.slow_stretches()
    print(
        f"stretches slower than asked: {len(stretches)}"
        + (f", the first held back by {stretches[0][2]}" if stretches else "")
    )


if __name__ == "__main__":
    main()
