"""Timing: time-optimal parameterisation under joint and TCP limits, and the cycle time.

References: the closed form L / v + v / a of a trapezoidal profile for a straight line far from
the joint limits, finite differences of the returned joint path against the returned joint
velocities, and the limits themselves.
"""

from __future__ import annotations

import numpy as np
import pytest

from cadpath.path import Path
from cadpath.path.segments import TOOL_DOWN, LinearSegment
from cadpath.reach import check_reachability
from cadpath.robot import load_robot
from cadpath.timing import TimingError, cycle_time, joint_move_time, plan_timing, trapezoid_estimate

ROBOT = load_robot("ur5", base=np.diag([-1.0, -1.0, 1.0, 1.0]), tcp=np.eye(4))


def _line(y: float, length: float = 0.6, step: float = 0.002):  # type: ignore[no-untyped-def]
    a, b = [-length / 2, y, 0.3], [length / 2, y, 0.3]
    targets = Path([LinearSegment([a, b], TOOL_DOWN, step=step, spacing="uniform")]).discretize()
    return targets, check_reachability(ROBOT, targets, collisions=False)


def test_a_straight_line_far_from_the_limits_takes_the_trapezoid_time():
    targets, report = _line(0.3)
    v, a = 0.1, 1.0
    timing = plan_timing(ROBOT, targets, speed=v, accel=a, report=report)
    length = float(targets.s[-1])
    assert abs(timing.duration - (length / v + v / a)) <= 0.02 * (length / v + v / a)
    assert abs(timing.duration - trapezoid_estimate(length, v, a)) <= 0.02 * timing.duration
    middle = (targets.s > 0.1 * length) & (targets.s < 0.9 * length)
    np.testing.assert_allclose(timing.tcp_speed[middle], v, rtol=1e-3)
    assert {timing.limiting[i] for i in np.flatnonzero(middle)} == {"tcp speed"}
    assert timing.t[0] == 0.0 and np.all(np.diff(timing.t) > 0)
    # the joint velocities are the derivatives of the joint path along the timing
    dq = np.gradient(timing.q, timing.t, axis=0)
    np.testing.assert_allclose(dq[middle], timing.qd[middle], atol=2e-3 * np.abs(timing.qd).max())


def test_the_timed_joint_path_is_the_checked_one():
    targets, report = _line(0.25)
    timing = plan_timing(ROBOT, targets, speed=0.05, accel=0.5, report=report)
    assert np.array_equal(timing.q, report.q)
    fresh = plan_timing(ROBOT, targets, speed=0.05, accel=0.5, q_start=report.q[0])
    np.testing.assert_allclose(fresh.q, report.q, atol=1e-12)


def test_near_the_shoulder_singularity_a_named_joint_slows_the_line_within_its_limits():
    targets, report = _line(0.112)  # the wrist centre passes the shoulder's inner cylinder
    v, a = 0.25, 2.0
    timing = plan_timing(ROBOT, targets, speed=v, accel=a, report=report)
    length = float(targets.s[-1])
    assert timing.duration > 1.01 * (length / v + v / a)
    stretches = timing.slow_stretches()
    assert stretches and all(what.startswith("joint 1 ") for _, _, what in stretches)
    assert np.all(np.abs(timing.qd) <= timing.joint_velocity_limits * (1 + 1e-6))
    assert np.all(np.abs(timing.qdd) <= timing.joint_acceleration_limits * (1 + 1e-6))
    assert np.all(timing.tcp_speed <= v * (1 + 1e-6))
    slowest = int(np.argmin(timing.tcp_speed[10:-10])) + 10
    assert timing.limiting[slowest].startswith("joint 1")


