"""Linear discretization: eqs 4-5 of the paper (section 3.1)."""

from __future__ import annotations

from typing import Any

import numpy as np

from cadpath.checks import FloatArray, as_point, check_spacing, check_step, distinct
from cadpath.compiled import FROM as COMPILED_FROM
from cadpath.compiled import Compiled, prange
from cadpath.path.spacing import positions


def _line(s: FloatArray, p_a: FloatArray, direction: FloatArray, out: FloatArray) -> None:
    """``p_a + s direction`` target by target (eq. 5), into ``out`` (N, 3)."""
    for i in prange(len(s)):
        for j in range(3):
            out[i, j] = p_a[j] + s[i] * direction[j]


_LINE = Compiled(_line, parallel=True)


def linear_positions(p_a: FloatArray, p_b: FloatArray, step: float, spacing: str) -> tuple[FloatArray, FloatArray]:
    """Targets and their arc lengths on the segment AB (validated inputs).

    Returns:
        ``(points (N, 3) [m], s (N,) [m])``.
    """
    length = distinct(p_a, p_b, "the linear segment's end points")
    s = positions(length, step, spacing, f"a linear segment of {length:.6g} m at step {step:.6g} m")
    direction = (p_b - p_a) / length
    if len(s) >= COMPILED_FROM:  # the same arithmetic in one compiled pass
        points = np.empty((len(s), 3))
        _LINE(s, p_a, direction, points)
    else:
        points = p_a + s[:, None] * direction
    points[0], points[-1] = p_a, p_b
    return points, s


def discretize_linear(p_a: Any, p_b: Any, step: Any, *, spacing: str = "paper") -> FloatArray:
    """Targets along the straight line from ``p_a`` to ``p_b`` (eqs 4-5).

    ``spacing="paper"``: ``P_j = P_A + j k (P_B - P_A)/|P_B - P_A|`` for ``j < n`` with ``n`` from
    eq. 4 rounded up, then ``P_n = P_B``: every step is k except a shorter last one (a remainder
    below 1e-6 k is merged into the previous step). ``spacing="uniform"``: equal steps no longer
    than k.

    Args:
        p_a, p_b: end points, shape (3,) [m].
        step: the distance k between targets [m], > 0.
        spacing: "paper" or "uniform".

    Returns:
        Target positions, shape (N, 3) [m]; first exactly ``p_a``, last exactly ``p_b``.
    """
    pa, pb = as_point(p_a, "p_a"), as_point(p_b, "p_b")
    return linear_positions(pa, pb, check_step(step), check_spacing(spacing))[0]
