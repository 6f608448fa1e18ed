"""One program for the whole station: its paths in order (each may run reversed), each with its
approach and retract, the linking moves between them planned and checked
(:mod:`cadpath.job.links`), from and back to home; the order optionally chosen for the shortest
linking time (:mod:`cadpath.job.order`); and the whole program's cycle time, part by part.

Each path is checked and timed exactly as its own export and ``cadpath time`` check and time it
(:func:`cadpath.export.export_path`, :func:`cadpath.timing.cycle_time`): the links start where its
retract's checked joints end and end at the next path's checked approach joints.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray
from cadpath.errors import CadpathError
from cadpath.job.links import Link, plan_link


class JobError(CadpathError):
    """A program that cannot be planned as asked (named: the path, the link, why)."""


@dataclass(frozen=True)
class JobItem:
    """One path of the program."""

    path: str
    reversed: bool = False
    link: str = "auto"
    """How the robot gets to this path (:data:`cadpath.job.links.STRATEGIES`)."""


@dataclass(frozen=True, eq=False)
class Part:
    """A path as the program runs it."""

    item: JobItem
    project: Any
    """The project the path runs in as asked (reversed when asked)."""
    q_approach: FloatArray
    q_retract: FloatArray
    pose_approach: FloatArray
    pose_retract: FloatArray
    cycle: Any
    """Its :class:`cadpath.timing.CycleTime` (approach, path, retract)."""


@dataclass(frozen=True, eq=False)
class JobPlan:
    """The whole program, planned (a frozen result)."""

    parts: tuple[Part, ...]
    links: tuple[Link, ...]
    """Before each part (from home, or from the previous part), and back home at the end."""
    home: FloatArray | None
    link_times: tuple[float, ...]
    """Each link's time [s] (its joint moves)."""
    frame: str | None
    given_link_time: float | None = None
    """When the order was chosen: the linking time of the order as given, by straight joint moves [s]."""
    chosen_link_time: float | None = None
    """When the order was chosen: the chosen order's linking time by straight joint moves [s]
    (the planned links may take longer where they go round an obstacle)."""

    def link_before(self, k: int) -> int | None:
        """The index in :attr:`links` of the link into part ``k`` (None: the first part without a
        home, which the program starts at)."""
        index = k if self.home is not None else k - 1
        return index if index >= 0 else None

    @property
    def link_home(self) -> int | None:
        """The index of the link back home (None without a home)."""
        return len(self.links) - 1 if self.home is not None else None

    @property
    def parts_times(self) -> list[tuple[str, float]]:
        """(what, seconds) in program order: links and paths (with their approach and retract)."""
        out = []
        for k, part in enumerate(self.parts):
            i = self.link_before(k)
            if i is not None:
                out.append((f"link to {part.item.path} ({self.links[i].strategy or 'blocked'})", self.link_times[i]))
            name = part.item.path + (" reversed" if part.item.reversed else "")
            out.append((f"path {name} (approach, path, retract)", part.cycle.total))
        if self.link_home is not None:
            link = self.links[self.link_home]
            out.append((f"link home ({link.strategy or 'blocked'})", self.link_times[self.link_home]))
        return out

    @property
    def total(self) -> float:
        return float(sum(t for _, t in self.parts_times))

    @property
    def link_time(self) -> float:
        return float(sum(self.link_times))

    @property
    def blocked(self) -> list[str]:
        return [link.blocked for link in self.links if not link.clear]

    def summary(self) -> str:
        lines = [f"program: {len(self.parts)} paths, {len(self.links)} links, cycle time {self.total:.3f} s"]
        lines += [f"  {what:<52} {t:8.3f} s" for what, t in self.parts_times]
        if self.given_link_time is not None and self.chosen_link_time is not None:
            lines.append(
                f"order chosen for the shortest linking: {self.chosen_link_time:.3f} s of straight joint moves against "
                f"{self.given_link_time:.3f} s in the order listed (saves {self.given_link_time - self.chosen_link_time:.3f} s)"
            )
        for link in self.links:
            lines.append(
                f"  link: {link.strategy or 'BLOCKED'}, {len(link.waypoints) - 2} waypoints, planned in "
                f"{link.planning_s * 1e3:.0f} ms" + (f"; {link.blocked}" if link.blocked else "")
            )
        return "\n".join(lines)


