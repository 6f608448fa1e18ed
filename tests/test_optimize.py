"""Free tool rotation: the Viterbi optimiser against an oracle written here on ur-analytic-ik."""

from __future__ import annotations

import numpy as np
import pytest
import ur_analytic_ik
from scipy.spatial.transform import Rotation

from cadpath.optimize import optimize_tool_rotation, rotate_about_tool_z
from cadpath.path.segments import LinearSegment
from cadpath.path.targets import Path
from cadpath.reach import check_reachability
from cadpath.robot import load_robot

DH_BASE = np.diag([-1.0, -1.0, 1.0, 1.0])  # the world is the controller's base: ur-analytic-ik's frame
UR5 = (0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823)


def angled_tool():
    tcp = np.eye(4)
    tcp[:3, :3] = Rotation.from_euler("y", 30, degrees=True).as_matrix()
    tcp[:3, 3] = [0.12, 0.0, 0.1]
    return tcp


def line(x, n_step=0.025):
    return Path([LinearSegment([[x, -0.25, 0.1], [x, 0.25, 0.1]], orientations=(0, 1, 0, 0), step=n_step)]).discretize()


def oracle_feasible(poses, tcp, grid_deg, max_angle_step_deg, jump=0.5):
    """Is there a sequence of (angle, IK solution) through every target? Raw IK of ur-analytic-ik,
    the report's singularity thresholds, no joint moving more than ``jump``."""
    _d1, a2, a3, _d4, d5, _d6 = UR5
    rad = np.radians(grid_deg)
    states = []
    for pose in poses:
        here = []
        for k, a in enumerate(rad):
            rz = np.eye(4)
            rz[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
            flange = pose @ rz @ np.linalg.inv(tcp)
            for q in ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(flange)):
                q = np.asarray(q)
                s234 = np.sin(q[1] + q[2] + q[3])
                shoulder = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2]) + d5 * s234
                if abs(np.sin(q[4])) >= 0.05 and abs(np.sin(q[2])) >= 0.05 and abs(shoulder) >= 0.02:
                    here.append((k, q))
        states.append(here)
    reach = list(range(len(states[0])))
    for i in range(1, len(states)):
        prev = [states[i - 1][j] for j in reach]
        reach = [
            j
            for j, (k, q) in enumerate(states[i])
            if any(
                abs(k - kp) * (grid_deg[1] - grid_deg[0]) <= max_angle_step_deg + 1e-9
                and np.max(np.abs((q - qp + np.pi) % (2 * np.pi) - np.pi)) <= jump
                for kp, qp in prev
            )
        ]
        if not reach:
            return False
    return True


@pytest.mark.parametrize("x", [0.8, 0.85, 0.9, 0.95])
def test_the_optimiser_agrees_with_the_oracle_and_keeps_positions_and_axes(x):
    tcp = angled_tool()
    robot = load_robot("ur5", base=DH_BASE, tcp=tcp)
    t = line(x, 0.05)
    res = optimize_tool_rotation(robot, t, collisions=False, range_deg=180, step_deg=20)
    feasible = oracle_feasible(t.poses, tcp, res.grid_deg, 40.0)
    assert res.feasible is feasible
    np.testing.assert_allclose(res.targets.positions, t.positions, atol=1e-12)
    np.testing.assert_allclose(res.targets.poses[:, :3, 2], t.poses[:, :3, 2], atol=1e-12)
    if feasible:
        assert res.report.fraction == 1.0 and res.report.joint_step[1:].max() <= 0.5
    else:
        assert res.blocking and all(f"target {b}" in res.why[b] for b in res.blocking)


def test_a_path_out_of_reach_as_authored_becomes_reachable():
    robot = load_robot("ur5", base=DH_BASE, tcp=angled_tool())
    t = line(0.85)
    assert check_reachability(robot, t, collisions=False).fraction < 0.9
    res = optimize_tool_rotation(robot, t, collisions=False, step_deg=10)
    assert res.feasible and res.report.fraction == 1.0
    np.testing.assert_allclose(res.targets.poses, rotate_about_tool_z(t.poses, np.radians(res.angles_deg)), atol=1e-12)


