"""Where to put the robot: the base pose (z up) that reaches the most of a path, then the margins."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.budget import MAX_BASE_CANDIDATES, MAX_BASE_OFFSET, refuse_over
from cadpath.checks import FloatArray
from cadpath.errors import GeometryError
from cadpath.path.targets import Targets
from cadpath.reach.check import check_reachability


@dataclass(frozen=True, eq=False)
class BaseResult:
    """The chosen base and what it gives."""

    base: FloatArray
    """``T_world_base`` (z up), shape (4, 4) [m]."""
    x: float
    y: float
    yaw_deg: float
    report: Any
    """:class:`~cadpath.reach.ReachReport` from that base (with collisions when asked)."""
    evaluated: int
    """How many base poses were checked."""
    heat: FloatArray | None = None
    """The coarse grid: ``[x, y, best reachable fraction over the yaws]`` per point, shape (G*G, 3)."""
    reports: tuple[Any, ...] = ()
    """One report per path weighed (the first is :attr:`report`)."""

    @property
    def fraction(self) -> float:
        """The reachable share of every weighed path's targets together."""
        reports = self.reports or (self.report,)
        total = sum(len(r) for r in reports)
        return sum(int(r.ok.sum()) for r in reports) / total if total else 0.0


def _pose(x: float, y: float, z: float, yaw: float) -> FloatArray:
    t = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:3, 3] = [x, y, z]
    return t


#: Widest yaw range [deg].
MAX_YAW_RANGE = 360.0


