"""The moves between the paths of a program (linking moves), planned and checked for collisions
along their whole sweep.

A joint move is checked at configurations close enough that no point of the arm or its tool
moves more than :data:`SWEEP` between two of them: a leg from ``q0`` to ``q1`` is cut into
``ceil(R |q1 - q0|_1 / SWEEP)`` pieces, where R bounds every point's distance from every joint
axis (the arm's reach plus its tool and a link's thickness), since a point turns at most R dq about
each joint it rides on. The strategies, tried in order for ``"auto"``:

- ``joint``: the straight joint move from the end of one path's retract to the next path's
  approach point;
- ``retract``: up along the tool axis to a clearance, across to the clearance above the next
  approach point, down to it: three joint moves, the points above found by the IK along the tool
  axis in each path's own branch;
- ``plane``: the same through the cell's safe plane: up the tool axis until the TCP reaches the
  plane's height (world z), across, and down (for a tool pointing down or sideways-down);
- ``planned``: a collision-free joint-space plan with OMPL's RRT-Connect within the joint limits,
  shortcut and smoothed by OMPL's path simplifier, then checked by the dense sweep above (at a
  finer step than the planner's own motion check); its waypoints become joint moves.

A link that none of them clears is named with where it is blocked (the leg, how far along it,
the colliding pair).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cadpath.checks import FloatArray

#: The most any point of the arm moves between two checked configurations of a joint move [m].
SWEEP = 0.002
#: The planner's own motion check, as a multiple of SWEEP (the result is then checked at SWEEP,
#: and planned again at half the step when that finds a collision the planner stepped over).
PLANNER_SWEEP = 10.0
#: Time the planner may take per attempt [s].
PLAN_TIME = 2.0
STRATEGIES = ("auto", "joint", "retract", "plane", "planned")
_SEEDED = False


@dataclass(frozen=True, eq=False)
class Link:
    """A linking move: joint waypoints from one path to the next (or from or to home)."""

    strategy: str
    """The strategy that cleared it ("joint", "retract", "planned"), or "" when none did."""
    waypoints: FloatArray
    """Joint positions (K, 6) [rad], the first where the robot is, the last where it goes."""
    clear: bool
    blocked: str = ""
    """Where a strategy that failed was blocked (each tried, in order)."""
    planning_s: float = 0.0
    """Planning and checking time [s]."""
    tried: tuple[str, ...] = field(default_factory=tuple)

    @property
    def inner(self) -> FloatArray:
        """The waypoints between the ends (what a program writes as extra joint moves)."""
        return self.waypoints[1:-1]


def reach_bound(robot: Any) -> float:
    """R of the module docstring: a bound on any arm point's distance from any joint axis [m]."""
    return float(robot.spec.reach + np.linalg.norm(robot.tcp[:3, 3]) + 0.15)


def sweep(waypoints: FloatArray, radius: float, step: float = SWEEP) -> tuple[FloatArray, FloatArray]:
    """The configurations that check the joint moves through ``waypoints`` (K, 6): (M, 6), and
    each one's leg index plus the fraction along it (M,)."""
    qs, where = [waypoints[:1]], [np.zeros(1)]
    for k in range(len(waypoints) - 1):
        a, b = waypoints[k], waypoints[k + 1]
        n = max(1, int(np.ceil(radius * float(np.sum(np.abs(b - a))) / step)))
        u = np.arange(1, n + 1) / n
        qs.append(a + u[:, None] * (b - a))
        where.append(k + u)
    return np.vstack(qs), np.concatenate(where)


def first_collision(robot: Any, checker: Any, waypoints: FloatArray, step: float = SWEEP) -> str:
    """Where the joint moves through ``waypoints`` first collide ("" when they do not), checked
    densely (see the module docstring)."""
    qs, where = sweep(np.asarray(waypoints, dtype=np.float64), reach_bound(robot), step)
    lower, upper = robot.lower, robot.upper
    outside = np.flatnonzero(np.any((qs < lower - 1e-9) | (qs > upper + 1e-9), axis=1))
    hits = np.flatnonzero(checker.colliding(qs)) if checker is not None else np.zeros(0, dtype=int)
    firsts = [int(outside[0])] if len(outside) else []
    firsts += [int(hits[0])] if len(hits) else []
    if not firsts:
        return ""
    i = min(firsts)
    leg, frac = int(where[i]), float(where[i] % 1.0)
    if len(outside) and i == outside[0]:
        return f"joint move {leg + 1} leaves the joint limits {frac:.0%} along"
    return f"joint move {leg + 1} collides {frac:.0%} along ({checker.first_pair(qs[i])})"


def _line_joints(
    robot: Any, pose: FloatArray, distance: float, q_at: FloatArray, checker: Any
) -> tuple[FloatArray, str]:
    """Joints along the straight move from ``pose`` up its tool axis by ``distance`` (1 mm steps),
    from ``q_at``; and what blocks it ("" when clear)."""
    from cadpath.path.poses import approach_line
    from cadpath.path.targets import Targets
    from cadpath.reach import check_reachability

    poses = np.concatenate([pose[None], approach_line(pose, distance, 0.001)])
    s = np.linalg.norm(poses[:, :3, 3] - pose[:3, 3], axis=1)
    report = check_reachability(
        robot, Targets(poses, s, np.zeros(len(s), dtype=np.int64)), q_start=q_at, cell=checker,
        collisions=checker is not None,
    )  # fmt: skip
    if not report.ok.all():
        k = int(report.failing[0])
        return np.asarray(report.q), f"the clearance move is blocked {s[k] * 1e3:.0f} mm up ({report.reason[k]})"
    return np.asarray(report.q), ""


