"""The analyses run on the document: timing, tool-rotation and base optimisation, the
force-control simulation and the export; each keeps its last result for the panels."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray
from cadpath.options import CONTROLLERS

from .history import DocumentState, StudioError, path_in
from .results import Results
from .station import Station


@dataclass(frozen=True)
class TimedPath:
    """The last timing: the path and its :class:`cadpath.timing.CycleTime`."""

    path: str
    cycle: Any


@dataclass(frozen=True)
class BaseSearch:
    """The last base placement: the paths weighed ("seam, plate_edge") and the
    :class:`cadpath.optimize.placement.BaseResult`."""

    paths: str
    result: Any


@dataclass(frozen=True)
class RotationSearch:
    """The last tool-rotation search: the path and its :class:`cadpath.optimize.RotationResult`."""

    path: str
    result: Any


@dataclass(frozen=True)
class ExecutedRun:
    """The last executed-motion check: the path, the program's format and its
    :class:`cadpath.programs.importer.Executed` (the trajectory in the world frame)."""

    path: str
    fmt: str
    result: Any
    world: Any
    """The trajectory's points in the world frame, (M, 3) [m]."""
    chord: float
    """The path's largest chord error [m] (the targets' straight moves), for comparison."""
    per_target: Any
    """For each target of the path, the executed motion's largest distance from the CAD among its
    points nearest that target [m], shape (N,)."""
    time: Any = None
    """The program's :class:`cadpath.programs.cycle.ProgramTime` as its controller runs it (None
    when it could not be timed: see ``time_problem``)."""
    time_problem: str = ""


@dataclass(frozen=True)
class SimulationRuns:
    """The last force-control runs: the path and the runs by controller."""

    path: str
    runs: dict[str, Any]