def _range(value: Any, name: str, limit: float, unit: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise GeometryError(f"{name} must be a (low, high) pair of numbers, got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise GeometryError(f"{name} must be finite with low <= high, got {value!r}")
    if name == "yaw_deg":
        if hi - lo > MAX_YAW_RANGE or max(abs(lo), abs(hi)) > 2 * MAX_YAW_RANGE:
            raise GeometryError(f"yaw_deg must span at most {MAX_YAW_RANGE:g} deg within +-720, got {value!r}")
    elif max(abs(lo), abs(hi)) > limit:
        raise GeometryError(f"{name} must lie within +-{limit:g} {unit} of the world origin (a cell), got {value!r}")
    return lo, hi


def placement_score(
    robot: Any, paths: Sequence[Targets], x: float, y: float, z: float, yaw_deg: float
) -> tuple[float, float]:
    """One placement's score: (the reachable share of all the paths' targets, without collisions;
    the smallest singularity margin, at most 10), higher is better."""
    from dataclasses import replace as _replace

    placed = _replace(robot, base=_pose(x, y, z, np.radians(yaw_deg)))
    return _score(placed, paths, [None] * len(paths))


def _score(robot: Any, paths: Sequence[Targets], solutions: Sequence[Any]) -> tuple[float, float]:
    reps = [
        check_reachability(robot, t, collisions=False, explain=False, solution=sol)  # counts only
        for t, sol in zip(paths, solutions, strict=True)
    ]
    total = sum(len(t) for t in paths)
    margin = min((float(np.min(r.singularity_ratio)) for r in reps if len(r)), default=0.0)
    return sum(int(r.ok.sum()) for r in reps) / max(total, 1), min(margin, 10.0)


#: Placements whose IK is solved in one batch (bounds its memory: some 400 bytes a target each).
PLACEMENT_BATCH = 64


def placement_scores(
    robot: Any, paths: Sequence[Targets], z: float, where: Sequence[tuple[float, float, float]]
) -> list[tuple[float, float]]:
    """:func:`placement_score` of each ``(x, y, yaw_deg)`` (the grid, or a chunk of it for one task),
    the IK of :data:`PLACEMENT_BATCH` placements' targets solved in one batch
    (:meth:`~cadpath.robot.Robot.solve_ik_from_bases`)."""
    from cadpath.robot import IKSolution

    poses = np.concatenate([t.poses for t in paths]) if paths else np.zeros((0, 4, 4))
    edges = np.cumsum([0] + [len(t) for t in paths])
    out = []
    for first in range(0, len(where), PLACEMENT_BATCH):
        chunk = where[first : first + PLACEMENT_BATCH]
        bases = np.array([_pose(x, y, z, np.radians(yaw)) for x, y, yaw in chunk])
        sol = robot.solve_ik_from_bases(bases, poses)
        for p in range(len(chunk)):
            at = p * len(poses)
            parts = [
                IKSolution(sol.q[at + a : at + b], sol.solved[at + a : at + b], sol.in_limits[at + a : at + b])
                for a, b in itertools.pairwise(edges)
            ]
            out.append(_score(robot, paths, parts))
    return out


def optimize_base(
    robot: Any,
    targets: Targets | Sequence[Targets],
    *,
    x: Any,
    y: Any,
    yaw_deg: Any = (-180.0, 180.0),
    z: float | None = None,
    cell: Mapping[str, Any] | Any = None,
    collisions: bool = True,
    grid: int = 7,
    yaw_steps: int = 12,
    progress: Callable[[float], None] | None = None,
    score_many: Callable[[list[tuple[float, float, float]]], list[tuple[float, float]]] | None = None,
) -> BaseResult:
    """The base pose in the region that maximises the reachable fraction, then the smallest
    joint-limit and singularity margins: a grid over x, y and yaw, then a pattern search around
    the best (halving the steps). The grid is checked without collisions; the best few are
    checked with them when ``collisions``.

    Args:
        robot: the robot (its TCP and model; its base is what is searched).
        targets: the path's targets in the world, or several paths' (weighed together: the
            share of all their targets reached; no joint move is assumed between them).
        x, y: (low, high) of the base position [m].
        yaw_deg: (low, high) of the rotation about z [deg].
        z: the base height [m]; default the robot's current one.
        cell: cell meshes or a :class:`~cadpath.reach.CollisionChecker` for the final check.
        progress: called with the share of the search done (0 to 1) after every placement; it
            may raise to stop the search (a cancel).
        score_many: scores the grid's placements ``[(x, y, yaw_deg)]`` at once, as
            :func:`placement_scores` does (a cluster's tasks, say: see :mod:`cadpath.batch`);
            default: one after another here. The result is the same.
    """
    from dataclasses import replace as _replace

    from cadpath.reach import CollisionChecker

    xr, yr = _range(x, "x", MAX_BASE_OFFSET, "m"), _range(y, "y", MAX_BASE_OFFSET, "m")
    wr = _range(yaw_deg, "yaw_deg", MAX_YAW_RANGE, "deg")
    if (
        isinstance(grid, bool)
        or not isinstance(grid, int)
        or grid < 1
        or isinstance(yaw_steps, bool)
        or not isinstance(yaw_steps, int)
        or yaw_steps < 1
    ):
        raise GeometryError(f"grid and yaw_steps must be whole numbers >= 1, got {grid!r} and {yaw_steps!r}")
    refuse_over(
        "base placement candidates (grid^2 x yaw steps)",
        grid * grid * yaw_steps,
        MAX_BASE_CANDIDATES,
        "use a coarser grid",
    )
    paths = [targets] if isinstance(targets, Targets) else list(targets)
    if not paths:
        raise GeometryError("base placement needs at least one path's targets, got none")
    height = float(robot.base[2, 3]) if z is None else float(z)
    count = 0

    planned = grid * grid * (yaw_steps if wr[1] > wr[0] else 1) + 36  # the grid, then the pattern search

    def score(px: float, py: float, yaw: float) -> tuple[float, float]:
        nonlocal count
        count += 1
        if progress is not None:
            progress(min(1.0, count / planned))
        return placement_score(robot, paths, px, py, height, yaw)

    cands = []
    heat = []
    yaws = np.linspace(wr[0], wr[1], yaw_steps, endpoint=(wr[1] - wr[0]) < 359.999) if wr[1] > wr[0] else [wr[0]]
    where = [
        (float(px), float(py), float(yaw))
        for px in np.linspace(*xr, grid)
        for py in np.linspace(*yr, grid)
        for yaw in yaws
    ]
    if score_many is not None:
        scores = list(score_many(where))
        count += len(where)
        if progress is not None:
            progress(min(1.0, count / planned))
    else:  # a batch of placements' IK at a time, the progress (and a cancel) between batches
        scores = []
        for first in range(0, len(where), PLACEMENT_BATCH):
            scores.extend(placement_scores(robot, paths, height, where[first : first + PLACEMENT_BATCH]))
            count += len(where[first : first + PLACEMENT_BATCH])
            if progress is not None:
                progress(min(1.0, count / planned))
    for k in range(0, len(where), len(yaws)):
        here = [(scores[j], *where[j]) for j in range(k, k + len(yaws))]
        cands.extend(here)
        heat.append([where[k][0], where[k][1], max(c[0][0] for c in here)])
    cands.sort(key=lambda c: c[0], reverse=True)
    best = cands[0]
    steps = [(xr[1] - xr[0]) / max(grid - 1, 1), (yr[1] - yr[0]) / max(grid - 1, 1), (wr[1] - wr[0]) / len(yaws)]
    for _ in range(6):  # pattern search: try a step each way, halve when nothing improves
        improved = False
        for axis in range(3):
            for sign in (-1.0, 1.0):
                trial = [best[1], best[2], best[3]]
                trial[axis] += sign * steps[axis]
                if not (xr[0] <= trial[0] <= xr[1] and yr[0] <= trial[1] <= yr[1] and wr[0] <= trial[2] <= wr[1]):
                    continue
                s = score(*trial)
                if s > best[0]:
                    best, improved = (s, trial[0], trial[1], trial[2]), True
        if not improved:
            steps = [v / 2 for v in steps]
    base = _pose(best[1], best[2], height, np.radians(best[3]))
    placed = _replace(robot, base=base)
    checker = None
    if collisions:
        checker = cell if isinstance(cell, CollisionChecker) and cell.robot is placed else None
        checker = checker or CollisionChecker(placed, cell.meshes if isinstance(cell, CollisionChecker) else cell)
    reports = tuple(check_reachability(placed, t, cell=checker, collisions=collisions) for t in paths)
    return BaseResult(base, best[1], best[2], best[3], reports[0], count, np.array(heat), reports)