def test_the_cycle_time_adds_up():
    targets, report = _line(0.3, length=0.2)
    home = np.radians([0.0, -90.0, 90.0, -90.0, -90.0, 0.0])
    v, a = 0.05, 0.5
    cycle = cycle_time(ROBOT, targets, speed=v, accel=a, approach=0.02, report=report, home=home)
    names = [n for n, _ in cycle.parts]
    assert names == ["joint move to the approach", "approach", "path", "retract", "joint move home"]
    assert abs(cycle.total - sum(t for _, t in cycle.parts)) <= 1e-12
    parts = dict(cycle.parts)
    # 20 mm straight in and out, from and to rest: the trapezoid of 20 mm
    assert parts["approach"] == pytest.approx(0.02 / v + v / a, rel=0.02)
    assert parts["retract"] == pytest.approx(0.02 / v + v / a, rel=0.02)
    assert parts["path"] == pytest.approx(cycle.path.duration)
    vmax, amax = cycle.path.joint_velocity_limits, cycle.path.joint_acceleration_limits
    assert parts["joint move to the approach"] > 0
    # a joint move: the slowest joint's trapezoid, closed form
    d = np.pi / 2
    assert joint_move_time(np.zeros(6), [0, 0, d, 0, 0, 0], vmax, amax) == pytest.approx(
        d / vmax[2] + vmax[2] / amax[2] if d >= vmax[2] ** 2 / amax[2] else 2 * np.sqrt(d / amax[2])
    )
    assert "cycle time" in cycle.summary()


def test_bad_timing_input_is_refused_with_the_reason():
    targets, report = _line(0.3)
    for speed in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(TimingError, match="speed must be"):
            plan_timing(ROBOT, targets, speed=speed, accel=1.0, report=report)
    with pytest.raises(TimingError, match="accel must be positive"):
        plan_timing(ROBOT, targets, speed=0.1, accel=0.0, report=report)
    with pytest.raises(TimingError, match="joint_velocity_limits must be 6 positive numbers"):
        plan_timing(ROBOT, targets, speed=0.1, accel=1.0, report=report, joint_velocity_limits=[1, 2, 3])
    far = Path([LinearSegment([[0.5, 0.3, 0.3], [1.5, 0.3, 0.3]], TOOL_DOWN, step=0.01)]).discretize()
    far_report = check_reachability(ROBOT, far, collisions=False)
    assert not far_report.ok.all()
    with pytest.raises(TimingError, match=r"targets fail the reachability check \(.*\); make the path reachable first"):
        plan_timing(ROBOT, far, speed=0.1, accel=1.0, report=far_report)


_VARIANT = {
    "urscript": "project.json",
    "rapid": "project_abb.json",
    "krl": "project_kuka.json",
    "fanuc": "project_fanuc.json",
}


@pytest.mark.parametrize("fmt", ["urscript", "rapid", "krl", "fanuc"])
def test_timed_speeds_in_programs_are_ones_the_joints_can_hold(fmt):
    from pathlib import Path as FilePath

    from cadpath.export import ExportOptions, export_path
    from cadpath.project import Project
    from tests.program_parsers import parse_fanuc, parse_krl, parse_rapid, parse_urscript

    project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / _VARIANT[fmt])
    asked = 0.5
    # every target a linear move, so that move i goes into target i
    plain = export_path(project, ExportOptions(fmt=fmt, path="seam", speed=asked, arcs="linear"))
    timed = export_path(project, ExportOptions(fmt=fmt, path="seam", speed=asked, arcs="linear", timed_speeds=True))

    def parse(result):  # type: ignore[no-untyped-def]
        texts = [t for _, t in result.files]
        return {"urscript": parse_urscript, "rapid": parse_rapid, "krl": parse_krl, "fanuc": parse_fanuc}[fmt](*texts)

    a, b = parse(plain), parse(timed)
    assert len(a.moves) == len(b.moves)
    for ma, mb in zip(a.moves, b.moves, strict=True):  # the same poses, only the speeds differ
        if ma.pose is not None:
            np.testing.assert_allclose(mb.pose, ma.pose, atol=1e-9)
    path_moves = [m for m in b.moves if m.kind in ("linear", "circular")][1:-1]  # the path, not in and out
    speeds = np.array([m.speed for m in path_moves])
    assert np.all(speeds <= asked + 1e-6) and np.any(speeds < 0.5 * asked)
    assert all(m.speed == pytest.approx(asked) for m in a.moves if m.kind in ("linear", "circular"))
    # at each move's own speed the joints stay within their limits: |dq/ds| v <= v_max, with dq/ds
    # from the checked joint path's differences (the limits from the data sheet)
    q = timed.report.q[timed.approach_count : timed.approach_count + len(timed.job.poses)]
    s = timed.job.s
    slope = np.abs(np.diff(q, axis=0)) / np.diff(s)[:, None]
    vmax = np.radians(project.robot().spec.joint_speed_deg)  # the arm's data sheet
    assert len(path_moves) == len(s) - 1  # the moves into targets 1 .. N - 1
    per_target = np.array([m.speed for m in path_moves])
    assert np.all(slope * per_target[:, None] <= vmax * 1.1)


