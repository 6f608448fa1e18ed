"""The export use case: a project's path as the files a controller runs, checked as executed.

Called alike by the ``cadpath export`` command and the studio's Export panel. It resolves the work
frame, calibrates it from taught points if given, checks reachability of the approach, the path
and the retract exactly as the program will move (in the calibrated frame), and writes the files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray
from cadpath.export.calibration import Calibration, calibrate
from cadpath.export.job import ExportError, ExportJob
from cadpath.export.motion import ArcSpan
from cadpath.path.circle import circle_from_points
from cadpath.path.frames import invert_pose
from cadpath.path.poses import approach_line
from cadpath.robot.controller import controller_base

#: Spacing of the checked poses along the approach and retract lines [m].
APPROACH_CHECK_STEP = 0.005


@dataclass(frozen=True)
class ExportOptions:
    """What the user chose; lengths in metres, speeds in m/s."""

    fmt: str
    path: str | None = None
    """The path's name; None: the project's first path."""
    frame: str | None = None
    """A work frame's name, "world", or None for the path's own frame."""
    speed: float = 0.05
    acceleration: float = 0.5
    blend: float = 0.002
    approach: float = 0.02
    """Approach and retract distance along the tool axis [m]; 0 for none."""
    arcs: str = "circular"
    """"circular": arc segments as circular moves; "linear": every target a linear move."""
    home_deg: tuple[float, ...] | None = None
    """Home joint position of the robot that runs the program [deg], visited first and last."""
    payload: float = 1.0
    """Tool mass [kg]."""
    units: str = "mm"
    rotation: str = "quaternion"
    taught_mm: Any = None
    """The frame's three points as taught on the robot (3, 3) [mm, controller base frame]."""
    force: bool = False
    """Export even when targets fail the check or the taught triangle does not match."""
    timed_speeds: bool = False
    """Write each move at the speed the robot holds there (:func:`cadpath.timing.plan_timing`
    under the joint limits at ``speed`` and ``acceleration``), never above ``speed``."""


@dataclass(frozen=True, eq=False)
class ExportResult:
    """The written files and what they were checked against."""

    files: tuple[tuple[str, str], ...]
    """``(file name, text)``; two for KRL (.src and .dat), written together."""
    job: ExportJob
    report: Any
    """:class:`~cadpath.reach.ReachReport` of the executed poses: approach line, path, retract line."""
    approach_count: int
    """How many of the report's first poses are on the approach line (the path's target 0 follows)."""
    calibration: Calibration | None
    path: str
    executed: FloatArray
    """``T_world_tool`` of the checked poses as the program moves them, shape (M, 4, 4) [m]."""

    def messages(self) -> list[str]:
        out = [] if self.calibration is None else [self.calibration.report()]
        if self.job.unreachable:
            out.append(
                f"forced: targets {', '.join(map(str, self.job.unreachable[:30]))} failed the reachability check"
            )
        return out


def _line(start: FloatArray, distance: float) -> FloatArray:
    """Poses from ``start`` back along its tool z by ``distance``, every APPROACH_CHECK_STEP."""
    return approach_line(start, distance, APPROACH_CHECK_STEP)


def _arcs(project: Any, name: str, segment: np.ndarray, T_frame_world: FloatArray) -> tuple[ArcSpan, ...]:
    spans = []
    for k, seg in enumerate(project.build_path(name).segments):  # library segments: targets' indices
        if seg.kind != "arc":
            continue
        idx = np.flatnonzero(segment == k)
        if idx.size == 0:
            continue
        start = int(idx[0]) - 1 if k > 0 else int(idx[0])
        circle = circle_from_points(*seg.points)
        centre = T_frame_world[:3, :3] @ circle.centre + T_frame_world[:3, 3]
        spans.append(ArcSpan(start, int(idx[-1]), centre, T_frame_world[:3, :3] @ circle.normal))
    return tuple(spans)


def _held_speeds(project: Any, world: Any, q: FloatArray, options: ExportOptions) -> FloatArray:
    """Per target, the speed [m/s] of the move into it that the robot holds under its joint
    limits: the faster of the timed speeds at the move's two ends (a move from or to rest takes
    the other end's; the controller ramps from rest itself), never above the asked speed."""
    from cadpath.timing import plan_timing

    timing = plan_timing(project.robot(), world, speed=options.speed, accel=options.acceleration, q=q)
    v = timing.tcp_speed
    held = np.full(len(world), float(options.speed))
    held[1:] = np.clip(np.maximum(v[:-1], v[1:]), 1e-3, options.speed)
    return held


