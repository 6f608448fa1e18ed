"""The cycle time of a program as the controller runs it (cadpath.programs.cycle): blended runs
timed along the executed motion, exact stops where the program has them, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from cadpath.programs.cycle import program_time
from cadpath.programs.moves import Program, ProgramMove

from .test_programs import ROOT


@pytest.fixture(scope="module")
def project():
    from cadpath.project import Project

    return Project.open(ROOT / "assets" / "demo" / "project.json")


def _start(project) -> np.ndarray:
    """A reachable tool pose in the controller's frame: the seam's first target, raised 50 mm."""
    from cadpath.robot.controller import controller_base

    ctrl = controller_base(np.asarray(project.doc.robot.base, dtype=np.float64), project.doc.robot.model)
    pose = np.linalg.inv(ctrl) @ project.targets("seam").poses[0]
    pose[2, 3] += 0.05
    return pose


def _at(pose: np.ndarray, dx: float = 0.0, dy: float = 0.0) -> np.ndarray:
    out = pose.copy()
    out[:3, 3] += [dx, dy, 0.0]
    return out


def _program(start, *moves):
    return Program("urscript", "t", (ProgramMove("joint", 1, pose=start), *moves))


V, A = 0.05, 0.5  # the process's speed [m/s] and acceleration [m/s^2]: the arm's joints are far from their limits


def test_one_straight_move_from_rest_to_rest_takes_its_trapezoid(project):
    p0 = _start(project)
    prog = _program(p0, ProgramMove("linear", 2, pose=_at(p0, 0.1), speed=V))
    got = program_time(project, prog, accel=A)
    assert got.total == pytest.approx(0.1 / V + V / A, rel=2e-3)  # 2.1 s
    assert got.stops == 1


@pytest.mark.parametrize("blend", [0.0, 0.01])
def test_a_blend_between_two_collinear_moves_removes_the_stop(project, blend):
    p0 = _start(project)
    prog = _program(
        p0,
        ProgramMove("linear", 2, pose=_at(p0, 0.05), speed=V, blend=blend),
        ProgramMove("linear", 3, pose=_at(p0, 0.1), speed=V),
    )
    got = program_time(project, prog, accel=A)
    if blend > 0:  # one run of 100 mm
        assert got.total == pytest.approx(0.1 / V + V / A, rel=2e-3) and got.stops == 1
    else:  # two runs of 50 mm, each from rest to rest
        assert got.total == pytest.approx(2 * (0.05 / V + V / A), rel=2e-3) and got.stops == 2


def test_a_blended_corner_is_faster_than_a_stop_and_slower_than_no_corner(project):
    p0 = _start(project)

    def corner(blend):
        return program_time(
            project,
            _program(
                p0,
                ProgramMove("linear", 2, pose=_at(p0, 0.05), speed=V, blend=blend),
                ProgramMove("linear", 3, pose=_at(p0, 0.05, 0.05), speed=V),
            ),
            accel=A,
        ).total

    stop, cut = corner(0.0), corner(0.01)
    assert stop == pytest.approx(2 * (0.05 / V + V / A), rel=2e-3)
    # the blended way is shorter by (2 - pi/4 ... ) at most 2 r, and the corner slows it
    assert 0.1 / V + V / A - 2 * 0.01 / V < cut < stop


def test_the_demo_as_the_controller_runs_it(project):
    from cadpath.export import ExportOptions, export_path
    from cadpath.programs import read_text
    from cadpath.timing import cycle_time

    home = (0, -90, 90, -90, -90, 0)
    times = {}
    for blend in (0.002, 0.0):
        result = export_path(project, ExportOptions("urscript", blend=blend, home_deg=home))
        times[blend] = program_time(project, read_text(result.files[0][1], "urscript"), accel=0.5)
    blended, stopping = times[0.002], times[0.0]
    assert blended.stops == 3  # at the first target, at the last, at the retract's end
    assert stopping.stops > 70  # every target an exact stop
    assert stopping.total > blended.total + 70 * 0.9 * (V / A)  # each stop costs about v/a
    # the blended path alone: within 1 % of the planned path timing through the targets
    planned = cycle_time(project.robot(), project.targets("seam"), speed=V, accel=0.5).path.duration
    run = max(t for what, t in blended.parts if "moves" in what)
    assert run == pytest.approx(planned, rel=0.01)
    assert run <= planned * 1.001  # the corners cut make the way shorter, not longer


def test_a_program_that_leaves_the_reach_is_refused_with_its_lines(project):
    from cadpath.timing.plan import TimingError

    p0 = _start(project)
    prog = _program(p0, ProgramMove("linear", 7, pose=_at(p0, 3.0), speed=V))
    with pytest.raises(TimingError, match="line"):
        program_time(project, prog)
    with pytest.raises(TimingError, match="no moves"):
        program_time(project, Program("urscript", "t", ()))
