"""How far discretized targets stray from the intended curve: the setup of Tables 1-2, Figs 9-10.

The paper plots the radial error of Nagata targets against the circle through the three given
points, as a percentage of the radius, against the percentage of path length travelled in each
section (phase). ARCHITECTURE.md explains why the printed Table 1 cannot be reproduced from
eqs 11-16; these functions report what the code computes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray, as_array, as_point, as_points, check_finite_result
from cadpath.errors import GeometryError
from cadpath.path.circle import circle_from_points


@dataclass(frozen=True, eq=False)
class DeviationProfile:
    """Radial deviation of targets from a circle along a section."""

    path_percent: FloatArray
    """Arc length travelled, % of the section's length, shape (N,)."""
    error_percent: FloatArray
    """(|P - P0| - r) / r in %, shape (N,); positive is outside the circle."""
    radius: float
    """Radius r of the reference circle [m]."""

    @property
    def max_abs_percent(self) -> float:
        """Largest |error| in % of the radius."""
        return float(np.max(np.abs(self.error_percent)))


def radial_deviation(points: Any, centre: Any, radius: float) -> FloatArray:
    """Signed radial distance of points from a circle (sphere) [m]: ``|P - P0| - r``, shape (N,)."""
    pts, c = as_points(points, "points"), as_point(centre, "centre")
    r = as_array(radius, "radius", ())
    if r < 0:
        raise GeometryError(f"radius must be a finite number of metres >= 0, got {radius!r}")
    return check_finite_result(np.linalg.norm(pts - c, axis=1) - float(r), "radial_deviation")


def circle_deviation(points: Any, p1: Any, p2: Any, p3: Any, s: Any = None) -> DeviationProfile:
    """Deviation profile of targets against the circle through ``p1, p2, p3`` (Tables 1-2).

    Args:
        points: targets of one section, shape (N, 3) [m], in order.
        p1, p2, p3: the three points defining the reference circle, shape (3,) [m].
        s: arc length of each target along the section, shape (N,) [m]; by default the cumulative
            distance between consecutive targets.

    Returns:
        :class:`DeviationProfile`.
    """
    pts = as_points(points, "points")
    circle = circle_from_points(p1, p2, p3)
    if s is None:
        s_arr = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    else:
        s_arr = as_array(s, "s", (len(pts),))
        s_arr = s_arr - s_arr[0]
    if len(pts) < 2 or not s_arr[-1] > 0 or np.any(np.diff(s_arr) < 0):
        raise GeometryError("circle_deviation needs at least two points along a section of positive, rising length s")
    err = radial_deviation(pts, circle.centre, circle.radius)
    percent = check_finite_result(100.0 * err / circle.radius, "circle_deviation")
    return DeviationProfile(100.0 * s_arr / s_arr[-1], percent, circle.radius)


def segment_deviation(segment: Any, points: Any) -> FloatArray | None:
    """Distance of a segment's targets from its intended curve [m], shape (N,), or None.

    Each segment kind says what its intended curve is (``Segment.deviation``). Linear: distance
    from the line through the end points. Arc and three-point Nagata: signed radial distance from
    the circle through the key points (positive outwards). A two-point Nagata curve has no intended
    curve of its own (it stands for a surface), so None.
    """
    return segment.deviation(as_points(points, "points"))
