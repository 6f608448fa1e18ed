"""Reachability of a path's targets by a robot: IK branch choice, limits, singularity, jumps, collisions."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath import tolerances as tol
from cadpath.budget import MAX_CHECK_TARGETS, refuse_over
from cadpath.checks import FloatArray, as_array
from cadpath.errors import GeometryError
from cadpath.path.poses import check_poses
from cadpath.path.targets import Targets
from cadpath.reach.collision import CollisionChecker
from cadpath.reach.memo import ReachMemo
from cadpath.reach.report import ReachOptions, ReachReport
from cadpath.robot.robot import IKSolution, Robot
from cadpath.robot.structure import SINGULARITIES, branch_signs, wrap

_TWO_PI = 2.0 * np.pi
#: Targets of a branch's run unwrapped at a time (bounds the temporaries of a long run).
_RUN_BLOCK = 8192
_CONFIG_KEYS = ("shoulder", "wrist", "elbow")


def allowed_branches(config: Mapping[str, int] | None) -> NDArray[np.bool_]:
    """Mask (8,) of the IK branches matching a pinned configuration, e.g. ``{"elbow": +1}``."""
    mask = np.ones(8, dtype=bool)
    if not config:
        return mask
    for key, value in config.items():
        if key not in _CONFIG_KEYS or value not in (1, -1):
            raise GeometryError(f"config must map {', '.join(_CONFIG_KEYS)} to +1 or -1, got {key!r}: {value!r}")
    for b in range(8):
        signs = dict(zip(_CONFIG_KEYS, branch_signs(b), strict=True))
        mask[b] = all(signs[k] == v for k, v in config.items())
    return mask


def _nearest_within(q: FloatArray, ref: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """Per joint, the representative of ``q`` (6,) modulo 2 pi within limits nearest ``ref`` (6,)."""
    cands = q + _TWO_PI * np.array([[-2.0], [-1.0], [0.0], [1.0], [2.0]])
    inside = (cands >= lower) & (cands <= upper)
    cost = np.where(inside, np.abs(cands - ref), np.inf)
    best = np.argmin(cost, axis=0)
    return np.where(np.isfinite(cost.min(axis=0)), cands[best, np.arange(6)], q)


class _Chooser:
    """Greedy branch choice: stay on a branch while it is valid and continuous; switch when forced."""

    def __init__(
        self,
        q: FloatArray,
        valid: NDArray[np.bool_],
        robot: Robot,
        options: ReachOptions,
        collides: Callable[[FloatArray], NDArray[np.bool_]] | None = None,
    ) -> None:
        self.q, self.valid, self.robot, self.options = q, valid, robot, options
        self.collides = collides

    def _first_invalid(self, i: int, b: int) -> int:
        col = self.valid[i:, b]
        stop = int(np.argmin(col))
        return len(self.valid) if col[stop] else i + stop

    def _pick(self, i: int, prev: FloatArray | None, exclude: int = -1) -> int:
        cands = [int(b) for b in np.flatnonzero(self.valid[i]) if b != exclude]
        if not cands:
            return -1
        if prev is None:  # free of collision, then valid longest, then the best conditioned
            manip = self.robot.manipulability(self.q[i, cands])
            free = ~self.collides(self.q[i, cands]) if self.collides is not None else np.ones(len(cands), dtype=bool)
            score = {b: (bool(free[k]), self._first_invalid(i, b), float(manip[k])) for k, b in enumerate(cands)}
            return max(cands, key=lambda b: score[b])
        dist = [float(np.max(np.abs(wrap(self.q[i, b] - prev)))) for b in cands]
        return cands[int(np.argmin(dist))]

    def _follow(
        self, i: int, j: int, cur: int, prev: FloatArray | None, out: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> tuple[int, int]:
        """Write branch ``cur`` from target i to j (its first invalid target) into ``out``, joint
        angles unwrapped along the way; at the run's first jump above the step limit, stop there
        when another branch continues with a smaller jump. Returns the end and the new branch
        (-1: none).

        Works in blocks of :data:`_RUN_BLOCK` targets (the sums carried from block to block, so
        the result is the one of a single pass to the bit).
        """
        q = self.q
        if prev is None:
            start = q[i, cur]
        elif self.robot.spec.j23_coupling:  # the limits hold for the controller's joints
            near = _nearest_within(self.robot.to_controller(q[i, cur]), self.robot.to_controller(prev), lower, upper)
            start = self.robot.from_controller(near)
        else:
            start = _nearest_within(q[i, cur], prev, lower, upper)
        out[i] = start + 0.0  # as start + the empty sum
        carry = np.zeros((1, 6))  # the running sum of the wrapped steps (0 at the run's start)
        first_jump = True
        a = i + 1
        while a < j:
            b = min(j, a + _RUN_BLOCK)
            diffs = wrap(q[a:b, cur] - q[a - 1 : b - 1, cur])
            sums = np.cumsum(np.concatenate([carry, diffs]), axis=0)[1:]
            out[a:b] = start + sums
            if first_jump:
                big = np.flatnonzero(np.max(np.abs(diffs), axis=1) > self.options.max_joint_step)
                if big.size:  # a jump inside the run: is another branch continuous there?
                    first_jump = False
                    t = a + int(big[0])
                    other = self._pick(t, out[t - 1], exclude=cur)
                    if other >= 0 and np.max(np.abs(wrap(q[t, other] - out[t - 1]))) < np.max(np.abs(diffs[big[0]])):
                        return t, other
            carry = sums[-1:]
            a = b
        return j, -1

    def run(self, q_start: FloatArray | None) -> tuple[FloatArray, NDArray[np.int64]]:
        n = len(self.q)
        lower, upper = self.robot.lower, self.robot.upper
        out = np.zeros((n, 6))
        branch = np.full(n, -1, dtype=np.int64)
        prev, cur, i = q_start, -1, 0
        while i < n:
            if cur < 0 or not self.valid[i, cur]:
                cur = self._pick(i, prev)
            if cur < 0:
                out[i] = prev if prev is not None else 0.0
                i += 1
                continue
            j = self._first_invalid(i, cur)
            j, switch = self._follow(i, j, cur, prev, out, lower, upper)
            branch[i:j] = cur
            prev = out[j - 1]
            i = j
            if switch >= 0:
                cur = switch
        return out, branch


def check_reachability(
    robot: Robot,
    targets: Targets | Any,
    *,
    q_start: Any = None,
    cell: Mapping[str, Any] | CollisionChecker | None = None,
    collisions: bool = True,
    config: Mapping[str, int] | None = None,
    options: ReachOptions | None = None,
    branches: Any = None,
    explain: bool = True,
    solution: IKSolution | None = None,
    memo: ReachMemo | None = None,
) -> ReachReport:
    """Check that a robot can follow a path's targets, target by target, with reasons.

    One IK branch is chosen per target so that the joint path is continuous: the branch stays the
    same unless it becomes invalid or another branch continues without the jump. ``config`` pins
    the shoulder, wrist and elbow signs (see :func:`~cadpath.robot.structure.branch_signs`).

    Args:
        robot: the placed robot (base and TCP included).
        targets: :class:`~cadpath.path.targets.Targets`, or tool poses ``T_world_tool`` (N, 4, 4).
        q_start: joint angles (6,) [rad] the robot starts from; the first target's branch is then
            the one nearest to it.
        cell: cell part meshes in the world frame ``{name: trimesh.Trimesh}``, or a prepared
            :class:`~cadpath.reach.collision.CollisionChecker` (reuse it across calls).
        collisions: check self-collision (SRDF pairs) and, with ``cell``, robot and tool against it.
        config: pinned configuration, e.g. ``{"elbow": +1, "wrist": -1}``.
        options: thresholds (:class:`~cadpath.reach.report.ReachOptions`).
        branches: the IK branch (0 to 7) to take at each target, shape (N,), e.g. an optimiser's
            choice; -1 leaves a target's choice free. None: chosen here.
        explain: say why each unreachable target is out of reach (``detail``); a search that
            only counts (base placement) leaves it out: the verdicts are the same.
        solution: the targets' IK when already solved without a hint, e.g. one part of
            :meth:`~cadpath.robot.Robot.solve_ik_from_bases` (a search over placements); the
            rest of the check uses only the robot's joints, limits and singularities.
        memo: the last check of these targets (:class:`~cadpath.reach.memo.ReachMemo`), by the
            same robot and checker: the IK of unchanged blocks and the collision verdicts of
            unchanged joint angles are taken from it (the same report), and it then holds this one.

    Returns:
        :class:`~cadpath.reach.report.ReachReport`. Unreachable targets are results, not errors.
    """
    opts = options or ReachOptions()
    poses = targets.poses if isinstance(targets, Targets) else check_poses(targets, "targets")
    refuse_over("targets to check", len(poses), MAX_CHECK_TARGETS, "check the path in parts, or with a larger step")
    start = None if q_start is None else as_array(q_start, "q_start", (6,))
    mask = allowed_branches(config)
    if solution is not None:
        if len(solution.q) != len(poses) or start is not None:
            raise GeometryError(
                f"a given IK solution must hold the {len(poses)} targets' branches and be used without "
                f"q_start, got {len(solution.q)} targets"
            )
        sol = solution
    elif memo is not None:
        sol = memo.ik(robot, poses, None if start is None else float(start[5]))
    else:
        sol = robot.solve_ik(poses, q6_hint=None if start is None else float(start[5]))
    valid = sol.valid & mask
    if branches is not None:
        chosen = np.asarray(branches)
        if chosen.shape != (len(poses),) or chosen.dtype.kind not in "iu" or np.any((chosen < -1) | (chosen > 7)):
            raise GeometryError(
                f"branches must be one IK branch (0 to 7, or -1 for free) per target, shape ({len(poses)},), "
                f"got shape {chosen.shape}"
            )
        valid &= (chosen[:, None] < 0) | (chosen[:, None] == np.arange(8)[None, :])
    any_solved = np.asarray(np.any(sol.solved, axis=1))
    in_limits = np.asarray(np.any(sol.valid, axis=1))
    q_all = sol.q
    del sol  # only the branches' joint angles are needed from here: memory near the result's
    n = len(poses)
    checker = None
    if collisions and n:
        checker = cell if isinstance(cell, CollisionChecker) else CollisionChecker(robot, cell)
    q, branch = _Chooser(q_all, valid, robot, opts, checker.colliding if checker else None).run(start)
    del q_all, valid
    has = branch >= 0

    margin = robot.limit_margin(q)
    manip = robot.manipulability(q)
    measures = robot.singularity_ratios(q, opts)
    kind = np.argmin(measures, axis=0)
    ratio = measures[kind, np.arange(n)]
    prev = np.vstack([start if start is not None else q[:1], q[:-1]]) if n else np.zeros((0, 6))
    step = np.max(np.abs(q - prev), axis=1) if n else np.zeros(0)

    pair = np.full(n, "", dtype=object)
    depth = np.zeros(n)
    checked = collisions
    if checker is not None:
        known = memo.known(checker, q) if memo is not None else np.zeros(n, dtype=bool)
        if known.any():  # the last check's verdicts where the joint angles are the same
            same = np.flatnonzero(known)
            assert memo is not None and memo.pair is not None and memo.depth is not None
            pair[same], depth[same] = memo.pair[same], memo.depth[same]
        idx = np.flatnonzero(has & ~known)
        # in blocks: the link poses of a block at a time
        hit = np.concatenate(
            [
                idx[a : a + _RUN_BLOCK][checker.colliding(q[idx[a : a + _RUN_BLOCK]])]
                for a in range(0, len(idx), _RUN_BLOCK)
            ]
            or [np.zeros(0, dtype=np.int64)]
        )
        for k in hit:
            tip = checker.tip_inside(q[k])
            depth[k] = (tip[1] or 0.0) if tip is not None else 0.0
            pair[k] = checker.first_pair(q[k], tip) or "collision"

        if memo is not None:
            memo.keep_collisions(checker, q, has, pair, depth)
    reason = np.full(n, "ok", dtype=object)
    detail = np.full(n, "", dtype=object)
    for k in np.flatnonzero(~has):
        if not any_solved[k]:
            reason[k] = "unreachable"
            detail[k] = robot.explain(poses[k]) if explain else ""
        elif not in_limits[k]:
            reason[k] = "joint_limit"
            detail[k] = "every IK solution has a joint outside its limits"
        else:
            reason[k] = "unreachable"
            detail[k] = f"reachable only in configurations other than the pinned {dict(config or {})}"
    names = SINGULARITIES
    todo = has.copy()
    for k in np.flatnonzero(todo & (margin < -tol.JOINT_LIMIT)):
        j = int(np.argmin(robot.limit_distances(q[k])))
        reason[k], detail[k] = (
            "joint_limit",
            f"joint {j + 1} would pass its limit by {-margin[k]:.4f} rad following the path",
        )
    todo &= reason == "ok"
    for k in np.flatnonzero(todo & (ratio < 1.0)):
        reason[k], detail[k] = (
            "singular",
            f"near the {names[kind[k]]} singularity (measure {ratio[k]:.3f} of its threshold)",
        )
    todo &= reason == "ok"
    for k in np.flatnonzero(todo & (pair != "")):
        hint = "; projecting the targets onto the surface (projection 'axis') puts the tool tip on it"
        reason[k], detail[k] = "collision", pair[k] + (hint if pair[k].startswith("tool tip") else "")
    todo &= reason == "ok"
    for k in np.flatnonzero(todo & (step > opts.max_joint_step)):
        j = int(np.argmax(np.abs(q[k] - prev[k])))
        reason[k], detail[k] = (
            "jump",
            f"joint {j + 1} moves {step[k]:.3f} rad from the previous target (limit {opts.max_joint_step} rad)",
        )
    ok = reason == "ok"
    return ReachReport(
        ok=ok,
        q=q,
        reason=reason.astype(str),
        detail=detail.astype(str),
        branch=branch,
        limit_margin=margin,
        manipulability=manip,
        singularity=np.array(names)[kind] if n else np.zeros(0, dtype=str),
        singularity_ratio=ratio,
        joint_step=step,
        collision=pair.astype(str),
        options=opts,
        checked_collisions=checked,
        tip_depth=depth if checker is not None else None,
    )