class Analysis:
    """The analyses of the document (timing, searches, simulation, export), one search at a time
    off the document's lock; each keeps its last result, a small frozen record, for the panels."""

    def __init__(self, document: DocumentState, results: Results, station: Station) -> None:
        self.document, self.results, self.station = document, results, station
        self.calibration_report = ""
        self.approach = 0.02
        """Approach / retract distance along the tool axis [m], drawn and used by the export."""
        self.last_export: Any = None
        """The last :class:`cadpath.export.ExportResult` (its executed poses are drawn)."""
        self.simulation: SimulationRuns | None = None
        """The last force-control runs."""
        self.optimization: RotationSearch | None = None
        """The last tool-rotation search."""
        self.timing: TimedPath | None = None
        """The last timing."""
        self.pins: dict[str, dict[int, float]] = {}
        """Tool angles [deg] pinned at targets, per path, for the rotation search."""
        self.executed: ExecutedRun | None = None
        """The last executed-motion check."""
        self.base_search: BaseSearch | None = None
        """The last base placement."""
        self.job: str | None = None
        """The search running now (one per document at a time), or None."""
        self.job_done = 0.0
        """Its share done, 0 to 1."""
        self._cancel = threading.Event()

    # -- jobs --------------------------------------------------------------------------------

    def cancel_job(self) -> str:
        """Ask the running search to stop (it stops at its next step and keeps nothing)."""
        if self.job is None:
            raise StudioError("no search is running")
        self._cancel.set()
        return self.job

    def _run_job(
        self, what: str, gather: Callable[[], Any], work: Callable[[Any, Callable[[float], None]], Any],
        on_progress: Callable[[str, float], None] | None = None,
    ) -> Any:  # fmt: skip
        """Run a search without holding the document: ``gather()`` its inputs under the lock,
        ``work(inputs, progress)`` off it (other tabs are answered meanwhile), one search at a time.
        The result is returned only if the document is still the one it was computed for.

        Raises:
            StudioError: another search is running, this one was cancelled, or the document
                changed while it ran (nothing is kept then).
        """
        with self.document.lock:
            if self.job is not None:
                raise StudioError(f"{self.job} is running: wait for it, or cancel it (Optimise tab)")
            self.job, self.job_done = what, 0.0
            self._cancel.clear()
            base = self.document.project
            try:
                inputs = gather()
            except BaseException:
                self.job = None
                raise

        def progress(done: float) -> None:
            if self._cancel.is_set():
                raise _Cancelled
            self.job_done = float(done)
            if on_progress is not None:
                on_progress(what, float(done))

        try:
            result = work(inputs, progress)
        except _Cancelled:
            raise StudioError(f"{what} cancelled; nothing was kept") from None
        finally:
            with self.document.lock:
                self.job = None
        with self.document.lock:
            if self.document.project is not base:
                raise StudioError(f"the document changed while {what} ran; run it again")
        return result

    # -- timing ------------------------------------------------------------------------------

    def time_path(self, name: str, *, speed: float, accel: float) -> Any:
        """The cycle time of a path's program (approach, path, retract at the export's approach
        distance) under the robot's limits; kept in :attr:`timing`."""
        from cadpath.timing import TimingError, cycle_time

        if self.results.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets to time")
        robot, _ = self.results.robot()
        report = self.results.reach(name)
        try:
            result = cycle_time(
                robot,
                self.document.project.targets(name),
                speed=speed,
                accel=accel,
                approach=self.approach,
                report=report,
            )
        except TimingError as err:
            raise StudioError(f"timing refused: {err}") from err
        self.timing = TimedPath(name, result)
        return result

    def timed_joints(self, at: float) -> tuple[FloatArray, int]:
        """The joints of the last timing at time ``at`` [s] into the path (linear between
        targets) and the target passed last."""
        if self.timing is None:
            raise StudioError("time the path first")
        path = self.timing.cycle.path
        t = np.clip(float(at), 0.0, path.duration)
        k = int(np.clip(np.searchsorted(path.t, t, side="right") - 1, 0, len(path.t) - 1))
        if k + 1 >= len(path.t) or path.t[k + 1] <= path.t[k]:
            return np.asarray(path.q[k]), k
        f = (t - path.t[k]) / (path.t[k + 1] - path.t[k])
        return np.asarray(path.q[k] + f * (path.q[k + 1] - path.q[k])), k

    # -- optimisation ------------------------------------------------------------------------

    def optimize_rotation(
        self,
        name: str,
        *,
        range_deg: float = 180.0,
        step_deg: float = 5.0,
        on_progress: Callable[[str, float], None] | None = None,
    ) -> Any:
        """Search the tool rotation about its own axis for a path (from its authored orientation),
        off the document's lock (:meth:`_run_job`); the result is kept in :attr:`optimization`
        until applied."""
        from cadpath.optimize import optimize_tool_rotation

        def gather() -> Any:
            doc = self.document.edit(name, segments=())
            path = path_in(doc, name)
            path.tool_rotation = None
            authored = self.document.project.derive(doc).targets(name)
            robot, checker = self.results.robot()
            return robot, authored, checker, dict(self.pins.get(name) or {})

        def work(inputs: Any, progress: Callable[[float], None]) -> Any:
            from cadpath.reach import CollisionChecker

            robot, authored, shared, pins = inputs
            checker = CollisionChecker(robot, shared.meshes)  # its own: the shared one serves the other tabs
            return optimize_tool_rotation(
                robot,
                authored,
                range_deg=range_deg,
                step_deg=step_deg,
                cell=checker,
                options=None,
                pinned=pins or None,
                progress=progress,
            )

        result = self._run_job(f"the rotation search of {name!r}", gather, work, on_progress)
        with self.document.lock:
            self.optimization = RotationSearch(name, result)
        return result

    def pin_angle(self, name: str, target: int, angle_deg: float) -> None:
        """Fix the tool angle at a target for the next rotation searches of the path."""
        n = len(self.document.project.targets(name))
        if not 0 <= int(target) < n:
            raise StudioError(f"path {name!r} has targets 0 to {n - 1}, got {target}")
        if not (np.isfinite(angle_deg) and abs(angle_deg) <= 180.0):
            raise StudioError(f"a pinned angle must be within +-180 deg, got {angle_deg!r}")
        self.pins.setdefault(name, {})[int(target)] = float(angle_deg)

    def place_base(
        self,
        name: str | list[str],
        *,
        x: Any,
        y: Any,
        yaw_deg: Any = (-180.0, 180.0),
        on_progress: Callable[[str, float], None] | None = None,
    ) -> Any:
        """Search the robot's base placement (z up, at the current height) for a path, or several
        weighed together, over the region ``x``, ``y`` [m] and ``yaw_deg``; the result is kept in
        :attr:`base_search` until applied."""
        from cadpath.errors import GeometryError
        from cadpath.optimize import optimize_base

        names = [name] if isinstance(name, str) else list(name)

        def gather() -> Any:
            for n in names:
                if self.results.derived(n) is None:
                    raise StudioError(f"path {n!r} has no targets")
            robot, checker = self.results.robot()
            return robot, [self.document.project.targets(n) for n in names], checker

        def work(inputs: Any, progress: Callable[[float], None]) -> Any:
            robot, targets, shared = inputs
            try:
                return optimize_base(robot, targets, x=x, y=y, yaw_deg=yaw_deg, cell=shared.meshes, progress=progress)
            except GeometryError as err:
                raise StudioError(f"base placement refused: {err}") from err

        result = self._run_job(f"the base placement of {', '.join(map(repr, names))}", gather, work, on_progress)
        with self.document.lock:
            self.base_search = BaseSearch(", ".join(names), result)
        return result

    def apply_base(self) -> None:
        """Move the robot to the last base placement's result (undoable)."""
        if self.base_search is None:
            raise StudioError("run the base placement first")
        self.station.set_robot(base=self.base_search.result.base, label="robot base (placement)")

    def apply_rotation(self) -> None:
        """Store the last optimisation's angles in its path (undoable)."""
        from cadpath.optimize import rotation_keys

        if self.optimization is None:
            raise StudioError("run the optimisation first")
        name, result = self.optimization.path, self.optimization.result
        doc = self.document.edit(name, segments=())
        path_in(doc, name).tool_rotation = rotation_keys(result.targets.s, result.angles_deg)
        self.document.commit(doc, f"optimised tool rotation of {name}")

    # -- force-control simulation ---------------------------------------------------------------

    def simulate(
        self, name: str, settings: Any = None, gains: Any = None, controller: str = "fuzzy-pi"
    ) -> dict[str, Any]:
        """The uncontrolled run and the controlled one along a path: ``{"none": run, controller: run}``."""
        from cadpath.control.contact import simulate

        d = self.results.derived(name)
        if d is None:
            raise StudioError(f"path {name!r} has no targets to simulate")
        if controller not in CONTROLLERS[1:]:
            raise StudioError(f"the controlled run uses 'pi' or 'fuzzy-pi', got {controller!r}")
        length = float(d.targets.s[-1])
        runs = {c: simulate(length, c, settings, gains, target_s=d.targets.s) for c in ("none", controller)}
        self.simulation = SimulationRuns(name, runs)
        return runs

    def replay_state(
        self, name: str, run: Any, k: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
        """Where the tool is at sample k of a run: TCP position (3,), tool z (3,), joints (6,) or None.

        The tool sits on the path at the sample's target index, moved by the correction u along
        its axis; the robot's joints are interpolated between the targets' solutions.
        """
        d = self.results.derived(name)
        if d is None:
            raise StudioError(f"path {name!r} has no targets")
        t = d.targets
        x = float(np.clip(run.discrete_time[k], 0, len(t) - 1))
        i = min(int(x), len(t) - 2) if len(t) > 1 else 0
        f = x - i if len(t) > 1 else 0.0
        j = min(i + 1, len(t) - 1)
        pos = (1 - f) * t.positions[i] + f * t.positions[j]
        z = (1 - f) * t.poses[i, :3, 2] + f * t.poses[j, :3, 2]
        z = z / np.linalg.norm(z)
        pos = pos + z * float(run.u[k])
        report = self.results.reach(name, compute=False)
        q = None if report is None else (1 - f) * report.q[i] + f * report.q[j]
        return pos, z, q

    # -- export ------------------------------------------------------------------------------

    def check_executed(self, options: Any) -> ExecutedRun:
        """The program ``options`` writes, read back and run through the controller's motion model
        (:mod:`cadpath.programs.motion`, its blends included), against the path's CAD curve."""
        import numpy as np

        from cadpath.export import export_path
        from cadpath.programs import read_text
        from cadpath.programs.importer import executed_motion

        name = options.path
        if name is None or self.results.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets to check")
        if options.fmt in ("csv", "json"):
            raise StudioError("the executed motion is a program's: choose the arm's program format")
        project = self.document.project
        files = export_path(project, options).files
        texts = [t for _, t in files]
        program = read_text(texts[0], options.fmt, texts[1] if len(texts) > 1 else "")
        result = executed_motion(project, name, program)
        from cadpath.robot.controller import controller_base

        ctrl = controller_base(np.asarray(project.doc.robot.base, dtype=np.float64), project.doc.robot.model)
        pts = result.trajectory.points
        world = (ctrl[:3, :3] @ pts.T).T + ctrl[:3, 3] if len(pts) else pts
        chord = float(np.max(np.asarray(project.targets(name).chord), initial=0.0))
        targets = project.targets(name).positions
        per_target = np.zeros(len(targets))
        if len(world):
            from scipy.spatial import cKDTree

            _, nearest = cKDTree(targets).query(world)
            np.maximum.at(per_target, nearest, result.distance)
        from cadpath.errors import TimingError
        from cadpath.programs.cycle import program_time
        from cadpath.timing import JointMoves

        robot = project.robot()
        moves = JointMoves(options.fmt, max_tcp_speed=robot.spec.max_tcp_speed)  # the exporter's joint speed
        try:
            timed, problem = program_time(project, program, accel=options.acceleration, joint_moves=moves), ""
        except TimingError as err:
            timed, problem = None, str(err)
        self.executed = ExecutedRun(name, options.fmt, result, world, chord, per_target, timed, problem)
        return self.executed

    def export_files(self, options: Any) -> list[tuple[str, str]]:
        """The files of a path exported as :class:`cadpath.export.ExportOptions` ask (two for KRL).

        The same use case as ``cadpath export``: approach, path and retract are checked as the
        program moves them (in the calibrated frame when taught points are given) with the
        studio's pinned configuration and collision checker.
        """
        from cadpath.export import export_path
        from cadpath.reach import check_reachability

        name = options.path
        if name is None or self.results.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets to export")
        robot, checker = self.results.robot()

        def check(poses: Any, with_cell: bool) -> Any:
            return check_reachability(
                robot, poses, cell=checker if with_cell else None, config=self.results.config or None
            )

        result = export_path(self.document.project, options, check=check)
        self.calibration_report = "" if result.calibration is None else result.calibration.report()
        self.last_export = result
        return list(result.files)


class _Cancelled(Exception):
    """Raised from a search's progress callback when the user cancelled it."""
