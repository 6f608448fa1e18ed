"""The order and direction of a program's paths that make its linking moves shortest in time: a
small travelling-salesman problem over the paths' ends.

Each path runs forwards or reversed; running it costs the same either way, so only the links
count: the joint move from one path's end (its retract) to the next one's start (its approach
point), and from and to home when there is one. Exact (Held-Karp dynamic programming over the
subsets, each path's two directions as its states) up to :data:`EXACT_UP_TO` paths; beyond, the
nearest neighbour and then 2-opt with direction flips until nothing improves.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cadpath.checks import FloatArray

#: The most paths ordered exactly (2^n n^2 states).
EXACT_UP_TO = 11


@dataclass(frozen=True)
class Order:
    """Paths in running order, each with its direction, and the linking time."""

    paths: tuple[int, ...]
    reversed: tuple[bool, ...]
    cost: float
    """The linking moves' time [s] (home to the first, between the paths, the last to home)."""
    exact: bool


def link_costs(
    starts: FloatArray, ends: FloatArray, home: FloatArray | None, move: Callable[[FloatArray, FloatArray], float]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """link[i, d, j, e]: from path i run in direction d to path j in direction e; from_home[j, e];
    to_home[i, d] (zeros without a home)."""
    n = len(starts)
    link = np.zeros((n, 2, n, 2))
    for i, d, j, e in itertools.product(range(n), range(2), range(n), range(2)):
        if i != j:
            link[i, d, j, e] = move(ends[i, d], starts[j, e])
    from_home = np.zeros((n, 2))
    to_home = np.zeros((n, 2))
    if home is not None:
        for i, d in itertools.product(range(n), range(2)):
            from_home[i, d] = move(home, starts[i, d])
            to_home[i, d] = move(ends[i, d], home)
    return link, from_home, to_home


def order_cost(order: Order | tuple, link: FloatArray, from_home: FloatArray, to_home: FloatArray) -> float:
    paths, rev = (order.paths, order.reversed) if isinstance(order, Order) else order
    d = [int(r) for r in rev]
    total = from_home[paths[0], d[0]] + to_home[paths[-1], d[-1]]
    total += sum(link[paths[k], d[k], paths[k + 1], d[k + 1]] for k in range(len(paths) - 1))
    return float(total)


def best_order(
    starts: FloatArray,
    ends: FloatArray,
    move: Callable[[FloatArray, FloatArray], float],
    home: FloatArray | None = None,
) -> Order:
    """The order and directions with the shortest linking time.

    Args:
        starts, ends: (n, 2, 6) joints where each path starts and ends, run forwards (0) and
            reversed (1): its approach point and its retract's end.
        move: the time [s] of the joint move between two joint positions.
        home: (6,) joints the program starts from and returns to, or None.
    """
    starts, ends = np.asarray(starts, dtype=np.float64), np.asarray(ends, dtype=np.float64)
    n = len(starts)
    if n == 0:
        return Order((), (), 0.0, True)
    return solve_order(*link_costs(starts, ends, home, move))


def solve_order(link: FloatArray, from_home: FloatArray, to_home: FloatArray) -> Order:
    """:func:`best_order` on the cost tables of :func:`link_costs`."""
    n = len(from_home)
    if n == 0:
        return Order((), (), 0.0, True)
    if n <= EXACT_UP_TO:
        return _held_karp(n, link, from_home, to_home)
    return _two_opt(n, link, from_home, to_home)


def _held_karp(n: int, link: FloatArray, from_home: FloatArray, to_home: FloatArray) -> Order:
    full = 1 << n
    best = np.full((full, n, 2), np.inf)
    back = np.full((full, n, 2, 2), -1, dtype=np.int64)
    for j in range(n):
        best[1 << j, j] = from_home[j]
    for mask in range(1, full):
        for j in range(n):
            if not mask & (1 << j):
                continue
            prev = mask ^ (1 << j)
            if prev == 0:
                continue
            for e in range(2):
                here = best[prev, :, :] + link[:, :, j, e]  # (n, 2): from each i, d in prev
                here[[i for i in range(n) if not prev & (1 << i)], :] = np.inf
                k = int(np.argmin(here))
                i, d = divmod(k, 2)
                if here[i, d] < best[mask, j, e]:
                    best[mask, j, e] = here[i, d]
                    back[mask, j, e] = (i, d)
    last = best[full - 1] + to_home
    k = int(np.argmin(last))
    j, e = divmod(k, 2)
    cost = float(last[j, e])
    paths, rev = [], []
    mask = full - 1
    while j >= 0:
        paths.append(j)
        rev.append(bool(e))
        i, d = back[mask, j, e]
        mask ^= 1 << j
        j, e = int(i), int(d)
    return Order(tuple(paths[::-1]), tuple(rev[::-1]), cost, True)


def _two_opt(n: int, link: FloatArray, from_home: FloatArray, to_home: FloatArray) -> Order:
    # nearest neighbour from the cheapest first path
    k = int(np.argmin(from_home if from_home.any() else np.zeros((n, 2))))
    j, e = divmod(k, 2)
    paths, rev, left = [j], [bool(e)], set(range(n)) - {j}
    while left:
        i, d = paths[-1], int(rev[-1])
        j, e = min(((j, e) for j in left for e in range(2)), key=lambda je: link[i, d, je[0], je[1]])
        paths.append(j)
        rev.append(bool(e))
        left.remove(j)
    cost = order_cost((tuple(paths), tuple(rev)), link, from_home, to_home)
    improved = True
    while improved:
        improved = False
        for a in range(n):
            for b in range(a, n):
                # reverse the run a..b: its paths in the other order and each run the other way
                p2 = paths[:a] + paths[a : b + 1][::-1] + paths[b + 1 :]
                r2 = rev[:a] + [not r for r in rev[a : b + 1][::-1]] + rev[b + 1 :]
                c2 = order_cost((tuple(p2), tuple(r2)), link, from_home, to_home)
                if c2 < cost - 1e-12:
                    paths, rev, cost, improved = p2, r2, c2, True
    return Order(tuple(paths), tuple(rev), cost, False)


__all__ = ["EXACT_UP_TO", "Order", "best_order", "link_costs", "order_cost", "solve_order"]