def _merge(executed: Any, cad: Any) -> Any:
    """The executed report, with the CAD-frame collision verdicts added where it passed."""
    from dataclasses import replace

    clash = executed.ok & (cad.reason == "collision")
    return replace(
        executed,
        ok=executed.ok & ~clash,
        reason=np.where(clash, cad.reason, executed.reason),
        detail=np.where(clash, np.char.add(cad.detail, " (in the CAD frame)"), executed.detail),
        collision=np.where(clash, cad.collision, executed.collision),
    )


def _check_options(opt: ExportOptions) -> None:
    from cadpath.export.registry import formats

    if opt.fmt not in formats():
        raise ExportError(f"unknown export format {opt.fmt!r}; formats: {', '.join(formats())}")
    if opt.arcs not in ("circular", "linear"):
        raise ExportError(f"arcs must be 'circular' or 'linear', got {opt.arcs!r}")
    if opt.home_deg is not None and (len(opt.home_deg) != 6 or not np.all(np.isfinite(opt.home_deg))):
        raise ExportError(f"home must be 6 finite joint angles in degrees, got {opt.home_deg!r}")


def _checked_home(project: Any, options: ExportOptions, report: Any, checker: Any) -> list[str]:
    """Check the home joints (limits always; collisions there and along the joint moves to the
    approach and back, unless forced: then the program's header says so). Returns header notes."""
    from cadpath.errors import GeometryError
    from cadpath.reach import check_joint_position, swept_collision

    robot = project.robot()
    home = robot.from_controller(np.radians(np.asarray(options.home_deg, dtype=np.float64)))
    try:
        check_joint_position(robot, home, "home")
    except GeometryError as err:
        raise ExportError(str(err)) from None
    if checker is None:
        checker = project.checker()[1]
    notes = []
    problems = []
    if bool(checker.colliding(home[None])[0]):
        problems.append(f"home: the robot collides there ({checker.first_pair(home) or 'collision'})")
    for what, a, b in (("to the approach", home, report.q[0]), ("home", report.q[-1], home)):
        hit = swept_collision(checker, a, b)
        if hit is not None:
            problems.append(f"the joint move {what} collides {hit[0] * 100:.0f} % of the way ({hit[1]})")
    if problems and not options.force:
        raise ExportError("; ".join(problems) + "; choose another home, or force the export (the file then says so)")
    notes += [f"WARNING: {p}" for p in problems]
    return notes


def _a(noun: str) -> str:
    return ("an " if noun[0] in "AEIOUaeiou" else "a ") + noun


def file_stem(name: str, fmt: str) -> str:
    """The file name stem of an export: the program's name in its language (KRL: DEF name = file name)."""
    from cadpath.export.registry import get_format

    return get_format(fmt).stem(name)


