"""Circular discretization: eqs 6-10 of the paper (section 3.2), for any sweep below 360 degrees.

Eq. 7 measures the swept angle with an arccos, which cannot exceed 180 degrees. Here the angle is
measured in the arc's local frame (x towards P1, z the plane normal so that P1 -> P2 -> P3 turns
counter-clockwise) with atan2, so an arc from P1 through P2 to P3 may sweep up to, not including,
360 degrees.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from cadpath.checks import FloatArray, as_point, check_spacing, check_step, check_tolerance
from cadpath.compiled import FROM as COMPILED_FROM
from cadpath.compiled import Compiled, prange
from cadpath.path.circle import Circle, circle_from_points
from cadpath.path.spacing import positions, uniform_count, uniform_positions


class ArcGeometry(NamedTuple):
    """The local frame and angles of an arc through three points."""

    circle: Circle
    x: FloatArray
    """Unit vector from the centre towards P1, shape (3,)."""
    y: FloatArray
    """normal x x, shape (3,)."""
    angle_p2: float
    """Angle of P2 from P1 about the normal [rad], in (0, sweep)."""
    sweep: float
    """Angle of P3 from P1 about the normal [rad], in (0, 2 pi)."""


def arc_geometry(p1: FloatArray, p2: FloatArray, p3: FloatArray) -> ArcGeometry:
    """Local frame and angles (the corrected eq. 7) of the arc P1 -> P2 -> P3."""
    circle = circle_from_points(p1, p2, p3)
    x = (p1 - circle.centre) / np.linalg.norm(p1 - circle.centre)
    y = np.cross(circle.normal, x)

    def angle(p: FloatArray) -> float:
        v = p - circle.centre
        return float(np.arctan2(v @ y, v @ x) % (2.0 * np.pi))

    return ArcGeometry(circle, x, y, angle(p2), angle(p3))


def sagitta(radius: float, angle: FloatArray) -> FloatArray:
    """Chord error of a straight move across ``angle`` [rad] of a circle: ``r (1 - cos(angle / 2))``,
    the same as ``r - sqrt(r^2 - s^2 / 4)`` for the chord s [m]."""
    return radius * (1.0 - np.cos(np.asarray(angle) / 2.0))


def _circle(phi: FloatArray, centre: FloatArray, r: float, x: FloatArray, y: FloatArray, out: FloatArray) -> None:
    """``centre + r (cos(phi) x + sin(phi) y)`` target by target (eq. 10), into ``out`` (N, 3)."""
    for i in prange(len(phi)):
        c, s = np.cos(phi[i]), np.sin(phi[i])
        for j in range(3):
            out[i, j] = centre[j] + r * (c * x[j] + s * y[j])


_CIRCLE = Compiled(_circle, parallel=True)


def arc_positions(
    p1: FloatArray, p2: FloatArray, p3: FloatArray, step: float, spacing: str, tolerance: float | None = None
) -> tuple[FloatArray, FloatArray, ArcGeometry]:
    """Targets on the arc and their arc lengths (validated inputs).

    With ``tolerance`` [m] the arc gets at least the fewest equal steps whose chord error
    ``r (1 - cos(theta / 2))`` stays within it; the step k stays the upper bound.

    Returns:
        ``(points (N, 3) [m], s (N,) [m], geometry)``.
    """
    geo = arc_geometry(p1, p2, p3)
    r = geo.circle.radius
    length = r * geo.sweep
    what = f"an arc of {length:.6g} m at step {step:.6g} m"
    s = positions(length, step, spacing, what)
    if tolerance is not None and tolerance < r:
        theta = 2.0 * np.arccos(1.0 - tolerance / r)  # the widest step within the tolerance
        if np.max(np.diff(s)) > r * theta * (1 + 1e-12):
            # the fewest equal steps within both the tolerance and k
            n = max(int(np.ceil(geo.sweep / theta - 1e-9)), uniform_count(length, step))
            s = uniform_positions(length, length / n * (1 + 1e-12), what)
    phi = s / r  # eq. 8-10: theta_inc * i
    if len(phi) >= COMPILED_FROM:  # the same arithmetic in one compiled pass
        points = np.empty((len(phi), 3))
        _CIRCLE(phi, geo.circle.centre, r, geo.x, geo.y, points)
    else:
        points = geo.circle.centre + r * (np.cos(phi)[:, None] * geo.x + np.sin(phi)[:, None] * geo.y)
    points[0], points[-1] = p1, p3
    return points, s, geo


def discretize_arc(
    p1: Any, p2: Any, p3: Any, step: Any, *, spacing: str = "paper", tolerance: Any = None
) -> FloatArray:
    """Targets on the circular arc from ``p1`` through ``p2`` to ``p3`` (eqs 6-10).

    In the arc's local frame (origin P0, x towards P1), eq. 10 places target i at angle
    ``i * theta_inc`` with ``theta_inc = k / r`` (eq. 8); with ``spacing="paper"`` the last step
    may be shorter (a remainder below 1e-6 k is merged), with ``"uniform"`` all arc steps are equal
    and no longer than k. ``step`` is measured along the arc.

    Args:
        p1, p2, p3: start, intermediate and end points, shape (3,) [m].
        step: arc length k between targets [m], > 0.
        spacing: "paper" or "uniform".
        tolerance: largest chord error [m]; the fewest equal steps meeting it when k alone would
            not. None: the step alone.

    Returns:
        Target positions, shape (N, 3) [m]; first exactly ``p1``, last exactly ``p3``.

    Raises:
        GeometryError: coincident or collinear points, bad step, spacing or tolerance.
    """
    a, b, c = as_point(p1, "P1"), as_point(p2, "P2"), as_point(p3, "P3")
    return arc_positions(a, b, c, check_step(step), check_spacing(spacing), check_tolerance(tolerance))[0]
