"""The ``cadpath`` command line.

Exit codes: 0 success, 1 the result has failures, 2 bad input (the error on stderr).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from cadpath.errors import CadpathError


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


def _cmd_discretize(args: argparse.Namespace) -> int:
    from cadpath.export.tables import targets_csv
    from cadpath.summary import format_summary

    project = _open(args.project)
    names = [args.path] if args.path else [p.name for p in project.doc.paths]
    chunks: list[str] = []
    for name in names:
        path = project.build_path(name)
        world = project.targets(name)
        framed, _ = project.targets_in_frame(name)
        frame = project.path_doc(name).frame or "world"
        print(format_summary(path, world))
        print(f"targets expressed in frame {frame!r}\n")
        chunks.append(targets_csv(framed, frame_name=frame, path_name=name, header=not chunks))
    if args.output:
        from cadpath.project import write_atomic

        write_atomic(args.output, "".join(chunks))
        _progress(f"wrote {args.output}")
    return 0


def _cmd_reach(args: argparse.Namespace) -> int:
    from cadpath.reach import CollisionChecker, check_reachability

    project = _open(args.project)
    robot = project.robot()
    _progress(f"loading the cell ({len(project.doc.cell)} parts) and the {robot.name.upper()} collision model")
    checker = CollisionChecker(robot, project.cell().world_meshes()) if not args.no_collisions else None
    names = [args.path] if args.path else [p.name for p in project.doc.paths]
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


def _cmd_export(args: argparse.Namespace) -> int:
    from cadpath.export import calibrate, export, extension, split_krl
    from cadpath.export.calibration import parse_taught
    from cadpath.project import write_atomic
    from cadpath.reach import CollisionChecker, check_reachability

    project = _open(args.project)
    name = args.path or (project.doc.paths[0].name if project.doc.paths else None)
    if name is None:
        raise CadpathError("the project has no paths to export")
    frame_name = args.frame or project.path_doc(name).frame
    robot = project.robot()
    _progress(f"checking path {name!r} on the {robot.name.upper()}")
    report = check_reachability(
        robot, project.targets(name), cell=CollisionChecker(robot, project.cell().world_meshes())
    )
    real = None
    if args.taught:
        if frame_name is None:
            raise CadpathError("--taught needs a work frame: give --frame or a path with a frame")
        cad = next(f.points for f in project.doc.frames if f.name == frame_name)
        cal = calibrate(cad, parse_taught(args.taught))
        _progress(cal.report())
        if not cal.ok and not args.force:
            raise CadpathError(cal.report() + "; use --force to export anyway")
        real = cal.frame
    job = project.export_job(
        name,
        frame=frame_name,
        speed=args.speed_mm_s / 1000.0,
        blend=args.blend_mm / 1000.0,
        report=report,
        force=args.force,
        real_frame=real,
    )
    options = {"units": args.units, "rotation": args.rotation} if args.format in ("csv", "json") else {}
    text = export(job, args.format, **options)
    out = args.output or f"{job.name}{extension(args.format)}"
    if args.format == "krl":
        src, dat = split_krl(text)
        stem = out[:-4] if out.endswith(".src") else out
        write_atomic(f"{stem}.src", src)
        write_atomic(f"{stem}.dat", dat)
        _progress(f"wrote {stem}.src and {stem}.dat")
    else:
        write_atomic(out, text)
        _progress(f"wrote {out}")
    print(f"path {name!r}: {len(job.poses)} targets in frame {job.frame_name!r} as {args.format}")
    if job.unreachable:
        print(f"forced: targets {', '.join(map(str, job.unreachable[:30]))} failed the reachability check")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from cadpath.control.contact import CONTROLLERS, ContactSettings, Gains, metrics_table, simulate, tune
    from cadpath.project import write_atomic

    project = _open(args.project)
    name = args.path or (project.doc.paths[0].name if project.doc.paths else None)
    if name is None:
        raise CadpathError("the project has no paths to simulate")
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


def build_parser(return_subparsers: bool = False) -> Any:
    """The argument parser with every library subcommand (and its subparsers, to add more)."""
    parser = argparse.ArgumentParser(prog="cadpath", description="Robot paths from CAD: discretize, check, export.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="discretize the bundled demo path and print its summary")
    demo.add_argument("--step-mm", type=float, default=5.0, help="distance between targets [mm] (default 5)")
    demo.add_argument("--spacing", choices=["paper", "uniform"], default="paper")
    demo.set_defaults(func=_cmd_demo)

    disc = sub.add_parser("discretize", help="discretize a project's paths; summary table, targets as CSV")
    disc.add_argument("project", help="project JSON file")
    disc.add_argument("-o", "--output", help="write the targets (each path in its frame) to this CSV file")
    disc.add_argument("--path", help="only this path (default: all)")
    disc.set_defaults(func=_cmd_discretize)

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
    exp.add_argument("--units", choices=["m", "mm"], default="mm", help="table units (csv, json)")
    exp.add_argument("--rotation", choices=["quaternion", "euler_zyx", "euler_xyz", "rotvec"], default="quaternion")
    exp.add_argument(
        "--taught", help="the frame's three points as taught on the robot, 'x,y,z;x,y,z;x,y,z' [mm, base frame]"
    )
    exp.add_argument("--force", action="store_true", help="export even with unreachable targets (listed in the file)")
    exp.set_defaults(func=_cmd_export)

    sim = sub.add_parser("simulate", help="simulate a force-controlled contact run along a path (every controller)")
    sim.add_argument("project", help="project JSON file")
    sim.add_argument("--path", help="the path (default: the first)")
    sim.add_argument(
        "--controller", choices=["none", "pi", "fuzzy-pi"], default="fuzzy-pi", help="the run written with -o"
    )
    sim.add_argument("--rules", choices=["paper", "macvicar-whelan"], help="Fuzzy-PI rule base (default paper)")
    sim.add_argument("--force", type=float, default=10.0, help="force set-point [N]")
    sim.add_argument("--tolerance", type=float, default=3.0, help="force band half-width [N]")
    sim.add_argument("--stiffness-n-mm", type=float, default=50.0, help="contact stiffness [N/mm]")
    sim.add_argument("--roughness-mm", type=float, default=0.4, help="surface irregularity amplitude [mm]")
    sim.add_argument("--noise", type=float, default=0.3, help="force sensor noise [N]")
    sim.add_argument("--speed-mm-s", type=float, default=10.0, help="path speed [mm/s]")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--tune", action="store_true", help="search the scaling factors first (scipy.optimize)")
    sim.add_argument("-o", "--output", help="write the chosen controller's time series as CSV")
    sim.set_defaults(func=_cmd_simulate)
    return (parser, sub) if return_subparsers else parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    return run(build_parser(), argv)


def run(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` with ``parser`` and run the chosen command; returns the exit code."""
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except CadpathError as err:
        print(f"cadpath: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"cadpath: error: {err}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