# -- the demo seam against references cadpath did not write ------------------------------------------------

_DEMO: dict[str, object] = {}


def _demo_seam():  # type: ignore[no-untyped-def]
    if not _DEMO:
        from pathlib import Path as FilePath

        from cadpath.project import Project

        project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / "project.json")
        robot = project.robot()
        targets = project.targets("seam")
        _DEMO.update(robot=robot, targets=targets, report=check_reachability(robot, targets, collisions=False))
    return _DEMO["robot"], _DEMO["targets"], _DEMO["report"]


def _rebuilt_ratios(timing):  # type: ignore[no-untyped-def]
    """The motion the timing describes, rebuilt with scipy's own not-a-knot spline q(s) through the
    targets and constant path acceleration on each grid interval (ds/dt squared linear in s), at 41
    points per interval: the largest |qd| / limit and |qdd| / limit anywhere."""
    from scipy.interpolate import CubicSpline

    keep = np.concatenate([[True], np.diff(timing.s) > 1e-12])
    spline = CubicSpline(timing.s[keep], timing.q[keep], bc_type="not-a-knot")
    g, sd = timing.grid_s, timing.grid_sd
    ds = np.diff(g)
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * ds)
    u = np.linspace(0.0, 1.0, 41)
    ss = (g[:-1, None] + u * ds[:, None]).ravel()
    sd2 = np.maximum((sd[:-1, None] ** 2 + 2 * sdd[:, None] * u * ds[:, None]).ravel(), 0.0)
    acc_s = np.repeat(sdd, len(u))
    v = np.abs(spline(ss, 1)) * np.sqrt(sd2)[:, None] / timing.joint_velocity_limits
    a = np.abs(spline(ss, 2) * sd2[:, None] + spline(ss, 1) * acc_s[:, None]) / timing.joint_acceleration_limits
    # the grid's times are the integral of dt = ds / (ds/dt) under that profile
    t = np.concatenate([[0.0], np.cumsum(2 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300))])
    np.testing.assert_allclose(t, timing.grid_t, rtol=1e-9, atol=1e-12)
    return float(v.max()), float(a.max())


@pytest.mark.parametrize("speed", [0.2, 0.5])
def test_the_timed_motion_keeps_the_joint_limits_between_targets(speed):
    robot, targets, report = _demo_seam()
    timing = plan_timing(robot, targets, speed=speed, accel=1.0, report=report)
    v, a = _rebuilt_ratios(timing)
    assert v <= 1.0 + 2e-4 and a <= 1.0 + 2e-4
    assert a > 0.95  # a joint's acceleration binds there (the check is not vacuous)
    # the second divided differences of the reported (t, q) are bounded by the motion's accelerations
    t, q = timing.t, timing.q
    d2 = (
        2
        * ((q[2:] - q[1:-1]) / (t[2:] - t[1:-1])[:, None] - (q[1:-1] - q[:-2]) / (t[1:-1] - t[:-2])[:, None])
        / (t[2:] - t[:-2])[:, None]
    )
    assert np.max(np.abs(d2) / timing.joint_acceleration_limits) <= 1.0 + 2e-4