def test_pinned_angles_are_kept_and_an_impossible_pin_blocks():
    robot = load_robot("ur5", base=DH_BASE, tcp=angled_tool())
    t = line(0.85)
    free = optimize_tool_rotation(robot, t, collisions=False, step_deg=10)
    pin_at = int(free.angles_deg[5]) + 10
    res = optimize_tool_rotation(robot, t, collisions=False, step_deg=10, pinned={5: pin_at})
    assert res.feasible and res.angles_deg[5] == pytest.approx(pin_at)
    last = len(t) - 1
    dead = free.grid_deg[~free.state_ok[last]]  # angles at which the last target has no allowed state
    assert dead.size
    blocked = optimize_tool_rotation(robot, t, collisions=False, step_deg=10, pinned={last: float(dead[0])})
    assert not blocked.feasible and blocked.blocking == (last,)
    assert f"target {last}" in blocked.why[last] and "pinned" in blocked.why[last]
    assert np.isfinite(blocked.angles_deg).all()  # the best partial solution is kept
    out = line(1.5)
    none = optimize_tool_rotation(robot, out, collisions=False, step_deg=30)
    assert not none.feasible and none.blocking == (0,) and "no rotation about the tool axis reaches it" in none.why[0]


def test_cli_optimize_writes_a_project_with_the_rotation(tmp_path, capsys):
    import json
    import shutil
    from pathlib import Path as FilePath

    from cadpath.studio.cli import main

    from cadpath.project import Project

    folder = tmp_path / "demo"
    shutil.copytree(FilePath(__file__).resolve().parents[1] / "assets" / "demo", folder)
    data = json.loads((folder / "project.json").read_text())
    data["robot"]["base"][0][3] = -0.3  # the far end of the seam is out of reach
    (folder / "project.json").write_text(json.dumps(data))
    code = main(["optimize", str(folder / "project.json"), "--rotation", "180:15"])
    out = capsys.readouterr().out
    assert code == 1 and "as authored" in out and "blocked: target" in out  # some targets no rotation reaches
    optimised = Project.open(folder / "project.optimized.json")
    keys = optimised.doc.paths[0].tool_rotation
    assert keys and all(len(k) == 2 for k in keys)
    t0 = Project.open(folder / "project.json").targets("seam")
    t1 = optimised.targets("seam")
    np.testing.assert_allclose(t1.positions, t0.positions, atol=1e-12)
    np.testing.assert_allclose(t1.poses[:, :3, 2], t0.poses[:, :3, 2], atol=1e-12)
    assert main(["optimize", str(folder / "project.json"), "--rotation", "fast"]) == 2


def test_base_placement_reaches_a_path_out_of_reach_from_the_origin():
    from cadpath.optimize import optimize_base

    robot = load_robot("ur5")
    t = Path([LinearSegment([[1.3, -0.1, 0.05], [1.3, 0.1, 0.05]], orientations=(0, 1, 0, 0), step=0.02)]).discretize()
    assert check_reachability(robot, t, collisions=False).fraction == 0.0
    res = optimize_base(robot, t, x=(0.5, 1.0), y=(-0.4, 0.4), collisions=False)
    assert res.report.fraction == 1.0
    assert 0.5 <= res.x <= 1.0 and -0.4 <= res.y <= 0.4 and -180 <= res.yaw_deg <= 180
    np.testing.assert_allclose(res.base[:3, 2], [0, 0, 1], atol=1e-12)  # z up
    placed = load_robot("ur5", base=res.base)
    assert check_reachability(placed, t, collisions=False).ok.all()


