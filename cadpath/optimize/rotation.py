"""The best tool rotation about its own axis at every target: a dynamic programme (Viterbi) over
targets x sampled angles x the 8 closed-form IK branches.

A state (target i, angle a, branch b) is allowed when the branch solves the rotated pose, is
within the joint limits, away from the singularities (the report's thresholds) and, with
collisions, free of them. A transition from target i to i + 1 is allowed when no joint moves more
than the report's jump threshold and the angle changes by at most ``max_angle_step``; it costs the
joint motion plus the angle change, and each state costs by how close it is to a singularity. The
optimum over the sampled grid is exact (every state and allowed transition is weighed).
Collisions are checked lazily: the optimum is checked, its colliding states are forbidden and the
search runs again, until the optimum is free of collisions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.budget import MAX_SEARCH_STATES, refuse_over
from cadpath.checks import FloatArray
from cadpath.errors import GeometryError
from cadpath.optimize.viterbi import viterbi
from cadpath.path.poses import rotate_about_tool_z
from cadpath.path.targets import Targets, as_targets
from cadpath.reach.check import check_reachability
from cadpath.reach.report import ReachOptions


@dataclass(frozen=True)
class RotationWeights:
    """Weights of the path cost."""

    joint: float = 1.0
    """Per radian of joint motion between neighbouring targets (summed over the joints)."""
    angle: float = 0.2
    """Per radian of tool rotation change between neighbouring targets."""
    singular: float = 0.05
    """Per target, times 1 / (singularity measure over its threshold): away from singularities."""
    authored: float = 0.02
    """Per target, per radian of rotation away from the authored orientation: no turn without need."""


@dataclass(frozen=True, eq=False)
class RotationResult:
    """The optimised rotations and what they give."""

    angles_deg: FloatArray
    """Rotation of each target about its own tool z [deg], shape (N,)."""
    targets: Targets
    """The rotated targets (positions and tool axes unchanged)."""
    report: Any
    """:class:`~cadpath.reach.ReachReport` of the rotated targets on the optimum's own IK branches
    (its ``q`` is the joint path the search chose, and the export writes)."""
    cost: float
    """The path cost of the optimum (inf when no sequence exists)."""
    feasible: bool
    """A sequence through every target exists on the grid."""
    blocking: tuple[int, ...] = ()
    """Targets where every sequence ends (when not feasible)."""
    why: dict[int, str] = field(default_factory=dict)
    """For blocking targets: why no state there continues the path."""
    grid_deg: FloatArray = field(default_factory=lambda: np.zeros(0))
    """The sampled angles [deg], shape (K,)."""
    state_ok: NDArray[np.bool_] | None = None
    """Which (target, angle) has an allowed branch, shape (N, K): the optimisation map."""


def rotation_keys(s: FloatArray, angles_deg: FloatArray, tolerance_deg: float = 0.01) -> list[list[float]]:
    """Angles along a path as few ``[s [m], angle [deg]]`` keys whose linear interpolation in arc
    length gives every target's angle within ``tolerance_deg`` (stored in the project document)."""
    keep = [0]
    for i in range(1, len(s) - 1):
        a = keep[-1]
        span = slice(a, i + 2)
        line = np.interp(s[span], [s[a], s[i + 1]], [angles_deg[a], angles_deg[i + 1]])
        if np.max(np.abs(line - angles_deg[span])) > tolerance_deg:
            keep.append(i)
    keep.append(len(s) - 1)
    return [[float(s[i]), float(angles_deg[i])] for i in sorted(set(keep))]


def _measures(robot: Any, q: FloatArray, opts: ReachOptions) -> FloatArray:
    """The smallest singularity measure over its threshold per configuration, shape q.shape[:-1]."""
    return np.min(robot.singularity_ratios(q, opts), axis=0)


