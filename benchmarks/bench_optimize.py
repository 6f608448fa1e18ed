"""Benchmark: the free tool rotation search on 1,000 targets x 72 angles x 8 branches.

Run: ``python benchmarks/bench_optimize.py [--targets N] [--repeat R]``.

Measured in one run, on the demo seam resampled to N targets with the robot moved back so that
the optimum without collisions puts the upper arm through the table at most targets:
- the batched IK of the whole grid (every target x angle pose in one ``solve_ik`` call);
- cadpath's search without and with collisions, and the earlier search beside it (the array form
  of the programme, every collision checked configuration by configuration), with the check that
  both give the same optimum;
- ur-analytic-ik over the same grid pose by pose (the peer), and RoboDK's default grid.
Each time is the best of R runs (the machine is shared). Goals (issue 29): the search without
collisions within 1.5x of its batched IK, with collisions under 2 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import ur_analytic_ik

from cadpath.optimize import optimize_tool_rotation, rotate_about_tool_z
from cadpath.project import Project
from cadpath.reach import CollisionChecker, check_reachability

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.earlier_search import earlier_search  # noqa: E402  (the earlier code path)


def best(repeat: int, run: Callable[[], object]) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=7)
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
    r = args.repeat
    optimize_tool_rotation(robot, targets, collisions=False)  # load the compiled programme once

    grid = np.radians(np.arange(-180.0, 180.0, 5.0))
    n, k = len(targets), len(grid)
    all_poses = np.repeat(targets.poses, k, axis=0)
    t_ik, _ = best(r, lambda: robot.solve_ik(rotate_about_tool_z(all_poses, np.tile(grid, n))))
    t_plain, plain = best(r, lambda: optimize_tool_rotation(robot, targets, collisions=False))
    t_full, full = best(r, lambda: optimize_tool_rotation(robot, targets, cell=checker))
    with earlier_search():
        t_old_plain, old_plain = best(r, lambda: optimize_tool_rotation(robot, targets, collisions=False))
        t_old_full, old_full = best(1, lambda: optimize_tool_rotation(robot, targets, cell=checker))
    same = all(
        a.cost == b.cost and np.array_equal(a.report.q, b.report.q)  # type: ignore[attr-defined]
        for a, b in ((plain, old_plain), (full, old_full))
    )

    def peer() -> None:
        for f in robot.flange_in_dh(rotate_about_tool_z(all_poses, np.tile(grid, n))):
            ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(f))

    t_peer, _ = best(1, peer)
    robodk = optimize_tool_rotation(robot, targets, cell=checker, step_deg=20.0)
    load = os.getloadavg()[0]
    print(f"{n:,} targets x {k} angles x 8 branches on the demo seam (UR5 moved to x = -0.27 m), load {load:.2f}")
    print(
        f"as authored: reachable {before.fraction * 100:.1f} %; the optimum without collisions collides at "
        f"{checker.colliding(plain.report.q).mean() * 100:.0f} % of the targets"
    )  # type: ignore[attr-defined]
    print(f"batched IK of the grid:          {t_ik:6.3f} s")
    print(
        f"search, no collisions:           {t_plain:6.3f} s = {t_plain / t_ik:.2f}x its IK (goal <= 1.5x); "
        f"earlier {t_old_plain:6.3f} s ({t_old_plain / t_plain:.1f}x slower)"
    )
    print(
        f"search, with collisions:         {t_full:6.3f} s (goal < 2 s); earlier {t_old_full:6.3f} s "
        f"({t_old_full / t_full:.1f}x slower); reachable {full.report.fraction * 100:.1f} %"
    )  # type: ignore[attr-defined]
    print(f"same optimum as the earlier search (cost and joint path, to the bit): {same}")
    print(f"ur-analytic-ik over the grid, pose by pose: {t_peer:6.3f} s = {t_peer / t_plain:.1f}x the whole search")
    print(f"RoboDK's default grid (+-180 deg in 20 deg steps): reachable {robodk.report.fraction * 100:.1f} %")


if __name__ == "__main__":
    main()