@pytest.mark.slow
def test_cli_optimize_places_the_base(tmp_path, capsys):
    import json
    import shutil
    from pathlib import Path as FilePath

    from cadpath.studio.cli import main

    from cadpath.project import Project

    folder = tmp_path / "demo"
    shutil.copytree(FilePath(__file__).resolve().parents[1] / "assets" / "demo", folder)
    data = json.loads((folder / "project.json").read_text())
    data["robot"]["base"][0][3] = -0.35  # half of the seam is out of reach
    (folder / "project.json").write_text(json.dumps(data))
    args = ["optimize", str(folder / "project.json"), "--rotation", "180:30", "--base", "-0.4:0.1,-0.3:0.3,-180:180"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "reachable 50.0 % as authored, 100.0 % optimised" in out
    base = np.asarray(Project.open(folder / "project.optimized.json").doc.robot.base)
    assert -0.4 <= base[0, 3] <= 0.1 and -0.3 <= base[1, 3] <= 0.3


def _brute_force_viterbi(poses, tcp, grid_deg, max_angle_step_deg, jump=0.5):
    """The optimum of the documented cost by a plain dynamic programme over ur-analytic-ik's own
    solutions: (optimal cost, [(angle index, q) per target])."""
    from cadpath.optimize.rotation import RotationWeights

    w = RotationWeights()
    _d1, a2, a3, _d4, d5, _d6 = UR5
    rad = np.radians(grid_deg)
    layers = []
    for pose in poses:
        here = []
        for k, a in enumerate(rad):
            rz = np.eye(4)
            rz[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
            flange = pose @ rz @ np.linalg.inv(tcp)
            for q in ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(flange)):
                q = np.asarray(q)
                s234 = np.sin(q[1] + q[2] + q[3])
                shoulder = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2]) + d5 * s234
                measure = min(abs(np.sin(q[4])) / 0.05, abs(np.sin(q[2])) / 0.05, abs(shoulder) / 0.02)
                if measure >= 1.0:
                    here.append((k, q, w.singular / measure + w.authored * abs(a)))
        layers.append(here)
    step = grid_deg[1] - grid_deg[0]
    cost = [c for _, _, c in layers[0]]
    back = []
    for i in range(1, len(layers)):
        new, arg = [], []
        for k, q, c in layers[i]:
            best, at = np.inf, -1
            for j, (kp, qp, _) in enumerate(layers[i - 1]):
                dk = abs(k - kp) * step
                d = np.abs((q - qp + np.pi) % (2 * np.pi) - np.pi)
                if dk > max_angle_step_deg + 1e-9 or d.max() > jump:
                    continue
                total = cost[j] + w.joint * d.sum() + w.angle * np.radians(dk)
                if total < best:
                    best, at = total, j
            new.append(best + c)
            arg.append(at)
        cost, back = new, [*back, arg]
    end = int(np.argmin(cost))
    chosen = [end]
    for arg in reversed(back):
        chosen.append(arg[chosen[-1]])
    chosen.reverse()
    return float(cost[end]), [(layers[i][j][0], layers[i][j][1]) for i, j in enumerate(chosen)]


@pytest.mark.parametrize("x", [0.3, 0.5, 0.85])
def test_the_rotation_search_returns_the_joint_path_of_its_optimum(x):
    """The search's cost equals a brute-force Viterbi's, and the joint path it reports (and the
    export writes) is that optimum's: the same joint motion, not a re-derived one."""
    tcp = angled_tool()
    robot = load_robot("ur5", base=DH_BASE, tcp=tcp)
    t = line(x, 0.05)
    res = optimize_tool_rotation(robot, t, collisions=False, range_deg=180, step_deg=20)
    assert res.feasible
    cost, states = _brute_force_viterbi(t.poses, tcp, res.grid_deg, 40.0)
    assert res.cost == pytest.approx(cost, rel=1e-9)
    oracle_q = np.array([q for _, q in states])
    oracle_motion = np.abs((np.diff(oracle_q, axis=0) + np.pi) % (2 * np.pi) - np.pi).sum()
    motion = np.abs(np.diff(res.report.q, axis=0)).sum()
    assert motion == pytest.approx(oracle_motion, rel=1e-6)
    # the returned joint path and angles, scored under the documented cost, are an optimum (ties
    # between mirrored rotations may pick another optimum than the oracle's)
    from cadpath.optimize.rotation import RotationWeights

    w = RotationWeights()
    q, a = res.report.q, np.radians(res.angles_deg)
    _d1, a2, a3, _d4, d5, _d6 = UR5
    shoulder = a2 * np.cos(q[:, 1]) + a3 * np.cos(q[:, 1] + q[:, 2]) + d5 * np.sin(q[:, 1] + q[:, 2] + q[:, 3])
    measure = np.minimum.reduce(
        [np.abs(np.sin(q[:, 4])) / 0.05, np.abs(np.sin(q[:, 2])) / 0.05, np.abs(shoulder) / 0.02]
    )
    scored = (
        np.sum(w.singular / measure + w.authored * np.abs(a))
        + w.joint * np.abs(np.diff(q, axis=0)).sum()
        + w.angle * np.abs(np.diff(a)).sum()
    )
    assert scored == pytest.approx(cost, rel=1e-9)
    assert res.report.fraction == 1.0


def test_the_base_search_counts_without_explaining_and_the_verdicts_stay():
    from dataclasses import replace
    from pathlib import Path as FilePath

    from cadpath.project import Project
    from cadpath.reach import check_reachability

    project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / "project.json")
    far = np.array(project.robot().base)
    far[0, 3] += 0.6  # half the seam out of reach
    robot = replace(project.robot(), base=far)
    targets = project.targets("seam")
    told = check_reachability(robot, targets, collisions=False)
    counted = check_reachability(robot, targets, collisions=False, explain=False)
    assert 0 < int(told.ok.sum()) < len(targets)
    np.testing.assert_array_equal(told.ok, counted.ok)
    assert list(told.reason) == list(counted.reason)
    unreachable = told.reason == "unreachable"
    assert unreachable.any() and all(told.detail[unreachable]) and not any(counted.detail[unreachable])
