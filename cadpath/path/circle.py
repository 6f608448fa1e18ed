"""The circle through three points: eq. 6 of the paper (centre and radius), plus its plane normal."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, _show, as_point, distinct
from cadpath.errors import GeometryError


class Circle(NamedTuple):
    """A circle in space."""

    centre: FloatArray
    """Centre P0, shape (3,) [m]."""
    radius: float
    """Radius r [m]."""
    normal: FloatArray
    """Unit normal of the circle's plane, shape (3,): P1 -> P2 -> P3 turns counter-clockwise about it."""


def circle_from_points(p1: Any, p2: Any, p3: Any) -> Circle:
    """Centre, radius and plane normal of the circle through three points (eq. 6).

    Eq. 6 asks for the point P0 equidistant from P1, P2, P3 and coplanar with them. With
    ``u = P1 - P3``, ``v = P2 - P3`` its closed form is::

        P0 = P3 + ((|u|^2 v - |v|^2 u) x (u x v)) / (2 |u x v|^2)

    Args:
        p1, p2, p3: points on the circle, shape (3,) [m], in the order of travel.

    Returns:
        :class:`Circle` with ``normal = (P2 - P1) x (P3 - P1) / |...|``.

    Raises:
        GeometryError: two points coincide, or the three are collinear (no finite circle).
    """
    a, b, c = as_point(p1, "P1"), as_point(p2, "P2"), as_point(p3, "P3")
    distinct(a, b, "P1 and P2")
    distinct(b, c, "P2 and P3")
    distinct(a, c, "P1 and P3")
    u, v = a - c, b - c
    w = np.cross(u, v)
    w2 = float(w @ w)
    if np.sqrt(w2) <= tol.COLLINEAR * np.linalg.norm(u) * np.linalg.norm(v):
        raise GeometryError(
            f"P1 {_show(a)}, P2 {_show(b)} and P3 {_show(c)} are collinear: no circle passes through them; "
            "use a linear segment, or move P2 off the line"
        )
    centre = c + np.cross(float(u @ u) * v - float(v @ v) * u, w) / (2.0 * w2)
    radius = float(np.mean(np.linalg.norm(np.stack([a, b, c]) - centre, axis=1)))
    normal = np.cross(b - a, c - a)
    return Circle(centre, radius, normal / np.linalg.norm(normal))
