"""Benchmark: check 10,000 path targets on a UR5, cadpath against per-target iterative IK.

Run: ``python benchmarks/bench_reach.py [--targets N] [--peer-sample M]``.

Measured in one run:
- cadpath ``check_reachability`` without collisions (closed-form IK of all 8 branches, FK
  verification, limits, branch choice, singularity, jumps), and again with collisions against the
  demo cell (table, fixture, work-piece), on the demo project's seam discretized to N targets;
- a plain Pinocchio damped-least-squares loop in Python, each target from a random seed (as a
  naive checker treats independent targets), on a sample of the targets;
- Robotics Toolbox for Python's C++ ``ik_LM`` on the same sample, when it is installed (the
  ``bench`` extra).
- the check again after an edit that moves three targets in the middle of the path, with the
  path's last check kept (``ReachMemo``: the IK of unchanged blocks and the collision verdicts of
  unchanged joint angles reused), against the same check from scratch; the reports are asserted
  equal.
Per-target microseconds and the ratios are printed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from timing import best_of  # benchmarks/timing.py

from cadpath.project import Project
from cadpath.reach import CollisionChecker, ReachMemo, check_reachability
from cadpath.robot.robot import Robot

ROOT = Path(__file__).resolve().parents[1]


def dls_loop(robot: Robot, poses: np.ndarray, rng: np.random.Generator, iterations: int = 200) -> tuple[float, int]:
    """Plain damped least squares with Pinocchio, one target at a time from a random seed."""
    model, data, fid = robot.model, robot.model.createData(), robot.flange_id
    flanges = robot.tool_to_flange_in_base(poses)
    converged = 0
    t0 = time.perf_counter()
    for flange in flanges:
        target = pin.SE3(flange)
        q = rng.uniform(-np.pi, np.pi, 6)
        for _ in range(iterations):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(target)).vector
            if np.linalg.norm(err) < 1e-9:
                converged += 1
                break
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            q = pin.integrate(model, q, jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err))
    return time.perf_counter() - t0, converged


def rtb_loop(robot: Robot, poses: np.ndarray, rng: np.random.Generator) -> tuple[float, int] | None:
    """Robotics Toolbox's C++ Levenberg-Marquardt ik_LM, each target from a random seed."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    text = Path(robot.urdf_path).read_text().replace("package://", str(Path(robot.urdf_path).parents[4]) + "/")
    tmp = Path("/tmp/cadpath_bench_ur5.urdf")
    tmp.write_text(text)
    erobot = rtb.Robot.URDF(str(tmp))  # deprecated in 1.5 but still the one-call loader
    flanges = robot.tool_to_flange_in_base(poses)
    converged = 0
    t0 = time.perf_counter()
    for flange in flanges:
        sol = erobot.ik_LM(flange, end="tool0", q0=rng.uniform(-np.pi, np.pi, 6), ilimit=100, slimit=1, tol=1e-18)
        converged += int(bool(sol.success))
    return time.perf_counter() - t0, converged


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=10_000)
    parser.add_argument("--peer-sample", type=int, default=500, help="targets given to the per-target peers")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()

    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    length = float(project.targets("seam").s[-1])
    for seg in project.doc.paths[0].segments:
        seg.step = length / args.targets
    targets = project.targets("seam")
    robot = project.robot()
    poses = targets.poses
    n = len(poses)
    checker = CollisionChecker(robot, project.cell().world_meshes())

    report = check_reachability(robot, targets, collisions=False)
    t_plain = best_of(lambda: check_reachability(robot, targets, collisions=False), args.repeat)
    t_coll = best_of(lambda: check_reachability(robot, targets, cell=checker), 3)
    full = check_reachability(robot, targets, cell=checker)
    narrow_only = CollisionChecker(robot, project.cell().world_meshes(), broad_phase=False)
    t_narrow = best_of(lambda: check_reachability(robot, targets, cell=narrow_only), 3)
    same = check_reachability(robot, targets, cell=narrow_only)
    assert (same.reason == full.reason).all() and (same.detail == full.detail).all(), (
        "the broad phase changed a verdict"
    )

    memo = ReachMemo()
    check_reachability(robot, targets, cell=checker, memo=memo)
    edits = iter(range(1, 10**6))

    def edited() -> np.ndarray:  # three targets moved by a new amount each time
        moved = np.array(poses)
        moved[n // 2 : n // 2 + 3, 0, 3] += 1e-5 * next(edits)
        return moved

    t_memo = best_of(lambda: check_reachability(robot, edited(), cell=checker, memo=memo), args.repeat)
    t_fresh = best_of(lambda: check_reachability(robot, edited(), cell=checker), 3)
    last = edited()
    kept, fresh = (
        check_reachability(robot, last, cell=checker, memo=memo),
        check_reachability(robot, last, cell=checker),
    )
    assert np.array_equal(kept.q, fresh.q) and (kept.reason == fresh.reason).all(), "the memo changed a report"

    rng = np.random.default_rng(0)
    sample = poses[rng.choice(n, size=min(args.peer_sample, n), replace=False)]
    t_dls, ok_dls = dls_loop(robot, sample, rng)
    rtb = rtb_loop(robot, sample, rng)

    us = 1e6
    print(f"targets: {n:,} on the demo project's seam (UR5, 120 mm TCP); reachable {report.fraction * 100:.1f} %")
    print(f"  with collisions: {full.summary().splitlines()[1]}")
    print(
        f"cadpath check, no collisions:   {t_plain * 1e3:8.1f} ms  {t_plain / n * us:8.2f} us/target (best of {args.repeat})"
    )
    per = t_coll / n * us
    print(
        f"cadpath check, with collisions: {t_coll * 1e3:8.1f} ms  {per:8.2f} us/target "
        f"(goal <= 10 us at 10^4 targets: {'met' if per <= 10.0 else 'NOT met'})"
    )
    print(
        f"  the same without the broad phase: {t_narrow * 1e3:8.1f} ms  {t_narrow / n * us:8.2f} us/target "
        f"(verdicts identical; broad phase {t_narrow / t_coll:.2f}x faster)"
    )
    print(
        f"  after an edit of 3 targets, the last check kept: {t_memo * 1e3:8.1f} ms; from scratch "
        f"{t_fresh * 1e3:8.1f} ms; ratio {t_fresh / t_memo:.1f}x (reports identical)"
    )
    m = len(sample)
    print(f"Pinocchio DLS loop (random seed): {t_dls / m * us:8.1f} us/target, converged {ok_dls}/{m}")
    print(f"  ratio DLS / cadpath (no collisions): {t_dls / m / (t_plain / n):8.1f}x")
    if rtb is None:
        print("Robotics Toolbox ik_LM: not installed (pip install -e '.[bench]')")
    else:
        t_rtb, ok_rtb = rtb
        print(f"Robotics Toolbox ik_LM (C++, random seed): {t_rtb / m * us:8.1f} us/target, converged {ok_rtb}/{m}")
        print(f"  ratio ik_LM / cadpath (no collisions): {t_rtb / m / (t_plain / n):8.1f}x")


if __name__ == "__main__":
    main()
