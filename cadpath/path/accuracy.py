"""The paper's Nagata accuracy studies (Tables 1-2, Figs 9-10) recomputed from eqs 11-20.

Table 1: a circular arc given by three points, two sections (phases) of about 33 and 21 degrees;
the radial error of the Nagata targets against the circle, in % of the radius, against % of each
section's length. Table 2: the same for a parabola given by three points, the error measured from
the parabola.

The printed tables cannot be reproduced from eqs 11-16: with the circle's exact normals the
quadratic stays outside the circle by at most +0.088 % of the radius on a 33 degree section and
+0.014 % on a 21 degree one (the error grows with about the fourth power of the angle), while the
printed Table 1 shows -6.8 % and +2.5 %, and its second row has negative path percentages. These
functions report what the code computes; :func:`printed_tables` gives the printed values, only to
show the difference.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

import numpy as np
from scipy.optimize import brentq

from cadpath.checks import FloatArray
from cadpath.path.circle import circle_from_points
from cadpath.path.deviation import DeviationProfile, circle_deviation
from cadpath.path.nagata import nagata_positions


@dataclass(frozen=True, eq=False)
class TableSection:
    """One section (Nagata phase) of a study: its targets and their deviation profile."""

    name: str
    angle_deg: float
    """Angle between the section's end normals [deg]."""
    points: FloatArray
    """Targets of the section, shape (N, 3) [m]."""
    profile: DeviationProfile
    chord_max: float = 0.0
    """Largest chord error of the section's straight moves from the Nagata curve [m] (at the paper's k)."""


def _sections(
    p1: FloatArray, p2: FloatArray, p3: FloatArray, step: float
) -> tuple[FloatArray, FloatArray, int, tuple[float, float]]:
    pts, s, s_mid, chord = nagata_positions(p1, p2, p3, step, "paper")
    split = int(np.searchsorted(s, s_mid))
    return pts, s, split, (float(chord[:split].max()), float(chord[split:].max()))


def _angle(p: FloatArray, q: FloatArray, centre: FloatArray) -> float:
    u, v = p - centre, q - centre
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v)))


def table1_sections(
    radius: float = 0.1, angles_deg: tuple[float, float] = (33.0, 21.0), steps_first: int = 10
) -> list[TableSection]:
    """Table 1's setup: an arc of ``angles_deg`` sections, ``steps_first`` steps in the first.

    The step k is the first section's arc length over ``steps_first``; the second section gets
    ``ceil(r alpha_2 / k)`` steps by eqs 17-19.
    """
    a1, a2 = np.radians(angles_deg)
    ang = np.array([0.0, a1, a1 + a2])
    p1, p2, p3 = (np.array([radius * np.cos(t), radius * np.sin(t), 0.0]) for t in ang)
    pts, s, split, chord = _sections(p1, p2, p3, radius * a1 / steps_first)
    first = circle_deviation(pts[: split + 1], p1, p2, p3, s[: split + 1])
    second = circle_deviation(pts[split:], p1, p2, p3, s[split:])
    return [
        TableSection("first", float(angles_deg[0]), pts[: split + 1], first, chord[0]),
        TableSection("second", float(angles_deg[1]), pts[split:], second, chord[1]),
    ]


def _parabola_distance(points: FloatArray, curvature: float) -> FloatArray:
    """Signed distance from points (x, y) to y = curvature x^2 / 2 [m]; negative inside (above)."""
    out = np.empty(len(points))
    for i, (x, y) in enumerate(points[:, :2]):

        def grad(t: float, x: float = x, y: float = y) -> float:
            return (t - x) + (curvature * t * t / 2 - y) * curvature * t

        lo, hi = min(x, 0.0) - 1.0, max(x, 0.0) + 1.0
        t = brentq(grad, lo, hi, xtol=1e-15) if grad(lo) * grad(hi) < 0 else x
        dist = float(np.hypot(x - t, y - curvature * t * t / 2))
        out[i] = -dist if y > curvature * x * x / 2 else dist
    return out


def table2_sections(half_width: float = 0.1, height: float = 0.05, steps_first: int = 10) -> list[TableSection]:
    """Table 2's setup: the parabola through (-w, h), (0, 0), (w, h), error from the parabola.

    The error is divided by the radius of the circle through the three points, as in the paper.
    """
    curvature = 2.0 * height / half_width**2
    p1, p2, p3 = np.array([-half_width, height, 0.0]), np.zeros(3), np.array([half_width, height, 0.0])
    circle = circle_from_points(p1, p2, p3)
    angle = _angle(p1, p2, circle.centre)
    pts, s, split, chord = _sections(p1, p2, p3, circle.radius * np.radians(angle) / steps_first)
    sections = []
    for k, (name, sl) in enumerate((("first", slice(0, split + 1)), ("second", slice(split, None)))):
        sp = s[sl] - s[sl][0]
        err = _parabola_distance(pts[sl], curvature)
        profile = DeviationProfile(100.0 * sp / sp[-1], 100.0 * err / circle.radius, circle.radius)
        sections.append(TableSection(name, angle, pts[sl], profile, chord[k]))
    return sections


def printed_tables() -> dict[tuple[int, str], tuple[FloatArray, FloatArray]]:
    """The paper's Tables 1-2 as printed: ``{(table, section): (path %, error/radius %)}``."""
    text = resources.files("cadpath.data").joinpath("nagata_tables_1_2_as_printed.csv").read_text()
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    out: dict[tuple[int, str], tuple[list[float], list[float]]] = {}
    for r in rows:
        key = (int(r["table"]), r["section"].split()[0])
        out.setdefault(key, ([], []))
        out[key][0].append(float(r["path_percent"]))
        out[key][1].append(float(r["error_over_radius_percent"]))
    return {k: (np.array(v[0]), np.array(v[1])) for k, v in out.items()}