def optimize_tool_rotation(
    robot: Any,
    targets: Targets,
    *,
    range_deg: float = 180.0,
    step_deg: float = 5.0,
    cell: Mapping[str, Any] | Any = None,
    collisions: bool = True,
    options: ReachOptions | None = None,
    weights: RotationWeights | None = None,
    pinned: Mapping[int, float] | None = None,
    max_angle_step_deg: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> RotationResult:
    """The tool rotation about its own axis at every target that makes the path reachable at the
    least cost (see the module). Positions and tool axes are unchanged.

    Args:
        robot: the placed robot.
        targets: the path's targets.
        range_deg: angles from -range to +range [deg] (at most 180).
        step_deg: grid step [deg] (0.5 to 90).
        cell: cell meshes ``{name: mesh}`` or a :class:`~cadpath.reach.CollisionChecker`.
        collisions: check collisions of the optimum (and search again without colliding states).
        options: the report's thresholds (jump, singularities).
        weights: :class:`RotationWeights`.
        pinned: ``{target index: angle [deg]}`` fixed by the user (the nearest grid angle).
        max_angle_step_deg: largest rotation change between neighbours [deg]; default 2 grid steps.
        progress: called with the share of the search done (0 to 1) now and then; it may raise to
            stop the search (a cancel).

    Returns:
        :class:`RotationResult`; when no sequence exists, the best partial one and the blocking
        targets with the reason.
    """
    from cadpath.reach import CollisionChecker

    if not (0.0 <= range_deg <= 180.0):
        raise GeometryError(f"range_deg must be between 0 and 180 degrees, got {range_deg!r}")
    if not (0.5 <= step_deg <= 90.0):
        raise GeometryError(f"step_deg must be between 0.5 and 90 degrees, got {step_deg!r}")
    targets = as_targets(targets)
    opts = options or ReachOptions()
    w = weights or RotationWeights()
    n = len(targets)
    grid = np.arange(-range_deg, range_deg + 1e-9, step_deg)
    if range_deg >= 180.0 - 1e-9 and len(grid) > 1 and abs(grid[-1] - grid[0] - 360.0) < 1e-9:
        grid = grid[:-1]  # +180 is -180
    k = len(grid)
    refuse_over(
        "states of the rotation search (targets x angles x 8 branches)",
        8 * n * k,
        MAX_SEARCH_STATES,
        "use a larger angle step or a smaller range",
    )
    step_limit = np.radians(max_angle_step_deg if max_angle_step_deg is not None else 2 * step_deg) + 1e-12
    rad = np.radians(grid)
    poses = rotate_about_tool_z(np.repeat(targets.poses, k, axis=0), np.tile(rad, n))
    sol = robot.solve_ik_rigid(poses)  # the targets' poses turned about their own z: rigid
    q = sol.q.reshape(n, k, 8, 6)
    valid = sol.valid.reshape(n, k, 8)
    measure = np.zeros((n, k, 8))  # of the solved states only (the others are never weighed)
    measure[valid] = _measures(robot, q[valid], opts)
    valid &= measure >= 1.0
    if pinned:
        for i, angle in pinned.items():
            if not 0 <= int(i) < n:
                raise GeometryError(f"pinned target {i} is not a target of this path (0 to {n - 1})")
            keep = int(np.argmin(np.abs(((grid - angle) + 180.0) % 360.0 - 180.0)))
            mask = np.zeros(k, dtype=bool)
            mask[keep] = True
            valid[int(i)] &= mask[:, None]
    state_cost = w.singular / np.maximum(measure, 1e-9) + w.authored * np.abs(rad)[None, :, None]
    checker = None
    if collisions:
        checker = cell if isinstance(cell, CollisionChecker) else CollisionChecker(robot, cell)
        _forbid_arm_collisions(checker, q, valid)
    for _ in range(50):
        path, cost, reached = viterbi(q, valid, state_cost, rad, step_limit, opts.max_joint_step, w, progress)
        if path is None or checker is None:
            break
        ai, bi = path[:, 0], path[:, 1]
        hit = np.flatnonzero(checker.colliding(q[np.arange(n), ai, bi]))
        if not hit.size:
            break
        # check every allowed state of the colliding targets, in one batch (neighbouring targets
        # stay together, so the broad phase's chunks stay tight)
        t_idx, a_idx, b_idx = np.nonzero(valid[hit])
        t_idx = hit[t_idx]
        bad = checker.colliding(q[t_idx, a_idx, b_idx])
        valid[t_idx[bad], a_idx[bad], b_idx[bad]] = False
    state_ok = valid.any(axis=2)
    if path is None:
        block = int(reached)
        why = {
            block: _why_blocked(
                sol.valid.reshape(n, k, 8)[block], valid[block], block, bool(pinned and block in pinned)
            )
        }
        angles = np.zeros(n)
        chosen = np.full(n, -1, dtype=np.int64)
        best = _partial(q, valid, state_cost, rad, step_limit, opts.max_joint_step, w, block)
        if best is not None:
            angles[: len(best)] = rad[best[:, 0]]
            chosen[: len(best)] = best[:, 1]
            angles[len(best) :] = angles[len(best) - 1] if len(best) else 0.0
        feasible, cost = False, float("inf")
        blocking: tuple[int, ...] = (block,)
    else:
        angles = rad[path[:, 0]]
        chosen = path[:, 1]
        feasible, why = True, {}
        blocking = ()
    rotated = Targets(rotate_about_tool_z(targets.poses, angles), targets.s, targets.segment, targets.chord)
    # the optimum's own joint path: the branches it chose (unwrapped along the path)
    report = check_reachability(robot, rotated, cell=checker, collisions=collisions, options=opts, branches=chosen)
    return RotationResult(np.degrees(angles), rotated, report, float(cost), feasible, blocking, why, grid, state_ok)


#: Joints that agree this closely [rad] count as the same: the arm stands within a nanometre.
SAME_JOINTS = 1e-9


def _forbid_arm_collisions(checker: Any, q: FloatArray, valid: NDArray[np.bool_]) -> None:
    """Forbid (in ``valid``, in place) every state whose arm collides, checked once per target and
    branch where turning the tool about its axis moves only the last joint.

    Where the TCP is on the last joint's axis, a rotation about the tool axis changes the last
    joint alone, so the states of one (target, branch) share the verdict of every pair that does
    not move with it (:attr:`~cadpath.reach.CollisionChecker.arm_pairs`: the upper arm over the
    table, the tool cylinder over the part). Those are checked at one angle; the states whose
    first five joints differ from it by more than :data:`SAME_JOINTS` are checked one by one.
    Nothing is done when that would not save checks (a tool off the axis).
    """
    n = valid.shape[0]
    first = np.argmax(valid, axis=1)  # (N, 8): one allowed angle per target and branch
    lead = np.take_along_axis(q[..., :5], first[:, None, :, None], axis=1)  # (N, 1, 8, 5)
    same = np.all(np.abs(q[..., :5] - lead) <= SAME_JOINTS, axis=-1) & valid
    alone = valid & ~same
    groups = valid.any(axis=1)
    if int(groups.sum()) + int(alone.sum()) > valid.sum() // 4:
        return
    t_idx, b_idx = np.nonzero(groups)
    reps = q[t_idx, first[t_idx, b_idx], b_idx]
    bad = np.zeros((n, 8), dtype=bool)
    bad[t_idx, b_idx] = checker.colliding(reps, arm_only=True)
    valid &= ~(bad[:, None, :] & same)
    if alone.any():
        ti, ai, bi = np.nonzero(alone)
        hit = checker.colliding(q[ti, ai, bi], arm_only=True)
        valid[ti[hit], ai[hit], bi[hit]] = False


def _partial(
    q: FloatArray,
    valid: NDArray[np.bool_],
    state_cost: FloatArray,
    rad: FloatArray,
    step_limit: float,
    jump: float,
    w: RotationWeights,
    block: int,
) -> NDArray[np.int64] | None:
    """The best sequence up to (not including) the blocking target, or None."""
    if block <= 0:
        return None
    path, _, _ = viterbi(q[:block], valid[:block], state_cost[:block], rad, step_limit, jump, w)
    return path


def _why_blocked(solved: NDArray[np.bool_], allowed: NDArray[np.bool_], i: int, pinned: bool) -> str:
    if not solved.any():
        return f"target {i}: no rotation about the tool axis reaches it (out of reach or outside the joint limits)"
    if not allowed.any():
        if pinned:
            return f"target {i}: the pinned angle does not reach it (or is singular or collides there); move the pin"
        return f"target {i}: every rotation that reaches it is singular or collides"
    return (
        f"target {i}: its reachable rotations cannot be joined to the previous targets' without a joint jump "
        "or a larger rotation change between neighbours"
    )
