"""The cycle time of a program as the controller runs it: its blended motion, its exact stops and
its joint moves, under the arm's limits.

The moves are grouped into *runs*: Cartesian moves the controller blends into one another (each
ending in a blend radius, zone, ``C_DIS`` or CNT), ended by an exact stop (``fine``, no blend, CNT0)
or a joint move. Each run is the blended TCP trajectory of :func:`cadpath.programs.motion.trajectory`
(its corners cut, arcs on their circles), timed rest to rest by the path timing
(:func:`cadpath.timing.plan.plan_timing`: time-optimal under the joint velocity and acceleration
limits, the TCP speed and the TCP acceleration) through the joints of the checked IK of every
point. A run is timed at the lowest speed its moves program (the programs cadpath writes give one
speed to a whole path; a run whose speeds differ is named so). Joint moves are timed as the
program's language commands them (:class:`cadpath.timing.cycle.JointMoves`).

Approximations (named in :data:`MODEL`): the tool's orientation along a blend follows its move's
(the controllers also blend it); the controllers' own look-ahead may be slower than the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray
from cadpath.programs.motion import trajectory
from cadpath.programs.moves import Program, ProgramMove

#: How the cycle time is modelled, in one line (shown beside the figure).
MODEL = (
    "blended runs timed rest to rest along the executed motion (joint and TCP limits), exact stops at fine points, "
    "joint moves as the program commands them"
)

#: The spacing of the points a run is timed through [m].
STEP = 0.0005


@dataclass(frozen=True, eq=False)
class ProgramTime:
    """A program's cycle time as its controller runs it (a frozen result)."""

    parts: tuple[tuple[str, float], ...]
    """``(what, seconds)`` in program order: each joint move and each blended run."""
    stops: int
    """Exact stops between Cartesian moves (each run ends in one)."""
    notes: tuple[str, ...] = ()
    """What the timing could not follow exactly (a run with differing speeds, unreachable points)."""

    @property
    def total(self) -> float:
        return float(sum(t for _, t in self.parts))

    def summary(self) -> str:
        lines = [f"cycle time as the controller runs it {self.total:.3f} s ({self.stops} exact stops)"]
        lines += [f"  {what:<40} {t:8.3f} s" for what, t in self.parts]
        return "\n".join(lines + [f"  note: {n}" for n in self.notes])


def _same_config(a: Any, b: Any) -> bool:
    """Configuration data compared as written (a TP CONFIG string or its parts, confdata, Status/Turn)."""
    return ", ".join(map(str, a)) == ", ".join(map(str, b))


def _runs(program: Program) -> list[tuple[str, list[int]]]:
    """The program's moves as ("joint", [i]) and ("run", [i, j, ...]) in order."""
    out: list[tuple[str, list[int]]] = []
    current: list[int] = []
    for i, m in enumerate(program.moves):
        if m.kind == "joint":
            if current:
                out.append(("run", current))
                current = []
            out.append(("joint", [i]))
            continue
        current.append(i)
        if m.blend <= 0:
            out.append(("run", current))
            current = []
    if current:
        out.append(("run", current))
    return out


