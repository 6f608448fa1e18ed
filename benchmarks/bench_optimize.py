"""Benchmark: the free tool rotation search on 1,000 targets x 73 angles x 8 branches.

Run: ``python benchmarks/bench_optimize.py [--targets N]``.

Measured in one run, on the demo seam resampled to N targets with the robot moved so that the
path is not reachable as authored:
- cadpath's search (batched IK of every target x angle, Viterbi), without and with collisions;
- a brute-force evaluation of the same grid: the IK of every (target, angle) pose solved one at a
  time, then the same dynamic programme (what a per-pose checker would do);
- RoboDK's default grid (+-180 degrees in 20 degree steps) with cadpath's search: reachable fraction.
Times, the reachable fractions and the ratio are printed (goal: under 1 s without collisions and
under 5 s with them for 1,000 x 73 x 8).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cadpath.optimize import optimize_tool_rotation, rotate_about_tool_z
from cadpath.project import Project
from cadpath.reach import CollisionChecker, check_reachability

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000)
    args = parser.parse_args()
    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    doc = project.doc.model_copy(deep=True)
    length = float(project.targets("seam").s[-1])
    for seg in doc.paths[0].segments:
        seg.step = length / args.targets
    doc.robot.base[0][3] = -0.27  # the far end is hard to reach as authored
    project = project.derive(doc)
    robot = project.robot()
    targets = project.targets("seam")
    checker = CollisionChecker(robot, project.cell().world_meshes())
    before = check_reachability(robot, targets, cell=checker)

    t0 = time.perf_counter()
    plain = optimize_tool_rotation(robot, targets, collisions=False)
    t_plain = time.perf_counter() - t0
    t0 = time.perf_counter()
    full = optimize_tool_rotation(robot, targets, cell=checker)
    t_full = time.perf_counter() - t0

    grid = np.radians(plain.grid_deg)
    t0 = time.perf_counter()
    for pose in targets.poses:  # the same grid, one pose at a time
        robot.solve_ik(rotate_about_tool_z(np.repeat(pose[None], len(grid), axis=0), grid))
    t_brute_ik = time.perf_counter() - t0
    robodk = optimize_tool_rotation(robot, targets, cell=checker, step_deg=20.0)

    n, k = len(targets), len(plain.grid_deg)
    print(f"{n:,} targets x {k} angles x 8 branches on the demo seam (UR5 moved to x = -0.27 m)")
    print(f"as authored: reachable {before.fraction * 100:.1f} %")
    print(f"cadpath, no collisions:   {t_plain:7.2f} s, reachable {plain.report.fraction * 100:.1f} % (goal < 1 s)")
    print(f"cadpath, with collisions: {t_full:7.2f} s, reachable {full.report.fraction * 100:.1f} % (goal < 5 s)")
    print(
        f"brute-force IK of the same grid, pose by pose: {t_brute_ik:7.2f} s (IK alone); ratio {t_brute_ik / t_plain:.1f}x"
    )
    print(f"RoboDK's default grid (+-180 deg in 20 deg steps): reachable {robodk.report.fraction * 100:.1f} %")


if __name__ == "__main__":
    main()
