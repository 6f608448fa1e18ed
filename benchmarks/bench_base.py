"""Benchmark: base placement (cadpath.optimize.optimize_base) on the demo's two paths, beside the
same search with every failing target explained (the earlier code: the verdicts are the same), and
a plain ur-analytic-ik loop over the same bases (every target's IK, one pose at a time), in one run.

Run: ``python benchmarks/bench_base.py``. Also the earlier scoring, one placement at a time (a robot
placed and its IK solved per placement), with the check that both choose the same base. Goal (issue 29): faster than the plain ur-analytic-ik loop.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cadpath.optimize.placement as placement  # noqa: E402
from cadpath.project import Project  # noqa: E402


def main() -> None:
    import ur_analytic_ik

    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    robot = project.robot()
    paths = [project.targets(n) for n in ("seam", "plate_edge")]
    kw = {"x": (-0.4, 0.2), "y": (-0.3, 0.3), "yaw_deg": (-180, 180), "grid": 7, "yaw_steps": 12, "collisions": False}
    n_targets = sum(len(t) for t in paths)
    print(f"{n_targets} targets, grid 7 x 7 x 12 yaws + the pattern search; load {os.getloadavg()[0]:.1f}")

    t = time.perf_counter()
    ours = placement.optimize_base(robot, paths, **kw)
    t_ours = time.perf_counter() - t

    # the earlier grid scoring: one placement at a time, a robot placed (and its IK solved) for each
    z = float(robot.base[2, 3])
    t = time.perf_counter()
    one_by_one = placement.optimize_base(
        robot,
        paths,
        **kw,
        score_many=lambda where: [placement.placement_score(robot, paths, x, y, z, w) for x, y, w in where],
    )
    t_one = time.perf_counter() - t
    same = (one_by_one.x, one_by_one.y, one_by_one.yaw_deg, one_by_one.fraction) == (
        ours.x,
        ours.y,
        ours.yaw_deg,
        ours.fraction,
    )
    same = same and np.array_equal(one_by_one.heat, ours.heat)

    from cadpath.reach.check import check_reachability

    original = placement.check_reachability

    def explained(*args, **kwargs):
        kwargs.pop("explain", None)
        return check_reachability(*args, **kwargs)

    placement.check_reachability = explained
    t = time.perf_counter()
    before = placement.optimize_base(robot, paths, **kw)
    t_before = time.perf_counter() - t
    placement.check_reachability = original
    assert (before.x, before.y, before.yaw_deg, before.fraction) == (ours.x, ours.y, ours.yaw_deg, ours.fraction)

    # the peer: the same grid of bases, every target's IK by ur-analytic-ik, one pose at a time
    from dataclasses import replace

    xs, ys = np.linspace(*kw["x"], 7), np.linspace(*kw["y"], 7)
    yaws = np.linspace(-180, 180, 12, endpoint=False)
    poses = np.concatenate([p.poses for p in paths])
    t = time.perf_counter()
    best = 0
    for x in xs:
        for y in ys:
            for yaw in yaws:
                placed = replace(robot, base=placement._pose(x, y, float(robot.base[2, 3]), np.radians(yaw)))
                flanges = placed.flange_in_dh(poses)
                reached = sum(1 for f in flanges if len(ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(f))))
                best = max(best, reached)
    t_peer = time.perf_counter() - t
    peer_n = len(xs) * len(ys) * len(yaws)
    print(
        f"ours      {t_ours:7.2f} s  {ours.evaluated} placements, best {ours.fraction:.1%} at x {ours.x:.3f} y {ours.y:.3f}"
    )
    print(
        f"one by one{t_one:7.2f} s  the earlier scoring, a placement at a time ({t_one / t_ours:.2f}x ours); "
        f"the same base and heat map: {same}"
    )
    print(
        f"explained {t_before:7.2f} s  the same search explaining every failing target ({t_before / t_ours:.2f}x ours)"
    )
    print(f"ur-ik loop{t_peer:7.2f} s  {peer_n} placements, IK only (best {best / n_targets:.1%}); "
          f"ours per placement {t_ours / ours.evaluated * 1e3:.1f} ms vs {t_peer / peer_n * 1e3:.1f} ms: "
          f"{(t_peer / peer_n) / (t_ours / ours.evaluated):.2f}x  goal > 1: {'met' if t_ours / ours.evaluated < t_peer / peer_n else 'NOT met'}")  # fmt: skip


if __name__ == "__main__":
    main()