def _toppra_fine(robot, targets, q, speed, accel, step=1e-4):  # type: ignore[no-untyped-def]
    """toppra called directly on a uniform grid of ``step``: the reference optimum."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    from cadpath.timing import default_limits

    vm, am = default_limits(robot)
    s = targets.s
    path = toppra.SplineInterpolator(s, np.column_stack([q, s]))
    grid = np.linspace(0.0, s[-1], int(np.ceil(s[-1] / step)) + 1)
    v, a = np.append(vm, speed), np.append(am, accel)
    instance = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.column_stack([-v, v])),
            constraint.JointAccelerationConstraint(
                np.column_stack([-a, a]), discretization_scheme=constraint.DiscretizationType.Interpolation
            ),
        ],
        path,
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    sd = np.maximum(sd, 0.0)
    return float(np.sum(2 * np.diff(grid) / (sd[:-1] + sd[1:])))


@pytest.mark.parametrize(("speed", "accel"), [(0.01, 1.0), (0.05, 0.5), (0.2, 1.0), (0.5, 1.0)])
def test_the_timing_is_the_optimum_of_a_fine_grid(speed, accel):
    robot, targets, report = _demo_seam()
    timing = plan_timing(robot, targets, speed=speed, accel=accel, report=report)
    reference = _toppra_fine(robot, targets, report.q, speed, accel)
    # the fine grid's optimum passes the limits a little between its points; ours keeps them
    assert reference * 0.999 <= timing.duration <= reference * 1.005
    if speed <= 0.05:  # no joint limit binds: the closed-form trapezoid
        assert timing.duration == pytest.approx(trapezoid_estimate(float(targets.s[-1]), speed, accel), rel=5e-3)


@pytest.mark.parametrize("fmt", ["urscript", "krl", "fanuc"])
def test_the_cycle_time_times_the_joint_moves_the_program_writes(fmt):
    """The exported program's joint moves timed from their own text (closed-form trapezoids: a UR
    movej's leading joint at its a and v; a KUKA PTP's axes at the BAS(#VEL_PTP) share, a Fanuc J
    move's at its percentage, of the arm's data-sheet speeds), against the cycle time of the same
    program."""
    import re
    from pathlib import Path as FilePath

    from cadpath.export import ExportOptions, export_path
    from cadpath.project import Project
    from cadpath.timing import JointMoves

    project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / _VARIANT[fmt])
    spec = project.robot().spec
    home_deg = spec.home_deg
    result = export_path(project, ExportOptions(fmt=fmt, path="seam", home_deg=home_deg))
    text = result.files[0][1]
    home = project.robot().from_controller(np.radians(home_deg))
    q_app = result.report.q[0]  # the first move's end: the approach point's checked joints
    d = np.abs(q_app - home)
    if fmt == "urscript":
        moves = re.findall(r"movej\(\[([^\]]+)\], a=([0-9.]+), v=([0-9.]+)", text)
        first = np.array([float(x) for x in moves[0][0].split(",")])
        np.testing.assert_allclose(first, home, atol=1e-6)
        a, v = float(moves[0][1]), float(moves[0][2])
        lead = float(d.max())
        expected = lead / v + v / a if lead >= v * v / a else 2 * np.sqrt(lead / a)
    else:
        found = re.search(r"BAS\(#VEL_PTP, (\d+)\)", text) or re.search(r"J P\[\d+\] (\d+)% FINE", text)
        pct = int(found.group(1))
        v = np.radians(np.array(spec.joint_speed_deg)) * pct / 100
        a = np.radians(np.array(spec.joint_accel_deg))
        expected = float(np.max(np.where(d >= v * v / a, d / v + v / a, 2 * np.sqrt(d / a))))
    targets = project.targets("seam")
    report = check_reachability(project.robot(), targets, cell=project.cell().world_meshes())  # as exported
    cycle = cycle_time(
        project.robot(),
        targets,
        speed=0.05,
        accel=0.5,
        approach=0.02,
        report=report,
        home=home,
        joint_moves=JointMoves(fmt, 0.5),
    )
    assert dict(cycle.parts)["joint move to the approach"] == pytest.approx(expected, rel=1e-3)
    fastest = cycle_time(project.robot(), targets, speed=0.05, accel=0.5, report=report, home=home)
    assert dict(fastest.parts)["joint move to the approach"] < 0.5 * expected  # the arm could go faster


def test_the_slowdowns_cover_every_slow_target_with_its_real_minimum_and_limits():
    targets, report = _line(0.112)
    v, a = 0.25, 2.0
    timing = plan_timing(ROBOT, targets, speed=v, accel=a, report=report)
    slowdowns = timing.slowdowns()
    covered = np.zeros(len(targets), dtype=bool)
    for d in slowdowns:
        assert not covered[d.first : d.last + 1].any()
        covered[d.first : d.last + 1] = True
        assert d.min_speed <= float(np.min(timing.tcp_speed[d.first : d.last + 1])) + 1e-12
        assert set(timing.limiting[d.first : d.last + 1]) == set(d.limits)
        assert d.first <= d.at <= d.last or d.where == "path"
    # every target slower than 95 % of the asked speed is in one, and no other
    np.testing.assert_array_equal(covered, timing.tcp_speed < 0.95 * v)
    assert slowdowns[0].where == "start" and slowdowns[-1].where == "stop"
    inner = [d for d in slowdowns if d.where == "path"]
    assert inner and any("joint 1" in " ".join(d.limits) for d in inner)
    # the reported minimum is the grid's, which can be lower than at any target
    d = min(inner, key=lambda d: d.min_speed)
    lo, hi = timing.s[max(d.first - 1, 0)], timing.s[d.last + 1]
    inside = (timing.grid_s >= lo) & (timing.grid_s <= hi)
    assert d.min_speed == pytest.approx(
        min(float(np.min(timing.grid_sd[inside])), float(np.min(timing.tcp_speed[d.first : d.last + 1])))
    )
    assert "down to" in d.describe(v) and "mm/s" in d.describe(v)


@pytest.mark.parametrize("speed", [0.05, 0.3])
def test_a_grid_thinner_than_the_targets_times_as_the_grid_of_every_target(speed, monkeypatch):
    """5,000 targets 75 um apart: the grid keeps a target every half grid step and round the
    junctions, yet the path time is the earlier grid's (every target a grid point) within 0.1 %,
    and the rebuilt motion keeps the limits between its points."""
    from pathlib import Path as FilePath

    import cadpath.timing.plan as plan
    from cadpath.project import Project

    project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / "project.json")
    length = float(project.targets("seam").s[-1])
    for seg in project.doc.paths[0].segments:
        seg.step, seg.orientation = length / 5000, "slerp"
    targets, robot = project.targets("seam"), project.robot()
    report = check_reachability(robot, targets, collisions=False)
    thin = plan_timing(robot, targets, speed=speed, accel=1.0, report=report)
    monkeypatch.setattr(plan, "grid_keys", lambda s, segment, step: np.arange(len(s)))
    every = plan_timing(robot, targets, speed=speed, accel=1.0, report=report)
    assert len(thin.grid_s) < 0.5 * len(every.grid_s)
    assert thin.duration == pytest.approx(every.duration, rel=1e-3)
    v, a = _rebuilt_ratios(thin)
    assert v <= 1.0 + 2e-4 and a <= 1.0 + 2e-4
    np.testing.assert_allclose(thin.t, every.t, atol=2e-3 * every.duration)
