"""The ``cadpath`` command line.

Exit codes: 0 success, 1 the result has failures, 2 bad input (the error on stderr).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

from cadpath.budget import MAX_CHECK_TARGETS, MAX_SEARCH_STATES, MAX_TIMING_TARGETS
from cadpath.errors import CadpathError
from cadpath.options import CONTROLLERS, ROTATIONS, RULE_BASES, SPACINGS, TABLE_UNITS
from cadpath.robot.models import ROBOTS as ROBOT_MODELS


def _cmd_demo(args: argparse.Namespace) -> int:
    from cadpath.demo import demo_path
    from cadpath.summary import format_summary

    path = demo_path(step=args.step_mm / 1e3, spacing=args.spacing)
    targets = path.discretize()
    print(format_summary(path, targets))
    return 0


def _progress(message: str) -> None:
    print(f"cadpath: {message}", file=sys.stderr, flush=True)


def _open(project_path: str) -> Any:
    from cadpath.project import Project

    _progress(f"opening {project_path}")
    return Project.open(project_path)


def _paths_with_segments(project: Any, *, quiet: bool = False) -> list[str]:
    """The project's paths that have segments; each empty one is named on stderr and skipped (a
    path the studio created and nothing was built in yet). The studio applies the same rule."""
    names = []
    for p in project.doc.paths:
        if p.segments:
            names.append(p.name)
        elif not quiet:
            _progress(f"path {p.name!r} has no segments yet: skipped")
    return names


def _refuse_large(project: Any, name: str, what: str, limit: int, per_target: float = 1.0) -> None:
    """Refuse a command on a path whose estimated targets (times ``per_target``) pass ``limit``,
    before the path is discretized (:mod:`cadpath.budget`)."""
    from cadpath.budget import refuse_over
    from cadpath.project.estimate import path_targets

    refuse_over(what, path_targets(project.path_doc(name)) * per_target, limit, "use a larger step")


def _cmd_discretize(args: argparse.Namespace) -> int:
    from cadpath.export.tables import targets_csv
    from cadpath.summary import format_summary

    project = _open(args.project)
    names = [args.path] if args.path else _paths_with_segments(project)
    chunks: list[str] = []
    for name in names:
        path = project.build_path(name)
        world = project.targets(name)
        framed, _ = project.targets_in_frame(name)
        frame = project.path_doc(name).frame or "world"
        print(format_summary(path, world, project.cell() if project.doc.cell else None))
        print(f"targets expressed in frame {frame!r}\n")
        chunks.append(targets_csv(framed, frame_name=frame, path_name=name, header=not chunks))
    if args.output:
        from cadpath.project import write_atomic

        write_atomic(args.output, "".join(chunks))
        _progress(f"wrote {args.output}")
    return 0


def _cmd_reach(args: argparse.Namespace) -> int:
    from cadpath.reach import check_reachability

    project = _open(args.project)
    robot = project.robot()
    _progress(f"loading the cell ({len(project.doc.cell)} parts) and the {robot.name.upper()} collision model")
    checker = project.checker()[1] if not args.no_collisions else None
    names = [args.path] if args.path else _paths_with_segments(project)
    for name in names:
        _refuse_large(project, name, f"targets of path {name!r} to check", MAX_CHECK_TARGETS)
    failed = False
    for name in names:
        targets = project.targets(name)
        _progress(f"checking path {name!r}: {len(targets)} targets")
        report = check_reachability(robot, targets, cell=checker, collisions=checker is not None)
        print(f"path {name!r} on the {robot.name.upper()}")
        print(report.summary(max_rows=args.max_rows))
        print()
        failed |= not bool(report.ok.all())
    return 1 if failed else 0


def _cmd_time(args: argparse.Namespace) -> int:
    import numpy as np

    from cadpath.export.calibration import parse_joints
    from cadpath.reach import check_reachability
    from cadpath.timing import JointMoves, cycle_time, trapezoid_estimate

    project = _open(args.project)
    robot = project.robot()
    if args.program:  # a program file, as its controller runs it
        from cadpath.programs import read_program
        from cadpath.programs.cycle import MODEL, program_time

        program = read_program(args.program)
        moves = JointMoves(program.language, args.joint_speed, robot.spec.max_tcp_speed)
        timed = program_time(project, program, accel=args.accel_mm_s2 / 1e3, joint_moves=moves)
        print(f"{args.program} ({program.language}, {len(program.moves)} moves) on the {robot.name.upper()}: {MODEL}")
        print(timed.summary())
        return 0
    joint_moves = JointMoves(args.format, args.joint_speed, robot.spec.max_tcp_speed)  # as the program writes them
    name = args.path or next(iter(_paths_with_segments(project, quiet=True)), None)
    if name is None:
        print("this project has no paths")
        return 0
    _refuse_large(project, name, "targets to time", MAX_TIMING_TARGETS)
    targets = project.targets(name)
    speed, accel = args.speed_mm_s / 1e3, args.accel_mm_s2 / 1e3
    checker = project.checker()[1] if project.doc.cell else None
    report = check_reachability(robot, targets, cell=checker)
    home = None if args.home_deg is None else robot.from_controller(np.radians(parse_joints(args.home_deg)))
    cycle = cycle_time(
        robot,
        targets,
        speed=speed,
        accel=accel,
        approach=args.approach_mm / 1e3,
        report=report,
        home=home,
        force=args.force,
        joint_moves=joint_moves,
    )
    length = float(targets.s[-1])
    print(
        f"path {name!r} on the {robot.name.upper()}: {len(targets)} targets over {length * 1e3:.1f} mm at "
        f"{args.speed_mm_s:g} mm/s, {args.accel_mm_s2:g} mm/s^2"
    )
    print(cycle.summary())
    estimate = trapezoid_estimate(length, speed, accel)
    print(
        f"the path by a trapezoid estimate: {estimate:.3f} s (the timed path takes {cycle.path.duration / estimate:.2f}x)"
    )
    slowdowns = cycle.path.slowdowns()
    if not [d for d in slowdowns if d.where == "path"]:
        print(f"the robot holds {args.speed_mm_s:g} mm/s wherever it is not starting or stopping")
    for d in slowdowns:
        print(f"  {d.describe(speed)}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from cadpath.export import ExportOptions, export_path
    from cadpath.export.calibration import parse_joints, parse_taught
    from cadpath.project import write_files

    project = _open(args.project)
    options = ExportOptions(
        fmt=args.format,
        path=args.path,
        frame=args.frame,
        speed=args.speed_mm_s / 1000.0,
        blend=args.blend_mm / 1000.0,
        approach=args.approach_mm / 1000.0,
        arcs=args.arcs,
        home_deg=None if args.home_deg is None else parse_joints(args.home_deg),
        payload=args.payload_kg,
        units=args.units,
        rotation=args.rotation,
        taught_mm=None if args.taught is None else parse_taught(args.taught),
        force=args.force,
        timed_speeds=args.timed_speeds,
    )
    name = args.path or next(iter(_paths_with_segments(project, quiet=True)), None)
    if name is not None:
        limit = MAX_TIMING_TARGETS if args.timed_speeds else MAX_CHECK_TARGETS
        _refuse_large(project, name, "targets to export", limit)
    _progress(f"checking the path with approach and retract on the {project.doc.robot.model.upper()}")
    result = export_path(project, options)
    for line in result.messages():
        _progress(line)
    out = args.output or result.files[0][0]
    folder = os.path.dirname(out)
    stem = os.path.basename(out)
    names = [result.files[0][0]] if args.output is None else [stem]
    if args.format == "krl":
        base = stem[:-4] if stem.endswith(".src") else stem
        names = [f"{base}.src", f"{base}.dat"]
    paths = [os.path.join(folder, n) for n in names]
    write_files(list(zip(paths, [text for _, text in result.files], strict=True)), force=args.force)
    _progress("wrote " + " and ".join(paths))
    job = result.job
    print(f"path {result.path!r}: {len(job.poses)} targets in frame {job.frame_name!r} as {args.format}")
    if job.unreachable:
        print(f"forced: targets {', '.join(map(str, job.unreachable[:30]))} failed the reachability check")
    return 0


def _cmd_optimize(args: argparse.Namespace) -> int:
    from pathlib import Path as FilePath

    from cadpath.optimize import optimize_tool_rotation, rotation_keys
    from cadpath.project import Project, save_project
    from cadpath.reach import check_reachability

    project = _open(args.project)
    name = args.path or next(iter(_paths_with_segments(project, quiet=True)), None)
    if name is None:
        raise CadpathError("the project has no paths to optimize")
    try:
        range_deg, step_deg = (float(v) for v in args.rotation.split(":"))
    except ValueError:
        raise CadpathError(f"--rotation must be RANGE:STEP in degrees, e.g. 180:5, got {args.rotation!r}") from None
    if not (0.0 <= range_deg <= 180.0 and 0.5 <= step_deg <= 90.0):
        raise CadpathError(
            f"--rotation must be RANGE:STEP with a range of 0 to 180 deg and a step of 0.5 to 90 deg, got {args.rotation!r}"
        )
    project.path_doc(name)  # a path of this project (named in the error otherwise)
    angles = int(2 * range_deg // step_deg) + 1
    _refuse_large(project, name, "states of the rotation search (targets x angles x 8)", MAX_SEARCH_STATES, 8 * angles)
    robot = project.robot()
    checker = project.checker()[1]
    doc = project.doc.model_copy(deep=True)
    path_doc = next(p for p in doc.paths if p.name == name)
    path_doc.tool_rotation = None  # optimise from the authored orientation
    base = project.derive(doc)
    targets = base.targets(name)
    before = check_reachability(robot, targets, cell=checker)
    if args.base:
        from cadpath.optimize import optimize_base

        try:
            (x0, x1), (y0, y1), (w0, w1) = ([float(v) for v in part.split(":")] for part in args.base.split(","))
        except ValueError:
            raise CadpathError(f"--base must be x0:x1,y0:y1,yaw0:yaw1 (m, m, deg), got {args.base!r}") from None
        _progress("searching the base placement")
        placed = optimize_base(robot, targets, x=(x0, x1), y=(y0, y1), yaw_deg=(w0, w1), cell=checker)
        print(
            f"base: x {placed.x:.4f} m, y {placed.y:.4f} m, yaw {placed.yaw_deg:.2f} deg: "
            f"reachable {placed.report.fraction * 100:.1f} %"
        )
        doc.robot.base = placed.base.tolist()
        robot = project.derive(doc).robot()
        checker = project.checker()[1]
    _progress(f"searching {2 * range_deg / step_deg + 1:.0f} rotations x 8 branches at {len(targets)} targets")
    result = optimize_tool_rotation(robot, targets, range_deg=range_deg, step_deg=step_deg, cell=checker)
    print(
        f"path {name!r}: reachable {before.fraction * 100:.1f} % as authored, {result.report.fraction * 100:.1f} % optimised"
    )
    if not result.feasible:
        for why in result.why.values():
            print(f"blocked: {why}")
    path_doc.tool_rotation = rotation_keys(targets.s, result.angles_deg)
    out = FilePath(args.output) if args.output else FilePath(args.project).with_suffix(".optimized.json")
    if out.resolve().parent != FilePath(args.project).resolve().parent:
        raise CadpathError(
            f"write {out} beside the project ({FilePath(args.project).resolve().parent}): its mesh paths are relative"
        )
    check = Project(doc, project.folder)
    check.targets(name)
    save_project(doc, out)
    _progress(f"wrote {out} ({len(path_doc.tool_rotation)} rotation keys)")
    return 0 if bool(result.report.ok.all()) else 1


def _cmd_simulate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from cadpath.control.contact import ContactSettings, Gains, metrics_table, simulate, tune
    from cadpath.project import write_atomic

    project = _open(args.project)
    name = args.path or next(iter(_paths_with_segments(project, quiet=True)), None)
    if name is None:
        raise CadpathError("the project has no paths to simulate")
    _refuse_large(project, name, "targets to simulate along", MAX_TIMING_TARGETS)
    targets = project.targets(name)
    settings = ContactSettings(
        force_setpoint=args.force,
        tolerance=args.tolerance,
        stiffness=args.stiffness_n_mm * 1000.0,
        roughness=args.roughness_mm / 1000.0,
        noise=args.noise,
        speed=args.speed_mm_s / 1000.0,
        seed=args.seed,
    )
    gains = Gains()
    if args.tune:
        _progress(f"tuning the {args.controller} scaling factors on seeded surfaces")
        result = tune(
            float(targets.s[-1]),
            settings,
            gains,
            controller=args.controller if args.controller != "none" else "fuzzy-pi",
            max_evaluations=args.max_evals,
            progress=lambda k, most, best: _progress(f"tuning: evaluation {k} of at most {most}, best cost {best:.4f}"),
        )
        gains = result.gains
        print(
            f"tuned: k_p {gains.k_p:.4g}, k_i {gains.k_i:.4g}, k_x {gains.k_x:.4g} (cost {result.start_cost:.3f} -> {result.cost:.3f})"
        )
    if args.rules:
        gains = replace(gains, rules=args.rules)
    runs = {}
    for ctrl in CONTROLLERS:
        _progress(f"simulating {ctrl!r} over {targets.s[-1] * 1e3:.0f} mm")
        runs[ctrl] = simulate(float(targets.s[-1]), ctrl, settings, gains, target_s=targets.s)
    print(
        f"path {name!r}: {len(targets)} targets, {targets.s[-1] * 1e3:.1f} mm at {args.speed_mm_s:g} mm/s, set-point {args.force:g} N"
    )
    print(metrics_table(runs))
    if args.output:
        write_atomic(args.output, runs[args.controller].to_csv())
        _progress(f"wrote the {args.controller!r} run to {args.output}")
    return 0


def _cmd_edges(args: argparse.Namespace) -> int:
    from cadpath.cad import classify_edge

    project = _open(args.project)
    parts = [args.part] if args.part else project.step_parts()
    if not parts:
        print("this project's cell has no STEP parts")
        return 0
    for name in parts:
        brep = project.brep(name)
        print(f"{name}: {len(brep.edges)} edges, {len(brep.faces)} faces, {brep.solids} solid(s)")
        print(f"{'edge':>5}  {'kind':<8} {'length mm':>10} {'radius mm':>10}  {'faces':<10} class")
        for e in brep.edges:
            radius = f"{e.radius * 1e3:10.4f}" if e.radius is not None else f"{'':>10}"
            faces = ",".join(map(str, e.faces))
            print(
                f"{e.index:>5}  {e.kind:<8} {e.length * 1e3:10.4f} {radius}  {faces:<10} {classify_edge(brep, e.index)}"
            )
        print(f"{'face':>5}  {'kind':<10} {'area mm2':>12}  edges")
        for f in brep.faces:
            print(f"{f.index:>5}  {f.kind:<10} {f.area * 1e6:12.3f}  {','.join(map(str, f.edges))}")
    return 0


def _cmd_program(args: argparse.Namespace) -> int:
    from pathlib import Path as FilePath

    import numpy as np

    from cadpath.export.calibration import parse_joints
    from cadpath.export.registry import programs_for
    from cadpath.job import plan_job, write_program
    from cadpath.project import write_files
    from cadpath.robot.models import spec
    from cadpath.timing import JointMoves

    project = _open(args.project)
    robot = project.robot()
    arm = spec(project.doc.robot.model)
    fmt = args.format or programs_for(arm.vendor)[0]
    home = None if args.home_deg is None else robot.from_controller(np.radians(parse_joints(args.home_deg)))
    moves = JointMoves(fmt, max_tcp_speed=robot.spec.max_tcp_speed)  # as the program writes its joint moves
    speed, accel = args.speed_mm_s / 1e3, args.accel_mm_s2 / 1e3
    plan = plan_job(project, home=home, order=args.order, speed=speed, accel=accel, joint_moves=moves)
    print(plan.summary())
    if plan.blocked:
        return 1
    files = write_program(plan, fmt, args.name, speed=speed, accel=accel, blend=args.blend_mm / 1e3)
    first = FilePath(args.output) if args.output else FilePath(files[0][0])
    paths = [first] + [first.with_suffix(FilePath(name).suffix) for name, _ in files[1:]]
    write_files(list(zip(paths, [text for _, text in files], strict=True)), force=args.force)
    print(f"wrote {' and '.join(map(str, paths))}")
    return 0


def _cmd_batch(args: argparse.Namespace) -> int:
    from pathlib import Path as FilePath

    from cadpath.batch import read_study, run_study

    study = read_study(args.study)
    out = FilePath(args.out) if args.out else FilePath(args.study).resolve().parent / "out"
    tty = sys.stderr.isatty()

    def progress(line: str) -> None:
        print(("\r" if tty else "") + line, end="" if tty else "\n", file=sys.stderr, flush=True)

    result = run_study(study, out, scheduler=args.scheduler, workers=args.workers, progress=progress)
    if tty:
        print(file=sys.stderr)
    print(
        f"{study.name}: {len(result.results)} items ({len(result.computed)} computed, "
        f"{len(result.results) - len(result.computed)} from the cache, {len(result.failed)} failed) in {result.wall:.1f} s"
    )
    for r in result.results:
        if r["status"] != "ok":
            print(f"  {r['name']}: {r['error']}")
    print(f"report: {result.out / 'report.html'} (and report.json, report.csv); programs in {result.out / 'items'}")
    return 1 if result.failed else 0


def _cmd_import(args: argparse.Namespace) -> int:
    from pathlib import Path as FilePath

    from cadpath.programs import read_program
    from cadpath.programs.importer import import_program
    from cadpath.project import Project, ProjectDoc
    from cadpath.project.schema import RobotDoc

    program = read_program(args.program)
    if args.into:
        project = _open(args.into)
    else:
        if not args.output:
            raise CadpathError("give --into PROJECT (the path is added to it) or -o OUT.json (a new project)")
        project = Project(ProjectDoc(robot=RobotDoc(model=args.robot or "ur5")), FilePath(args.output).resolve().parent)
    if args.robot:
        doc = project.doc.model_copy(deep=True)
        doc.robot.model = args.robot
        project = project.derive(doc)
    doc, notes = import_program(project, program, args.name)
    out = FilePath(args.output) if args.output else FilePath(args.into)
    Project(doc, project.folder, out).save(out)
    path = doc.paths[-1]
    print(
        f"{args.program}: {len(program.moves)} moves ({program.language}) -> path {path.name!r} of {len(path.segments)} segments in {out}"
    )
    for note in notes:
        print(f"  not carried over: {note}", file=sys.stderr)
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from cadpath.export.registry import programs_for
    from cadpath.robot.models import VENDORS, by_vendor

    for vendor, arms in by_vendor().items():
        programs = ", ".join(programs_for(vendor))
        print(f"{VENDORS[vendor]} (programs: {programs}; tables: csv, json)")
        print(f"  {'model':<12} {'arm':<26} {'reach m':>8} {'payload kg':>11} {'structure':<10} source")
        for s in arms:
            print(f"  {s.name:<12} {s.label:<26} {s.reach:8.3f} {s.payload:11.1f} {s.structure.upper():<10} {s.source}")
    return 0


def build_parser(return_subparsers: bool = False) -> Any:
    """The argument parser with every library subcommand (and its subparsers, to add more)."""
    parser = argparse.ArgumentParser(prog="cadpath", description="Robot paths from CAD: discretize, check, export.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="discretize the bundled demo path and print its summary")
    demo.add_argument("--step-mm", type=float, default=5.0, help="distance between targets [mm] (default 5)")
    demo.add_argument("--spacing", choices=SPACINGS, default="paper")
    demo.set_defaults(func=_cmd_demo)
    imp = sub.add_parser("import", help="read a URScript, RAPID, KRL or Fanuc TP program back into a project as a path")
    imp.add_argument("program", help="the program file (.script, .mod, .src with its .dat beside it, .ls)")
    imp.add_argument("--into", help="the project the path is added to (saved in place unless -o)")
    imp.add_argument("--robot", choices=list(ROBOT_MODELS), help="the arm the program runs on (default: the project's)")
    imp.add_argument("--name", default="imported", help="the new path's name (default 'imported')")
    imp.add_argument("-o", "--output", help="write the project here")
    imp.set_defaults(func=_cmd_import)
    prog = sub.add_parser(
        "program", help="one program for the whole station: every path in order, linking moves planned and checked"
    )
    prog.add_argument("project", help="project JSON file")
    prog.add_argument("--order", choices=["given", "auto"], default="given", help="auto: the shortest linking time")
    prog.add_argument("--format", choices=["urscript", "rapid", "krl", "fanuc"], help="default: the arm's language")
    prog.add_argument("--home-deg", help="home joint position 'j1,...,j6' [deg], visited first and last")
    prog.add_argument("--speed-mm-s", type=float, default=50.0, help="TCP speed [mm/s] (default 50)")
    prog.add_argument("--accel-mm-s2", type=float, default=500.0, help="TCP acceleration [mm/s^2] (default 500)")
    prog.add_argument("--blend-mm", type=float, default=2.0, help="blend / zone radius [mm] (default 2)")
    prog.add_argument("--name", default="job", help="the program's name (default job)")
    prog.add_argument("-o", "--output", help="output file (KRL: the .src; the .dat goes beside it)")
    prog.add_argument("--force", action="store_true", help="replace an existing file")
    prog.set_defaults(func=_cmd_program)
    batch = sub.add_parser(
        "batch", help="run a study (projects or variants of one) through the steps on a Dask cluster; a report"
    )
    batch.add_argument("study", help="the study file (JSON or YAML; see examples/study)")
    batch.add_argument("--out", help="the output folder (default: 'out' beside the study)")
    batch.add_argument(
        "--scheduler", help="the address of a running dask.distributed scheduler (default: a local cluster)"
    )
    batch.add_argument("--workers", type=int, help="the local cluster's workers (default: the machine's cores)")
    batch.set_defaults(func=_cmd_batch)
    robots = sub.add_parser("robots", help="list the arms cadpath checks, by vendor: reach, payload, structure, source")
    robots.set_defaults(func=_cmd_robots)

    disc = sub.add_parser("discretize", help="discretize a project's paths; summary table, targets as CSV")
    disc.add_argument("project", help="project JSON file")
    disc.add_argument("-o", "--output", help="write the targets (each path in its frame) to this CSV file")
    disc.add_argument("--path", help="only this path (default: all)")
    disc.set_defaults(func=_cmd_discretize)

    edges = sub.add_parser("edges", help="list the exact edges and faces of the cell's STEP parts")
    edges.add_argument("project", help="project JSON file")
    edges.add_argument("--part", help="only this part (default: every STEP part)")
    edges.set_defaults(func=_cmd_edges)

    tim = sub.add_parser("time", help="time a path under the robot's joint limits: cycle time and where it slows")
    tim.add_argument("project", help="project JSON file")
    tim.add_argument("--path", help="the path (default: the first)")
    tim.add_argument(
        "--program",
        help="time this program file (URScript, RAPID, KRL, TP) as its controller runs it on the project's arm: "
        "its blends, exact stops and joint moves",
    )
    tim.add_argument("--speed-mm-s", type=float, default=50.0, help="process TCP speed [mm/s] (default 50)")
    tim.add_argument("--accel-mm-s2", type=float, default=500.0, help="TCP acceleration [mm/s^2] (default 500)")
    tim.add_argument("--approach-mm", type=float, default=20.0, help="approach and retract distance [mm] (default 20)")
    tim.add_argument("--home-deg", help="home joint position 'j1,...,j6' [deg]: the joint moves are timed too")
    tim.add_argument(
        "--format",
        default="urscript",
        choices=["optimal", "urscript", "rapid", "krl"],
        help="time the joint moves as this program writes them (default urscript, as exported); "
        "optimal: the arm's fastest",
    )
    tim.add_argument(
        "--joint-speed",
        type=float,
        default=0.5,
        help="the program's joint speed [rad/s] as exported (default 0.5; KRL and RAPID: its share of pi)",
    )
    tim.add_argument("--force", action="store_true", help="time a path with failing targets anyway")
    tim.set_defaults(func=_cmd_time)

    reach = sub.add_parser("reach", help="check that the project's robot reaches every target")
    reach.add_argument("project", help="project JSON file")
    reach.add_argument("--path", help="only this path (default: all)")
    reach.add_argument("--no-collisions", action="store_true", help="skip collision checking")
    reach.add_argument("--max-rows", type=int, default=20, help="failing targets listed per path (default 20)")
    reach.set_defaults(func=_cmd_reach)
    from cadpath.export import formats

    exp = sub.add_parser("export", help="write a path as a target table or robot program in its work frame")
    exp.add_argument("project", help="project JSON file")
    exp.add_argument(
        "--format", required=True, choices=list(formats()), help="; ".join(f"{k}: {v}" for k, v in formats().items())
    )
    exp.add_argument("-o", "--output", help="output file (KRL: the .src; the .dat goes beside it)")
    exp.add_argument("--path", help="the path (default: the first)")
    exp.add_argument("--frame", help="work frame (default: the path's)")
    exp.add_argument("--speed-mm-s", type=float, default=50.0, help="TCP speed [mm/s] (default 50)")
    exp.add_argument("--blend-mm", type=float, default=2.0, help="blend / zone radius [mm] (default 2)")
    exp.add_argument("--units", choices=TABLE_UNITS, default="mm", help="table units (csv, json)")
    exp.add_argument("--rotation", choices=ROTATIONS, default="quaternion")
    exp.add_argument(
        "--taught",
        help="the frame's three points as taught on the robot, 'x,y,z;x,y,z;x,y,z' [mm, the controller's base frame]",
    )
    exp.add_argument(
        "--approach-mm", type=float, default=20.0, help="approach / retract along the tool axis [mm] (default 20)"
    )
    exp.add_argument(
        "--arcs", choices=["circular", "linear"], default="circular", help="arc segments as circular moves (default)"
    )
    exp.add_argument("--home-deg", help="home joint position 'j1,...,j6' [deg] of the robot run on, first and last")
    exp.add_argument("--payload-kg", type=float, default=1.0, help="tool mass [kg] (default 1)")
    exp.add_argument("--force", action="store_true", help="export even with unreachable targets (listed in the file)")
    exp.add_argument(
        "--timed-speeds", action="store_true", help="each move at the speed the robot holds under its joint limits"
    )
    exp.set_defaults(func=_cmd_export)

    opt = sub.add_parser("optimize", help="turn the tool about its own axis so that the robot reaches the path")
    opt.add_argument("project", help="project JSON file")
    opt.add_argument("--path", help="the path (default: the first)")
    opt.add_argument("--rotation", default="180:5", help="RANGE:STEP of the tool rotation [deg] (default 180:5)")
    opt.add_argument("--base", help="also place the base in x0:x1,y0:y1,yaw0:yaw1 [m, m, deg] (z up, height kept)")
    opt.add_argument("-o", "--output", help="the optimised project (default: PROJECT.optimized.json beside it)")
    opt.set_defaults(func=_cmd_optimize)

    sim = sub.add_parser("simulate", help="simulate a force-controlled contact run along a path (every controller)")
    sim.add_argument("project", help="project JSON file")
    sim.add_argument("--path", help="the path (default: the first)")
    sim.add_argument("--controller", choices=CONTROLLERS, default="fuzzy-pi", help="the run written with -o")
    sim.add_argument("--rules", choices=RULE_BASES, help="Fuzzy-PI rule base (default paper)")
    sim.add_argument("--force", type=float, default=10.0, help="force set-point [N]")
    sim.add_argument("--tolerance", type=float, default=3.0, help="force band half-width [N]")
    sim.add_argument("--stiffness-n-mm", type=float, default=50.0, help="contact stiffness [N/mm]")
    sim.add_argument("--roughness-mm", type=float, default=0.4, help="surface irregularity amplitude [mm]")
    sim.add_argument("--noise", type=float, default=0.3, help="force sensor noise [N]")
    sim.add_argument("--speed-mm-s", type=float, default=10.0, help="path speed [mm/s]")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--tune", action="store_true", help="search the scaling factors first (scipy.optimize)")
    sim.add_argument("--max-evals", type=int, default=80, help="most cost evaluations when tuning (default 80)")
    sim.add_argument("-o", "--output", help="write the chosen controller's time series as CSV")
    sim.set_defaults(func=_cmd_simulate)
    return (parser, sub) if return_subparsers else parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    return run(build_parser(), argv)


#: Options whose values may start with "-" (negative coordinates), glued as --opt=value.
_SIGNED_VALUES = ("--taught", "--home-deg", "--base")  # (cadpath program takes --home-deg too)


def _glue_values(argv: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in _SIGNED_VALUES and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def run(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` with ``parser`` and run the chosen command; returns the exit code."""
    args = parser.parse_args(_glue_values(sys.argv[1:] if argv is None else list(argv)))
    try:
        code: int = args.func(args)
    except CadpathError as err:
        print(f"cadpath: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"cadpath: error: {err}", file=sys.stderr)
        return 2
    except (ValueError, OverflowError, RecursionError, MemoryError, TypeError) as err:
        # bad input that slipped past the checks: one line and exit 2, never a traceback
        print(f"cadpath: error: {type(err).__name__}: {err}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