def export_path(
    project: Any, options: ExportOptions, *, check: Callable[[FloatArray, bool], Any] | None = None
) -> ExportResult:
    """Export a project's path as ``options`` ask (see :class:`ExportOptions`).

    Args:
        project: a :class:`~cadpath.project.Project`.
        options: format, frame, motion, calibration.
        check: ``check(T_world_tool (M, 4, 4), with_cell) -> ReachReport``, with collisions
            against the cell when ``with_cell``; by default the project's robot and cell.

    Raises:
        ExportError: bad options, a taught triangle that does not match (unless ``force``), or
            targets, approach or retract that fail the check (unless ``force``; then the files
            list them).
    """
    _check_options(options)
    name = options.path or next((p.name for p in project.doc.paths if p.segments), None)
    if name is None:
        raise ExportError("the project has no paths to export")
    from cadpath.export.registry import get_format, programs_for
    from cadpath.robot.models import VENDORS, spec

    arm = spec(project.doc.robot.model)
    fmt = get_format(options.fmt)
    if fmt.vendor is not None and fmt.vendor != arm.vendor:
        raise ExportError(
            f"{_a(fmt.description)} runs on {VENDORS[fmt.vendor]} controllers, but this project's arm is the "
            f"{arm.label}, and every figure was checked on it: choose {_a(VENDORS[fmt.vendor])} arm (Robot tab, "
            f"robot.model) or export as {', '.join(programs_for(arm.vendor))} or a table"
        )
    frame_name = options.frame if options.frame is not None else project.path_doc(name).frame
    if frame_name == "world" and all(f.name != "world" for f in project.doc.frames):
        frame_name = None
    T_world_frame = project.frame_pose(frame_name)
    world = project.targets(name)
    poses = invert_pose(T_world_frame) @ world.poses  # T_frame_tool, eqs 2-3
    T_world_ctrl = controller_base(np.asarray(project.doc.robot.base, dtype=np.float64), arm)
    T_ctrl_frame = invert_pose(T_world_ctrl) @ T_world_frame
    cal = None
    notes: list[str] = []
    if options.taught_mm is not None:
        if frame_name is None:
            raise ExportError("taught points calibrate a work frame: choose a frame, or give the path one")
        cad = next(f.points for f in project.doc.frames if f.name == frame_name)
        cal = calibrate(cad, options.taught_mm, cad_frame_in_base=T_ctrl_frame)
        if cal.mirrored or (not cal.ok and not options.force):
            raise ExportError(cal.report() + ("" if cal.mirrored else "; force the export to write it anyway"))
        T_ctrl_frame = cal.frame
        notes.append(f"work frame calibrated from taught points: {cal.report()}")
    executed_path = T_world_ctrl @ T_ctrl_frame @ poses
    approach_poses = _line(executed_path[0], options.approach)[::-1]
    retract_poses = _line(executed_path[-1], options.approach)
    executed = np.concatenate([approach_poses, executed_path, retract_poses])
    checker = None
    if check is None:
        from cadpath.reach import check_reachability

        robot = project.robot()
        checker = project.checker()[1]

        def check(poses: FloatArray, with_cell: bool) -> Any:
            return check_reachability(robot, poses, cell=checker if with_cell else None)

    if cal is None:
        report = check(executed, True)
    else:
        # the cell is modelled where CAD puts it, the calibrated path where the real part is: check
        # reach, limits, singularities, jumps and self-collision as executed, the cell in CAD
        report = check(executed, False)
        in_cad = T_world_frame @ poses
        cad_report = check(
            np.concatenate([_line(in_cad[0], options.approach)[::-1], in_cad, _line(in_cad[-1], options.approach)]),
            True,
        )
        report = _merge(report, cad_report)
        notes.append("checked as executed in the calibrated frame; collisions with the cell checked in the CAD frame")
    n_app, n = len(approach_poses), len(poses)
    bad = [int(i) for i in np.flatnonzero(~report.ok[n_app : n_app + n])]
    bad_app = not bool(report.ok[:n_app].all())
    bad_ret = not bool(report.ok[n_app + n :].all())
    if (bad or bad_app or bad_ret) and not options.force:
        parts = []
        if bad:
            shown = ", ".join(str(i) for i in bad[:30]) + (f" and {len(bad) - 30} more" if len(bad) > 30 else "")
            parts.append(f"{len(bad)} targets fail the reachability check (targets {shown})")
        first = int(np.flatnonzero(~report.ok)[0])
        where = "the approach" if first < n_app else "the retract" if first >= n_app + n else f"target {first - n_app}"
        if bad_app:
            parts.append("the approach line fails it")
        if bad_ret:
            parts.append("the retract line fails it")
        calibrated = " in the calibrated frame" if cal is not None else ""
        raise ExportError(
            f"path {name!r}{calibrated}: {'; '.join(parts)}; first at {where}: {report.reason[first]}"
            + (f" ({report.detail[first]})" if report.detail[first] else "")
            + "; fix them, or force the export (the file then lists them)",
            index=bad[0] if bad else None,
        )
    if options.home_deg is not None:
        notes += _checked_home(project, options, report, checker)
        notes.append("home: " + ", ".join(f"{v:g}" for v in options.home_deg) + " deg (joints of the robot run on)")
    arcs = _arcs(project, name, world.segment, invert_pose(T_world_frame)) if options.arcs == "circular" else ()
    move_speeds = None
    if options.timed_speeds:
        move_speeds = _held_speeds(project, world, report.q[n_app : n_app + n], options)
        slow = int(np.sum(move_speeds < options.speed * (1 - 1e-9)))
        notes.append(f"timed speeds: {slow} of {n - 1} moves slower than {options.speed * 1e3:g} mm/s (joint limits)")
    job = ExportJob(
        name=name,
        poses=poses,
        frame_name=frame_name or "world",
        frame=T_ctrl_frame,
        tcp=np.asarray(project.doc.robot.tcp, dtype=np.float64),
        q_approach=report.q[0] if bool(report.ok[0]) else None,
        home=None if options.home_deg is None else project.robot().from_controller(np.radians(options.home_deg)),
        approach=options.approach,
        arcs=arcs,
        speed=options.speed,
        acceleration=options.acceleration,
        blend=options.blend,
        max_speed=arm.max_tcp_speed,
        payload=options.payload,
        s=world.s,
        segment=world.segment,
        move_speeds=move_speeds,
        unreachable=tuple(bad),
        notes=tuple(notes),
        arm=arm if fmt.vendor is not None else None,
        target_q=report.q[n_app : n_app + n],
        q_retract=report.q[-1] if bool(report.ok[-1]) else None,
    )
    text = fmt.write(job, **{key: getattr(options, key) for key in fmt.options})
    files = fmt.files(name, text)
    return ExportResult(files, job, report, n_app, cal, name, executed)
