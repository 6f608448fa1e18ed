"""The dynamic programme (Viterbi) of the rotation search over targets x angles x IK branches.

A transition from target i - 1 to i moves the tool rotation by an allowed angle offset and keeps
the wrist sign (a wrist flip turns joints 4 and 6 by about pi, always a jump). It costs the angle
change plus the joint motion; a transition where any joint moves more than the jump limit is not
allowed. The pass is sequential over the targets, so it is compiled (:mod:`cadpath.compiled`):
weighed state by state it skips the states that are not allowed, where an array form pays some
fifteen array calls per target whatever their size; the angles of a target run on every core.

Costs are summed in the order of the array form it replaces (the angle change, then joints 1 to
6) and ties go to the same candidate (the smallest angle offset, then the lowest branch of the
group), so the optimum is the same to the last bit; ``tests/earlier_search.py`` keeps that form.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray
from cadpath.compiled import Compiled, prange
from cadpath.errors import GeometryError

_TWO_PI = 2.0 * np.pi
#: IK branches by their wrist sign (bit 1 of the branch index, see ``cadpath.robot.structure.branch_signs``).
WRIST_GROUPS = np.array([[0, 1, 4, 5], [2, 3, 6, 7]])
#: Targets passed between two progress calls.
_CHUNK = 256


def viterbi(
    q: FloatArray,
    valid: NDArray[np.bool_],
    state_cost: FloatArray,
    rad: FloatArray,
    step_limit: float,
    jump: float,
    w: Any,
    progress: Callable[[float], None] | None = None,
) -> tuple[NDArray[np.int64] | None, float, int]:
    """The cheapest allowed sequence ``(path (N, 2) of (angle, branch), cost, last target reached)``.

    Args:
        q: joint values (N targets, K angles, 8 branches, 6) [rad].
        valid: allowed states (N, K, 8).
        state_cost: cost of each state (N, K, 8).
        rad: the sampled angles (K,) [rad], evenly spaced.
        step_limit: largest angle change between neighbours [rad].
        jump: largest joint motion between neighbours [rad] (below 2.5).
        w: weights with ``joint`` and ``angle`` (per radian).
        progress: called with the share done now and then; it may raise to stop.
    """
    if jump >= 2.5:
        raise GeometryError(f"the jump threshold must be below 2.5 rad for this search, got {jump!r}")
    n, k = valid.shape[:2]
    full_circle = k > 1 and abs((rad[-1] - rad[0]) + (rad[1] - rad[0]) - 2 * np.pi) < 1e-9
    step = float(rad[1] - rad[0]) if k > 1 else 0.0
    offsets = np.array([0] if k == 1 else [d for d in range(-k + 1, k) if abs(d) * step <= step_limit])
    idx = np.arange(k)
    src = idx[None, :] - offsets[:, None]  # (D, K): the angle each target angle comes from
    src_ok = np.ones_like(src, dtype=bool) if full_circle else (src >= 0) & (src < k)
    src = np.ascontiguousarray(src % k)
    angle_cost = w.angle * np.abs(offsets) * step  # (D,)
    ok = np.ascontiguousarray(valid)
    # each angle in [-pi, pi): the wrapped difference of two is then min(|a - b|, 2 pi - |a - b|)
    qw, here = _PREPARE(np.ascontiguousarray(q, dtype=np.float64), ok, np.ascontiguousarray(state_cost))
    total = here[0].copy()  # (K, 8)
    back_a = np.zeros((n, k, 8), dtype=np.int64)
    back_b = np.zeros((n, k, 8), dtype=np.int64)
    for start in range(1, n, _CHUNK):
        if progress is not None and start > 1:
            progress(start / n)
        stop = min(n, start + _CHUNK)
        dead = _STEP(
            qw, ok, here, src, src_ok, angle_cost, float(w.joint), float(jump), total, back_a, back_b, start, stop
        )
        if dead >= 0:
            return None, float("inf"), dead - 1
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


def _prepare(q: FloatArray, ok: NDArray[np.bool_], state_cost: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The allowed states' joints wrapped into [-pi, pi) (as ``(q + pi) % 2 pi - pi``; the others
    0), and each state's cost (infinite where not allowed)."""
    n, k = ok.shape[:2]
    qw = np.zeros(q.shape)
    here = np.empty(ok.shape)
    two_pi = 2.0 * np.pi
    for i in prange(n):
        for a in range(k):
            for b in range(8):
                if ok[i, a, b]:
                    here[i, a, b] = state_cost[i, a, b]
                    for j in range(6):
                        x = q[i, a, b, j] + np.pi
                        # x % 2 pi as numpy takes it (fmod, plus 2 pi when negative): within one
                        # turn below or above, fmod is x itself and exact, so no library call
                        if 0.0 <= x < two_pi:
                            r = x
                        elif -two_pi < x < 0.0:
                            r = x + two_pi
                        else:
                            r = x % two_pi
                        qw[i, a, b, j] = r - np.pi
                else:
                    here[i, a, b] = np.inf
    return qw, here


def _pass(
    qw: FloatArray,
    ok: NDArray[np.bool_],
    here: FloatArray,
    src: NDArray[np.int64],
    src_ok: NDArray[np.bool_],
    angle_cost: FloatArray,
    wj: float,
    jump: float,
    total: FloatArray,
    back_a: NDArray[np.int64],
    back_b: NDArray[np.int64],
    start: int,
    stop: int,
) -> int:
    """Targets ``start..stop - 1`` of the programme, ``total`` (K, 8) updated in place; the first
    target before which no state is alive, or -1."""
    k = total.shape[0]
    d_count = src.shape[0]
    two_pi = 2.0 * np.pi
    new = np.empty_like(total)
    for i in range(start, stop):
        alive = False
        for a in range(k):
            for b in range(8):
                if total[a, b] < np.inf:
                    alive = True
                    break
            if alive:
                break
        if not alive:
            return i
        for a in prange(k):
            for g in range(2):
                for t_local in range(4):
                    bt = WRIST_GROUPS[g, t_local]
                    best = np.inf
                    best_a = src[0, a]
                    best_b = WRIST_GROUPS[g, 0]
                    if ok[i, a, bt]:
                        for d in range(d_count):
                            if not src_ok[d, a]:
                                continue
                            a_from = src[d, a]
                            for f_local in range(4):
                                bf = WRIST_GROUPS[g, f_local]
                                before = total[a_from, bf]
                                if before == np.inf:
                                    continue
                                cost = before + angle_cost[d]
                                largest = 0.0
                                for j in range(6):
                                    diff = abs(qw[i, a, bt, j] - qw[i - 1, a_from, bf, j])
                                    wrapped = two_pi - diff
                                    if wrapped < diff:
                                        diff = wrapped
                                    cost = cost + wj * diff
                                    if diff > largest:
                                        largest = diff
                                if largest > jump:
                                    continue
                                if cost < best:
                                    best, best_a, best_b = cost, a_from, bf
                    new[a, bt] = best + here[i, a, bt]
                    back_a[i, a, bt] = best_a
                    back_b[i, a, bt] = best_b
        total[:, :] = new
    return -1


_PREPARE = Compiled(_prepare, parallel=True)
_STEP = Compiled(_pass, parallel=True)