def _even(points: FloatArray, step: float) -> FloatArray:
    """The trajectory resampled at even arc-length steps of at most ``step`` (its blend joins leave
    points a few nanometres apart, which a spline through the joints would turn into spikes)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    if s[-1] <= 0:
        return points[:1]
    even = np.linspace(0.0, s[-1], max(2, int(np.ceil(s[-1] / step)) + 1))
    return np.column_stack([np.interp(even, s, points[:, k]) for k in range(3)])


def _oriented(points: FloatArray, ends: list[FloatArray]) -> FloatArray:
    """Poses along a run's trajectory: the orientation a cubic rotation spline (scipy's
    ``RotationSpline``, smooth in angular rate) through the tool's orientation at the run's start
    and at each move's end, keyed at the arc length where the trajectory passes nearest to that end
    (the middle of a blend). A piecewise Slerp would turn the tool's rate at every corner, which a
    dense timing reads as a joint acceleration spike."""
    from scipy.spatial.transform import Rotation, RotationSpline

    seg = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    keys: list[float] = []
    rots: list[FloatArray] = []
    for end in ends:
        k = int(np.argmin(np.linalg.norm(points - end[:3, 3], axis=1)))
        at = seg[k] if not keys else max(seg[k], keys[-1])
        if keys and at - keys[-1] < 1e-9:  # two ends at one place: the later one
            rots[-1] = end[:3, :3]
            continue
        keys.append(at)
        rots.append(end[:3, :3])
    poses = np.tile(np.eye(4), (len(points), 1, 1))
    poses[:, :3, 3] = points
    if len(keys) < 2:
        poses[:, :3, :3] = rots[0] if rots else np.eye(3)
        return poses
    keys[0], keys[-1] = 0.0, max(keys[-1], seg[-1])
    spline = RotationSpline(np.asarray(keys), Rotation.from_matrix(np.stack(rots)))
    poses[:, :3, :3] = spline(np.clip(seg, keys[0], keys[-1])).as_matrix()
    return poses


def program_time(
    project: Any,
    program: Program,
    *,
    accel: float = 0.5,
    joint_moves: Any = None,
    home: Any = None,
    step: float = STEP,
    default_speed: float = 0.25,
) -> ProgramTime:
    """The cycle time of ``program`` (read back, poses in the controller's frame) on the arm of
    ``project`` (see the module docstring).

    Args:
        accel: the TCP's acceleration along the Cartesian moves [m/s^2].
        joint_moves: how the program commands its joint moves (:class:`cadpath.timing.cycle.JointMoves`);
            None: its language's model with the default joint speed.
        home: the joints (6,) [rad, the model's] the program starts from; None: its first joint
            move's, or the IK of its first pose.
        default_speed: the TCP speed [m/s] of a move that programs none.

    Raises:
        TimingError: a program with no moves, or a point the arm cannot reach on the way.
    """
    from cadpath.path.targets import Targets
    from cadpath.reach import check_reachability
    from cadpath.robot.controller import controller_base
    from cadpath.robot.models import model_joints
    from cadpath.timing.cycle import JOINT_MOVE_MODELS, JointMoves, programmed_joint_move_time
    from cadpath.timing.limits import default_limits
    from cadpath.timing.plan import TimingError, plan_timing

    if not program.moves:
        raise TimingError("the program has no moves to time")
    robot = project.robot()
    ctrl = controller_base(np.asarray(project.doc.robot.base, dtype=np.float64), project.doc.robot.model)
    jm = joint_moves or JointMoves(
        program.language if program.language in JOINT_MOVE_MODELS else "optimal",
        max_tcp_speed=robot.spec.max_tcp_speed,
    )
    vmax, amax = default_limits(robot)
    parts: list[tuple[str, float]] = []
    notes: list[str] = []
    stops = 0

    def solve(pose_ctrl: FloatArray, q_near: FloatArray | None, line: int, config: tuple = ()) -> FloatArray:
        world = ctrl @ pose_ctrl
        if config:  # the branch the program's configuration data names, as the controller takes it
            from cadpath.robot.configuration import configuration

            candidates, valid = robot.ik(world[None])
            for b in range(candidates.shape[1]):
                if valid[0, b] and _same_config(configuration(robot.spec, candidates[0, b]), config):
                    return np.asarray(candidates[0, b])
        one = Targets(world[None], np.zeros(1), np.zeros(1, dtype=np.int64))
        report = check_reachability(robot, one, q_start=q_near, collisions=False)
        if not report.ok.all():
            raise TimingError(f"line {line}: the arm cannot reach this move's pose ({report.reason[0]})")
        return np.asarray(report.q[0])

    def joints_of(m: ProgramMove, q_near: FloatArray | None) -> FloatArray:
        if m.joints is not None:
            return np.asarray(model_joints(robot.spec, np.asarray(m.joints)))
        assert m.pose is not None
        return solve(np.asarray(m.pose), q_near, m.line, tuple(m.config))

    q: FloatArray | None = None if home is None else np.asarray(home, dtype=np.float64)
    pose: FloatArray | None = None  # where the TCP is, in the controller's frame
    for kind, idx in _runs(program):
        if kind == "joint":
            m = program.moves[idx[0]]
            q_to = joints_of(m, q)
            if q is not None:
                parts.append((f"joint move, line {m.line}", programmed_joint_move_time(robot, q, q_to, jm, vmax, amax)))
            q = q_to
            pose = np.linalg.inv(ctrl) @ np.asarray(robot.fk(q[None])[0])
            continue
        first = program.moves[idx[0]]
        if pose is None:  # the program starts with a Cartesian move: at its end
            assert first.pose is not None
            pose = np.asarray(first.pose)
            q = solve(pose, q, first.line, tuple(first.config))
            idx = idx[1:]
            if not idx:
                continue
        start = ProgramMove("joint", 0, pose=pose)
        sub = Program(program.language, program.name, (start, *(program.moves[i] for i in idx)))
        traj = trajectory(sub, step=step)
        points = _even(traj.points, step)
        lines = f"lines {program.moves[idx[0]].line}-{program.moves[idx[-1]].line}"
        speeds = {program.moves[i].speed or default_speed for i in idx}
        speed = min(speeds)
        if len(speeds) > 1:
            notes.append(
                f"{lines}: speeds {', '.join(f'{v * 1e3:g}' for v in sorted(speeds))} mm/s, timed at the lowest"
            )
        if len(points) >= 2:
            poses = ctrl @ _oriented(points, [pose, *(np.asarray(program.moves[i].pose) for i in idx)])
            s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
            targets = Targets(poses, s, np.zeros(len(s), dtype=np.int64))
            report = check_reachability(robot, targets, q_start=q, collisions=False)
            if not report.ok.all():
                k = int(report.failing[0])
                raise TimingError(
                    f"{lines}: the executed motion leaves the arm's reach {s[k] * 1e3:.1f} mm in ({report.reason[k]})"
                )
            timing = plan_timing(robot, targets, speed=speed, accel=accel, report=report)
            parts.append((f"{len(idx)} move{'s' if len(idx) > 1 else ''}, {lines}", timing.duration))
            q = np.asarray(report.q[-1])
        stops += 1
        pose = np.asarray(program.moves[idx[-1]].pose)
    return ProgramTime(tuple(parts), stops, tuple(notes))


__all__ = ["MODEL", "ProgramTime", "program_time"]
