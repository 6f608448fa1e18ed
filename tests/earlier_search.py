"""The earlier code paths of the rotation search, written out as they were: the references the
faster ones are tested and benchmarked against."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray
from cadpath.errors import GeometryError
from cadpath.optimize.rotation import RotationWeights

_TWO_PI = 2.0 * np.pi
#: IK branches by their wrist sign (bit 1 of the branch index, see ``cadpath.robot.structure.branch_signs``).
_WRIST_GROUPS = (np.array([0, 1, 4, 5]), np.array([2, 3, 6, 7]))


def old_viterbi(
    q: FloatArray,
    valid: NDArray[np.bool_],
    state_cost: FloatArray,
    rad: FloatArray,
    step_limit: float,
    jump: float,
    w: RotationWeights,
    progress: Callable[[float], None] | None = None,
) -> tuple[NDArray[np.int64] | None, float, int]:
    """The cheapest allowed sequence ``(path (N, 2) of (angle, branch), cost, last target reached)``.

    Transitions are taken per angle offset (at most ``step_limit`` between neighbours) and per
    wrist sign (a wrist flip turns joints 4 and 6 by about pi, always a jump when the jump limit is
    below 2.5 rad), each a (K, 4 from, 4 to) block over the angles that are alive on both sides.
    """
    if jump >= 2.5:
        raise GeometryError(f"the jump threshold must be below 2.5 rad for this search, got {jump!r}")
    n, k = valid.shape[:2]
    full_circle = k > 1 and abs((rad[-1] - rad[0]) + (rad[1] - rad[0]) - 2 * np.pi) < 1e-9
    step = float(rad[1] - rad[0]) if k > 1 else 0.0
    offsets = np.array([0] if k == 1 else [d for d in range(-k + 1, k) if abs(d) * step <= step_limit])
    groups = np.stack(_WRIST_GROUPS)  # (2, 4) branch indices
    idx = np.arange(k)
    src = idx[None, :] - offsets[:, None]  # (D, K): the angle each target angle comes from
    src_ok = np.ones_like(src, dtype=bool) if full_circle else (src >= 0) & (src < k)
    src = src % k
    angle_cost = (w.angle * np.abs(offsets) * step)[:, None, None, None, None]
    d_count = len(offsets)
    # joint-major (6, N, K, 8), each angle in [-pi, pi): the wrapped difference of two is then
    # min(|a - b|, 2 pi - |a - b|), two cheap operations
    qj = np.ascontiguousarray(np.moveaxis(q, -1, 0))
    qj = (qj + np.pi) % _TWO_PI - np.pi
    total = np.where(valid[0], state_cost[0], np.inf)  # (K, 8)
    back_a = np.zeros((n, k, 8), dtype=np.int64)
    back_b = np.zeros((n, k, 8), dtype=np.int64)
    for i in range(1, n):
        if progress is not None and i % 256 == 0:
            progress(i / n)
        if not np.isfinite(total).any():
            return None, float("inf"), i - 1
        # from (offset D, target angle K, wrist 2, 4 branches) to (K, wrist 2, 4 branches), joint by
        # joint on contiguous blocks (a reduction over a last axis of 6 is slow in numpy)
        cost = total[src][:, :, groups][..., None] + angle_cost  # (D, K, 2, 4 from, 1)
        largest = np.zeros((d_count, k, 2, 4, 4))
        for j in range(6):
            qa = qj[j, i - 1][src][:, :, groups]  # (D, K, 2, 4)
            qb = qj[j, i][:, groups]  # (K, 2, 4)
            diff = qb[None, :, :, None, :] - qa[..., None]  # (D, K, 2, 4 from, 4 to)
            np.abs(diff, out=diff)
            np.minimum(diff, _TWO_PI - diff, out=diff)
            cost = cost + w.joint * diff
            np.maximum(largest, diff, out=largest)
        cost[largest > jump] = np.inf
        cost[~src_ok] = np.inf
        flat = np.moveaxis(cost, 0, 2).reshape(k, 2, d_count * 4, 4)  # (K, 2, D * 4 from, 4 to)
        pick = np.argmin(flat, axis=2)  # (K, 2, 4 to)
        value = np.take_along_axis(flat, pick[:, :, None, :], axis=2)[:, :, 0]
        d_idx, f_idx = np.divmod(pick, 4)
        best = np.full((k, 8), np.inf)
        best_a = np.zeros((k, 8), dtype=np.int64)
        best_b = np.zeros((k, 8), dtype=np.int64)
        best[:, groups] = value
        best_a[:, groups] = src[d_idx, idx[:, None, None]]
        best_b[:, groups] = groups[np.arange(2)[None, :, None], f_idx]
        total = best + np.where(valid[i], state_cost[i], np.inf)
        back_a[i], back_b[i] = best_a, best_b
    if not np.isfinite(total).any():
        return None, float("inf"), n - 1
    a_i, b_i = np.unravel_index(int(np.argmin(total)), total.shape)
    cost = float(total[a_i, b_i])
    path = np.zeros((n, 2), dtype=np.int64)
    a, b = int(a_i), int(b_i)
    for i in range(n - 1, -1, -1):
        path[i] = (a, b)
        a, b = int(back_a[i, a, b]), int(back_b[i, a, b])
    return path, cost, n - 1


@contextmanager
def earlier_search() -> Iterator[None]:
    """The rotation search as it was: the array form of the programme above, and every collision
    checked configuration by configuration (no verdicts shared across the tool's turns)."""
    from cadpath.optimize import rotation

    saved = rotation.viterbi, rotation._forbid_arm_collisions
    rotation.viterbi = old_viterbi  # type: ignore[assignment]
    rotation._forbid_arm_collisions = lambda checker, q, valid: None  # type: ignore[assignment]
    try:
        yield
    finally:
        rotation.viterbi, rotation._forbid_arm_collisions = saved