def _running(project: Any, item: JobItem) -> Any:
    names = [p.name for p in project.doc.paths if p.segments]
    if item.path not in names:
        raise JobError(
            f"the program names path {item.path!r}, which has no segments here; paths: {', '.join(names) or 'none'}"
        )
    if not item.reversed:
        return project
    doc = project.doc.model_copy(deep=True)
    length = float(project.targets(item.path).s[-1])
    doc.paths = [p.reversed(length) if p.name == item.path else p for p in doc.paths]
    return project.derive(doc)


def _part(project: Any, item: JobItem, *, speed: float, accel: float, approach: float) -> Part:
    from cadpath.errors import ExportError
    from cadpath.export import ExportOptions, export_path
    from cadpath.path.poses import approach_pose
    from cadpath.timing import cycle_time

    running = _running(project, item)
    try:
        result = export_path(
            running, ExportOptions("json", path=item.path, speed=speed, acceleration=accel, approach=approach)
        )
    except ExportError as err:
        raise JobError(f"path {item.path!r}{' reversed' if item.reversed else ''}: {err}") from None
    job = result.job
    targets = running.targets(item.path)
    # the joints the program runs: the export's check of approach, path and retract, the path's part
    report = result.report.part(result.approach_count, result.approach_count + len(targets))
    cycle = cycle_time(running.robot(), targets, speed=speed, accel=accel, approach=approach, report=report)
    poses = targets.poses
    q_ret = job.q_retract if job.q_retract is not None else np.asarray(result.report.q[-1])
    q_app = job.q_approach if job.q_approach is not None else np.asarray(result.report.q[0])
    return Part(item, running, np.asarray(q_app), np.asarray(q_ret), approach_pose(poses[0], approach),
                approach_pose(poses[-1], approach), cycle)  # fmt: skip


def _link_time(robot: Any, waypoints: FloatArray, joint_moves: Any) -> float:
    from cadpath.timing.cycle import programmed_joint_move_time
    from cadpath.timing.limits import default_limits

    vmax, amax = default_limits(robot)
    return float(
        sum(
            programmed_joint_move_time(robot, waypoints[k], waypoints[k + 1], joint_moves, vmax, amax)
            for k in range(len(waypoints) - 1)
        )
    )


