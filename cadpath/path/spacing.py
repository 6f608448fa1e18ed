"""Where the targets fall along a segment: the paper's fixed step (eqs 4-5, 8-10) or equal steps.

Both functions return the arc-length positions ``s`` [m] of the targets along a segment of length
``length``, first 0 and last exactly ``length``.
"""

from __future__ import annotations

import math

import numpy as np

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, check_count


def paper_count(length: float, step: float) -> int:
    """Number of steps of the paper's fixed-step rule (eq. 4, n = |AB| / k, rounded up).

    A remainder shorter than 1e-6 ``step`` or 1 micrometre is merged into the last full step.
    """
    full = math.floor(length / step)
    remainder = length - full * step
    if full >= 1 and remainder < tol.absorb_fraction(step) * step:
        return max(full, 1)
    return full + 1


def uniform_count(length: float, step: float) -> int:
    """Fewest equal steps no longer than ``step`` (to 1e-9 relative round-off)."""
    return max(1, math.ceil(length / step - 1e-9))


def paper_positions(length: float, step: float, what: str) -> FloatArray:
    """Eqs 4-5 / 8-10: targets every ``step`` from the start, the last step possibly shorter.

    Args:
        length: segment length [m], > 0.
        step: k [m], > 0.
        what: the segment's description, for the target-count error.

    Returns:
        ``s``, shape (n + 1,) [m]: ``0, k, 2k, ..., length``.
    """
    n = paper_count(length, step)
    check_count(float(n) + 1.0, what)
    s = np.arange(n + 1, dtype=np.float64) * step
    s[-1] = length
    return s


def uniform_positions(length: float, step: float, what: str) -> FloatArray:
    """Equal steps ``length / n`` with ``n`` the fewest that keeps each step <= ``step``.

    Returns:
        ``s``, shape (n + 1,) [m].
    """
    check_count(length / step + 2.0, what)
    n = uniform_count(length, step)
    s = np.linspace(0.0, length, n + 1)
    s[-1] = length
    return s


def positions(length: float, step: float, spacing: str, what: str) -> FloatArray:
    """Dispatch on ``spacing`` ("paper" or "uniform")."""
    if spacing == "paper":
        return paper_positions(length, step, what)
    return uniform_positions(length, step, what)