def _planned(
    robot: Any, checker: Any, q0: FloatArray, q1: FloatArray, seconds: float, sweep_factor: float
) -> tuple[FloatArray | None, str]:
    """An RRT-Connect plan from q0 to q1 in joint space, simplified, or None and why."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for j in range(6):
        bounds.setLow(j, float(robot.lower[j]))
        bounds.setHigh(j, float(robot.upper[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)

    def valid(state: Any) -> bool:
        return checker is None or not checker.touches(np.array([state[j] for j in range(6)]))

    setup.setStateValidityChecker(valid)
    info = setup.getSpaceInformation()
    # the planner checks its edges at PLANNER_SWEEP x SWEEP of arm motion (a fraction of the space's extent)
    joint_step = sweep_factor * SWEEP / reach_bound(robot) / np.sqrt(6.0)
    info.setStateValidityCheckingResolution(float(joint_step / space.getMaximumExtent()))
    start, goal = space.allocState(), space.allocState()
    for j in range(6):
        start[j], goal[j] = float(q0[j]), float(q1[j])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(og.RRTConnect(info))
    if not setup.solve(seconds) or not setup.haveExactSolutionPath():
        return None, f"RRT-Connect found no collision-free joint path in {seconds:g} s"
    setup.simplifySolution(min(0.25, seconds))
    path = setup.getSolutionPath()
    pts = np.array([[path.getState(k)[j] for j in range(6)] for k in range(path.getStateCount())])
    pts[0], pts[-1] = q0, q1
    return pts, ""


def _to_plane(pose: FloatArray, height: float) -> float | None:
    """How far back along its tool axis the TCP at ``pose`` reaches the height ``height`` [m]
    (0 when above it already), or None when that axis does not rise (a tool pointing up or flat)."""
    rise = -float(pose[2, 2])  # the way back along the tool z, its world z per metre
    gap = height - float(pose[2, 3])
    if gap <= 0:
        return 0.001
    if rise < 0.2:
        return None
    return gap / rise


def plan_link(
    robot: Any,
    checker: Any,
    q_from: FloatArray,
    q_to: FloatArray,
    *,
    strategy: str = "auto",
    pose_from: FloatArray | None = None,
    pose_to: FloatArray | None = None,
    clearance: float = 0.05,
    plane: float | None = None,
    seconds: float = PLAN_TIME,
    seed: int = 1,
) -> Link:
    """The linking move from joints ``q_from`` to ``q_to`` (see the module docstring).
    ``pose_from`` / ``pose_to``: the tool poses there (world), for ``retract`` and ``plane``;
    ``clearance``: the retract's distance [m]; ``plane``: the safe plane's height [m, world z]."""
    from cadpath.errors import GeometryError

    if strategy not in STRATEGIES:
        raise GeometryError(f"a link's strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    started = time.perf_counter()
    q0, q1 = np.asarray(q_from, dtype=np.float64), np.asarray(q_to, dtype=np.float64)
    order = (
        ("joint", "retract", *(("plane",) if plane is not None else ()), "planned")
        if strategy == "auto"
        else (strategy,)
    )
    why: list[str] = []
    for name in order:
        if name == "joint":
            pts = np.stack([q0, q1])
            blocked = first_collision(robot, checker, pts)
        elif name in ("retract", "plane"):
            if pose_from is None or pose_to is None:
                why.append(f"{name}: no tool poses given")
                continue
            if name == "plane":
                if plane is None:
                    why.append("plane: the program has no safe plane")
                    continue
                d0, d1 = _to_plane(pose_from, plane), _to_plane(pose_to, plane)
                if d0 is None or d1 is None:
                    why.append("plane: the tool does not point down at the safe plane (no way up its axis)")
                    continue
            else:
                d0 = d1 = clearance
            up, blocked = _line_joints(robot, pose_from, d0, q0, checker)
            if not blocked:
                down, blocked = _line_joints(robot, pose_to, d1, q1, checker)
            if not blocked:  # joint moves up, across and down, in the branches of the two paths
                pts = np.stack([q0, up[-1], down[-1], q1])
                blocked = first_collision(robot, checker, pts)
        else:
            from ompl import util as ou

            global _SEEDED
            if not _SEEDED:  # OMPL takes a seed once per process, before it first samples
                ou.RNG.setSeed(seed)
                _SEEDED = True
            factor = PLANNER_SWEEP
            for _ in range(3):  # checked again at SWEEP; a miss between the planner's checks: plan finer
                found, blocked = _planned(robot, checker, q0, q1, seconds, factor)
                if found is None:
                    break
                blocked = first_collision(robot, checker, found)
                pts = found
                if not blocked:
                    break
                factor /= 2.0
        if not blocked:
            return Link(
                name, pts, True, "; ".join(why), time.perf_counter() - started, (*[w.split(":")[0] for w in why], name)
            )
        why.append(f"{name}: {blocked}")
    return Link("", np.stack([q0, q1]), False, "; ".join(why), time.perf_counter() - started, tuple(order))


__all__ = ["PLANNER_SWEEP", "STRATEGIES", "SWEEP", "Link", "first_collision", "plan_link", "reach_bound", "sweep"]