def plan_job(
    project: Any,
    items: list[JobItem] | None = None,
    *,
    home: Any = None,
    order: str = "given",
    speed: float = 0.05,
    accel: float = 0.5,
    approach: float = 0.02,
    clearance: float = 0.05,
    joint_moves: Any = None,
    seconds: float = 2.0,
) -> JobPlan:
    """Plan the program (see the module docstring).

    Args:
        items: the paths in order; None: the project's program, else every path with segments.
        home: joints (6,) [rad, the model's] the program starts from and returns to; None: the
            program's home, else none (it starts at the first approach point).
        order: "given", or "auto" for the order and directions with the shortest linking time.
        joint_moves: how the joint moves are timed (:class:`cadpath.timing.JointMoves`); None:
            the arm's fastest.

    Raises:
        JobError: an unknown path, a path that fails its check, an unknown order.
    """
    from cadpath.job.order import link_costs, order_cost, solve_order
    from cadpath.timing import JointMoves

    if order not in ("given", "auto"):
        raise JobError(f"order must be 'given' or 'auto', got {order!r}")
    doc_program = getattr(project.doc, "program", None)
    if items is None:
        if doc_program is not None and doc_program.items:
            items = [JobItem(i.path, i.reversed, i.link) for i in doc_program.items]
        else:
            items = [JobItem(p.name) for p in project.doc.paths if p.segments]
    if not items:
        raise JobError("the program has no paths")
    if home is None and doc_program is not None and doc_program.home_deg is not None:
        home = project.robot().from_controller(np.radians(doc_program.home_deg))
    plane = None
    if doc_program is not None:
        clearance, plane = doc_program.clearance, doc_program.safe_plane
    home_q = None if home is None else np.asarray(home, dtype=np.float64)
    robot = project.robot()
    checker = project.checker()[1] if project.doc.cell else None
    jm = joint_moves or JointMoves("optimal")
    kw: dict[str, Any] = {"speed": speed, "accel": accel, "approach": approach}
    given_link_time = chosen_link_time = None
    if order == "auto":
        both = {
            (it.path, rev): _part(project, JobItem(it.path, rev, it.link), **kw)
            for it in items
            for rev in (False, True)
        }
        starts = np.array([[both[(it.path, r)].q_approach for r in (False, True)] for it in items])
        ends = np.array([[both[(it.path, r)].q_retract for r in (False, True)] for it in items])

        def move(a: FloatArray, b: FloatArray) -> float:
            return _link_time(robot, np.stack([a, b]), jm)

        tables = link_costs(starts, ends, home_q, move)  # once, for the chosen order and the listed one
        chosen = solve_order(*tables)
        chosen_link_time = chosen.cost
        given_link_time = order_cost((tuple(range(len(items))), tuple(it.reversed for it in items)), *tables)
        items = [
            JobItem(items[i].path, rev, items[i].link) for i, rev in zip(chosen.paths, chosen.reversed, strict=True)
        ]
        parts = [both[(it.path, it.reversed)] for it in items]
    else:
        parts = [_part(project, it, **kw) for it in items]
    links: list[Link] = []
    where: list[tuple[FloatArray, FloatArray | None, FloatArray, FloatArray | None, str]] = []
    if home_q is not None:
        where.append((home_q, None, parts[0].q_approach, parts[0].pose_approach, parts[0].item.link))
    for a, b in itertools.pairwise(parts):
        where.append((a.q_retract, a.pose_retract, b.q_approach, b.pose_approach, b.item.link))
    if home_q is not None:
        where.append((parts[-1].q_retract, parts[-1].pose_retract, home_q, None, "auto"))
    for q0, p0, q1, p1, strategy in where:
        if strategy in ("retract", "plane") and (p0 is None or p1 is None):
            strategy = "auto"  # from or to home: no tool axis to move along
        link = plan_link(
            robot, checker, q0, q1, strategy=strategy, pose_from=p0, pose_to=p1, clearance=clearance, plane=plane,
            seconds=seconds,
        )  # fmt: skip
        links.append(link)
    times = tuple(_link_time(robot, link.waypoints, jm) for link in links)
    frame = parts[0].project.path_doc(parts[0].item.path).frame
    return JobPlan(tuple(parts), tuple(links), home_q, times, frame, given_link_time, chosen_link_time)


def timeline(plan: JobPlan, dt: float = 0.05) -> tuple[FloatArray, FloatArray]:
    """The whole program's joints in time, for playing it back: ``(t (M,) [s], q (M, 6) [rad])``.

    Each link's joint moves in the time :attr:`JobPlan.link_times` gives them (a smooth step
    between waypoints, each leg its share by its longest joint travel); each path as its timing
    moves it, its approach and retract in joint space over their times."""
    ts: list[FloatArray] = []
    qs: list[FloatArray] = []
    clock = 0.0

    def legs(points: FloatArray, total: float) -> None:
        nonlocal clock
        span = np.abs(np.diff(points, axis=0)).max(axis=1) if len(points) > 1 else np.zeros(0)
        shares = span / span.sum() if span.sum() > 0 else np.full(len(span), 1.0 / max(len(span), 1))
        for k in range(len(span)):
            duration = float(total * shares[k])
            n = max(2, int(np.ceil(duration / dt)) + 1)
            u = np.linspace(0.0, 1.0, n)
            smooth = u * u * (3.0 - 2.0 * u)
            ts.append(clock + u * duration)
            qs.append(points[k] + smooth[:, None] * (points[k + 1] - points[k]))
            clock += duration

    for k, part in enumerate(plan.parts):
        i = plan.link_before(k)
        if i is not None:
            legs(plan.links[i].waypoints, plan.link_times[i])
        times = dict(part.cycle.parts)
        path = part.cycle.path
        legs(np.stack([part.q_approach, path.q[0]]), times.get("approach", 0.0))
        ts.append(clock + np.asarray(path.t))
        qs.append(np.asarray(path.q))
        clock += float(path.duration)
        legs(np.stack([path.q[-1], part.q_retract]), times.get("retract", 0.0))
    if plan.link_home is not None:
        legs(plan.links[plan.link_home].waypoints, plan.link_times[plan.link_home])
    return np.concatenate(ts), np.vstack(qs)


__all__ = ["JobError", "JobItem", "JobPlan", "Part", "plan_job", "timeline"]
