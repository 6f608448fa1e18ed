"""Curvilinear discretization with the Nagata quadratic: eqs 11-20 of the paper (section 3.3).

One Nagata curve joins P1 to P2 given unit normals n1, n2 at its ends::

    a = n1 . n2 = cos(alpha)                                                  (eq. 14)
    c = 1/(1 - a^2) [n1 n2] [[1, -a], [-a, 1]] [n1 . d, -n2 . d]^T,  d = P2 - P1  (eqs 13, 15)
    P(eta) = P1 + (d - c) eta + c eta^2,  eta in [0, 1]                       (eq. 16, corrected)

Eq. 16 as printed starts at P0 (the circle centre); the curve must start at the phase's first
point, so that P(0) = P1 and P(1) = P2. ``c`` makes the end tangents ``d - c`` and ``d + c``
orthogonal to n1 and n2. Eq. 15 is singular when the normals are parallel (a = +-1); then c = 0,
the straight chord.

Step count (eqs 17-20): the curve is approximated by an arc of angle ``alpha`` (eq. 17) and radius
``r``; ``n = alpha / (k / r)`` (eqs 18-19) rounded up, and eta advances by ``1/n`` (eq. 20 gives
the increment). For the three-point mode ``r`` is the circle's radius; for given normals it is the
radius of the arc with the same chord and angle, ``|d| / (2 sin(alpha / 2))``, which is the same
number when the normals are the circle's. Those steps are not equal; ``spacing="uniform"``
re-parametrises by arc length instead.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cadpath import tolerances as tol
from cadpath.checks import (
    FloatArray,
    _show,
    as_point,
    as_unit_vector,
    check_count,
    check_spacing,
    check_step,
    check_tolerance,
    distinct,
)
from cadpath.compiled import FROM as COMPILED_FROM
from cadpath.compiled import Compiled, prange
from cadpath.errors import GeometryError
from cadpath.path.arc import arc_geometry
from cadpath.path.spacing import uniform_count

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_PANELS = 32
_GL3_X = float(np.sqrt(3.0 / 5.0))
_GL3_W0, _GL3_W1 = 8.0 / 9.0, 5.0 / 9.0


def _points(eta: FloatArray, p1: FloatArray, tm: FloatArray, c: FloatArray, out: FloatArray) -> None:
    """``p1 + tm eta + c eta eta`` target by target (eq. 16 with ``tm = d - c``), into ``out`` (N, 3)."""
    for i in prange(len(eta)):
        e = eta[i]
        for j in range(3):
            out[i, j] = p1[j] + tm[j] * e + c[j] * e * e


_POINTS = Compiled(_points, parallel=True)


def _short(lo: FloatArray, hi: FloatArray, coeffs: FloatArray, out: FloatArray) -> None:
    """:meth:`NagataCurve._short_integral` interval by interval, into ``out`` (N,): ``coeffs`` holds
    the speed's A, B, C and the 3-point rule's node and weights."""
    qa, qb, qc, x3, w0, w1 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4], coeffs[5]
    for i in prange(len(lo)):
        half = 0.5 * (hi[i] - lo[i])
        mid = lo[i] + half
        off = half * x3
        a, b, c = mid, mid - off, mid + off
        sa = np.sqrt(max((qa * a + qb) * a + qc, 0.0))
        sb = np.sqrt(max((qa * b + qb) * b + qc, 0.0))
        sc = np.sqrt(max((qa * c + qb) * c + qc, 0.0))
        out[i] = half * (w0 * sa + w1 * (sb + sc))


_SHORT = Compiled(_short, parallel=True)


def _coefficient(d: FloatArray, n1: FloatArray, n2: FloatArray) -> FloatArray:
    a = float(n1 @ n2)
    sin2 = float(np.sum(np.cross(n1, n2) ** 2))  # 1 - a^2, without cancellation
    if sin2 < tol.PARALLEL_NORMALS:
        return np.zeros(3)
    alpha, beta = np.array([[1.0, -a], [-a, 1.0]]) @ np.array([n1 @ d, -(n2 @ d)]) / sin2
    return alpha * n1 + beta * n2


def nagata_coefficient(p1: Any, p2: Any, n1: Any, n2: Any) -> FloatArray:
    """The Nagata curvature coefficient c of eq. 15.

    Args:
        p1, p2: curve end points, shape (3,) [m].
        n1, n2: unit normals at the end points, shape (3,).

    Returns:
        ``c``, shape (3,) [m]; zero when the normals are (nearly) parallel, ``1 - a^2 < 1e-12``.
    """
    a, b = as_point(p1, "p1"), as_point(p2, "p2")
    return _coefficient(b - a, as_unit_vector(n1, "n1"), as_unit_vector(n2, "n2"))


class NagataCurve:
    """One Nagata quadratic ``P(eta) = P1 + (d - c) eta + c eta^2`` (eq. 16, corrected)."""

    def __init__(self, p1: FloatArray, p2: FloatArray, n1: FloatArray, n2: FloatArray) -> None:
        self.p1, self.p2 = p1, p2
        self.d = p2 - p1
        self.c = _coefficient(self.d, n1, n2)
        tm, tc = self.d - self.c, 2.0 * self.c  # P'(eta) = tm + tc eta
        self._qa, self._qb, self._qc = float(tc @ tc), float(2.0 * (tm @ tc)), float(tm @ tm)
        self.alpha = float(np.arctan2(np.linalg.norm(np.cross(n1, n2)), n1 @ n2))  # eq. 17
        edges = np.linspace(0.0, 1.0, _PANELS + 1)
        self._edges = edges
        self._cumulative = np.concatenate([[0.0], np.cumsum(self._integral(edges[:-1], edges[1:]))])

    def point(self, eta: FloatArray) -> FloatArray:
        """P(eta), shape (N, 3) [m], for eta of shape (N,)."""
        if len(eta) >= COMPILED_FROM:  # the same arithmetic in one compiled pass
            out = np.empty((len(eta), 3))
            _POINTS(np.ascontiguousarray(eta, dtype=np.float64), self.p1, self.d - self.c, self.c, out)
            return out
        e = eta[:, None]
        return self.p1 + (self.d - self.c) * e + self.c * e * e

    def tangent(self, eta: FloatArray) -> FloatArray:
        """dP/deta, shape (N, 3) [m]."""
        return (self.d - self.c) + 2.0 * self.c * eta[:, None]

    def speed(self, eta: FloatArray) -> FloatArray:
        """|dP/deta| = sqrt(A eta^2 + B eta + C), shape like ``eta`` [m]."""
        return np.sqrt(np.maximum((self._qa * eta + self._qb) * eta + self._qc, 0.0))

    def _integral(self, lo: FloatArray, hi: FloatArray) -> FloatArray:
        half = 0.5 * (hi - lo)
        nodes = (lo + half)[:, None] + half[:, None] * _GL_X
        return half * (self.speed(nodes) @ _GL_W)

    def _short_integral(self, lo: FloatArray, hi: FloatArray) -> FloatArray:
        """3-point Gauss-Legendre over short intervals (steps of at most 1/64)."""
        if len(lo) >= COMPILED_FROM:  # the same arithmetic in one compiled pass
            out = np.empty(len(lo))
            coeffs = np.array([self._qa, self._qb, self._qc, _GL3_X, _GL3_W0, _GL3_W1])
            _SHORT(np.ascontiguousarray(lo, dtype=np.float64), np.ascontiguousarray(hi, dtype=np.float64), coeffs, out)
            return out
        half = 0.5 * (hi - lo)
        mid = lo + half
        off = half * _GL3_X
        return half * (_GL3_W0 * self.speed(mid) + _GL3_W1 * (self.speed(mid - off) + self.speed(mid + off)))

    @property
    def length(self) -> float:
        """Arc length of the whole curve [m]."""
        return float(self._cumulative[-1])

    def arc_length(self, eta: FloatArray) -> FloatArray:
        """s(eta) = integral of |P'| from 0 to eta [m] (8-point Gauss-Legendre on 32 panels)."""
        j = np.minimum((eta * _PANELS).astype(np.int64), _PANELS - 1)
        return self._cumulative[j] + self._integral(self._edges[j], eta)

    def eta_at(self, s: FloatArray) -> FloatArray:
        """Inverse of :meth:`arc_length` by Newton's method, to 1e-13 of the length."""
        grid = np.linspace(0.0, 1.0, 8 * _PANELS + 1)
        eta = np.interp(s, self.arc_length(grid), grid)
        for _ in range(8):
            err = self.arc_length(eta) - s
            eta = np.clip(eta - err / self.speed(eta), 0.0, 1.0)
            if np.max(np.abs(err), initial=0.0) < 1e-13 * max(self.length, 1e-300):
                break
        return eta

    def chord_errors(self, eta: FloatArray, points: FloatArray | None = None) -> FloatArray:
        """Largest distance of the curve from each straight move between targets, shape (N - 1,) [m].

        Between eta_a and eta_b the quadratic minus its chord is ``c (eta - eta_a)(eta - eta_b)``,
        a vector along c; its distance from the chord's line is the part of c across the chord,
        ``|c_perp| (eta - eta_a)(eta_b - eta)``, largest at the middle: ``|c_perp| (eta_b - eta_a)^2 / 4``.
        """
        pts = self.point(eta) if points is None else points  # ``points``: P(eta), already made
        chord = np.diff(pts, axis=0)
        length = np.linalg.norm(chord, axis=1, keepdims=True)
        u = chord / np.where(length > 0, length, 1.0)
        c_perp = self.c[None, :] - (u @ self.c)[:, None] * u
        return np.linalg.norm(c_perp, axis=1) * np.diff(eta) ** 2 / 4.0

    def adapt(self, eta: FloatArray, tolerance: float, step: float) -> FloatArray:
        """Parameters of targets whose chord errors stay within ``tolerance`` [m], steps no longer
        than about ``step`` [m]; ``eta`` itself when it already meets the tolerance.

        The density of targets per unit eta is the larger of ``speed / step`` and
        ``1 / (2 sqrt(tolerance / |c_perp|))`` (the widest eta step whose chord error is the
        tolerance, from the local tangent), so steps shrink only where the curve bends across the
        direction of travel, and the count never exceeds what a constant step sized for the
        sharpest bend would need. Stretches still over the tolerance (the chord's direction differs
        a little from the tangent's) are split evenly.
        """
        if self.chord_errors(eta).max(initial=0.0) <= tolerance:
            return eta
        grid = np.linspace(0.0, 1.0, 4097)
        t = self.tangent(grid)
        u = t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
        c_perp = np.linalg.norm(self.c[None, :] - (u @ self.c)[:, None] * u, axis=1)
        density = np.maximum(self.speed(grid) / step, np.sqrt(c_perp / tolerance) / 2.0)
        cumulative = np.concatenate([[0.0], np.cumsum((density[1:] + density[:-1]) / 2.0 * np.diff(grid))])
        n = max(1, math.ceil(cumulative[-1] - 1e-9))
        check_count(float(n) + 1.0, "this Nagata curve at this tolerance")
        eta = np.interp(np.linspace(0.0, cumulative[-1], n + 1), cumulative, grid)
        eta[0], eta[-1] = 0.0, 1.0
        for _ in range(8):
            parts = np.maximum(np.ceil(np.sqrt(self.chord_errors(eta) / tolerance) * (1 + 1e-12)), 1).astype(np.int64)
            if np.all(parts == 1):
                break
            check_count(float(parts.sum()) + 1.0, "this Nagata curve at this tolerance")
            pieces = [np.linspace(lo, hi, k + 1)[:-1] for lo, hi, k in zip(eta[:-1], eta[1:], parts, strict=True)]
            eta = np.concatenate([*pieces, [1.0]])
        return eta

    def paper_count(self, step: float) -> float:
        """Eqs 17-19: n = alpha / (k / r) with r the arc radius of the chord, before rounding."""
        chord = float(np.linalg.norm(self.d))
        half = 0.5 * self.alpha
        estimate = chord if half < 1e-8 else chord * half / math.sin(half)  # r * alpha
        return estimate / step


def _check_curve(curve: NagataCurve, what: str) -> None:
    chord = float(np.linalg.norm(curve.d))
    apex = float(np.linalg.norm(curve.c)) / 4.0  # P(eta) - chord = c (eta^2 - eta): largest at eta = 1/2
    if apex > tol.MAX_NAGATA_BULGE * chord:
        raise GeometryError(
            f"{what} from {_show(curve.p1)} to {_show(curve.p2)} would bulge {apex * 1e3:.6g} mm away from its "
            f"{chord * 1e3:.6g} mm chord (more than {tol.MAX_NAGATA_BULGE:g} chord lengths): its end normals are "
            "nearly parallel but not quite, or do not fit the chord; add a key point between them"
        )
    if curve.alpha > tol.MAX_NAGATA_ANGLE:
        raise GeometryError(
            f"{what} turns by {np.degrees(curve.alpha):.6g} degrees between its normals; "
            "a Nagata phase must turn by less than 180 degrees (split it, or use an arc)"
        )
    t0, t1 = curve.tangent(np.array([0.0, 1.0]))
    if t0 @ curve.d <= 0.0 or t1 @ curve.d <= 0.0:
        raise GeometryError(
            f"{what} from {_show(curve.p1)} to {_show(curve.p2)}: the end normals do not fit the chord, so the "
            "Nagata curve would turn back on itself; the normals must be roughly orthogonal to the chord, on the "
            "same side, and agree on which way the curve bends (an S-bend needs two segments)"
        )


def nagata_phase(
    curve: NagataCurve, step: float, spacing: str, what: str, tolerance: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Targets of one Nagata curve, their arc lengths and chord errors.

    With ``tolerance`` [m], stretches whose chord error exceeds it are split (see
    :meth:`NagataCurve.refine`); the step k stays the upper bound.

    Returns:
        ``(points (N, 3) [m], s (N,) [m], chord error (N - 1,) [m])``, first P1 and last P2 exactly.
    """
    _check_curve(curve, what)
    if spacing == "paper":
        n_real = curve.paper_count(step)
        check_count(n_real + 2.0, what)
        n = max(1, math.ceil(n_real - tol.absorb_fraction(step)))
        eta = np.arange(n + 1, dtype=np.float64) / n  # eq. 20: increment 1/n
        eta[-1] = 1.0
        if n >= 64:
            s = np.concatenate([[0.0], np.cumsum(curve._short_integral(eta[:-1], eta[1:]))])
        else:
            s = curve.arc_length(eta)
    else:
        length = curve.length
        check_count(length / step + 2.0, what)
        n = uniform_count(length, step)
        s = np.linspace(0.0, length, n + 1)
        eta = curve.eta_at(s)
        eta[0], eta[-1] = 0.0, 1.0
    if tolerance is not None:
        refined = curve.adapt(eta, tolerance, step)
        if len(refined) != len(eta):
            eta = refined
            s = curve.arc_length(eta)
            s[0] = 0.0
    points = curve.point(eta)
    errors = curve.chord_errors(eta, points)  # of P(eta) itself, before its ends are made exact
    points[0], points[-1] = curve.p1, curve.p2
    return points, s, errors


def nagata_positions(
    p1: FloatArray, p2: FloatArray, p3: FloatArray, step: float, spacing: str, tolerance: float | None = None
) -> tuple[FloatArray, FloatArray, float, FloatArray]:
    """Both phases of the three-point mode (validated inputs).

    Returns:
        ``(points (N, 3), s (N,), s at P2, chord error (N - 1,))`` [m]; P2 appears once.
    """
    geo = arc_geometry(p1, p2, p3)
    circle = geo.circle
    for name, angle in (
        ("first Nagata phase (P1 to P2)", geo.angle_p2),
        ("second Nagata phase (P2 to P3)", geo.sweep - geo.angle_p2),
    ):
        if angle > tol.MAX_NAGATA_ANGLE:
            raise GeometryError(
                f"the {name} turns by {np.degrees(angle):.6g} degrees about the circle's centre; each phase must turn "
                "by less than 180 degrees (move P2 nearer the middle of the curve, or use an arc)"
            )
    normals = [(p - circle.centre) / np.linalg.norm(p - circle.centre) for p in (p1, p2, p3)]  # eqs 11-12
    first, s_first, e_first = nagata_phase(
        NagataCurve(p1, p2, normals[0], normals[1]), step, spacing, "the first Nagata phase (P1 to P2)", tolerance
    )
    second, s_second, e_second = nagata_phase(
        NagataCurve(p2, p3, normals[1], normals[2]), step, spacing, "the second Nagata phase (P2 to P3)", tolerance
    )
    points = np.concatenate([first, second[1:]])
    s = np.concatenate([s_first, s_first[-1] + s_second[1:]])
    check_count(len(points), "this Nagata segment")
    return points, s, float(s_first[-1]), np.concatenate([e_first, e_second])


def discretize_nagata(
    p1: Any, p2: Any, p3: Any, step: Any, *, spacing: str = "paper", tolerance: Any = None
) -> FloatArray:
    """Targets on the Nagata curve through three points, in two phases (eqs 11-20).

    The centre P0 of the circle through the points (eq. 6) gives the normals
    ``n_i = (P_i - P0) / |P_i - P0|`` (eqs 11-12); phase one joins P1 to P2, phase two P2 to P3,
    each with eq. 16 (corrected to start at its own first point). Each phase must turn by less
    than 180 degrees.

    Args:
        p1, p2, p3: start, intermediate and end points, shape (3,) [m].
        step: target spacing k [m], > 0 (arc-estimate step for "paper", arc length for "uniform").
        spacing: "paper" (eqs 17-20, constant eta increment) or "uniform" (equal arc-length steps).
        tolerance: largest chord error [m] (distance between a straight move and the curve);
            stretches beyond it are split where the curve bends most. None: the step alone.

    Returns:
        Target positions, shape (N, 3) [m]; first exactly ``p1``, last exactly ``p3``, ``p2`` once.
    """
    a, b, c = as_point(p1, "P1"), as_point(p2, "P2"), as_point(p3, "P3")
    return nagata_positions(a, b, c, check_step(step), check_spacing(spacing), check_tolerance(tolerance))[0]


def normals_positions(
    p1: FloatArray,
    p2: FloatArray,
    n1: FloatArray,
    n2: FloatArray,
    step: float,
    spacing: str,
    tolerance: float | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One Nagata curve from points and normals (validated inputs):
    ``(points (N, 3), s (N,), chord error (N - 1,))``."""
    distinct(p1, p2, "the Nagata curve's end points")
    return nagata_phase(NagataCurve(p1, p2, n1, n2), step, spacing, "the Nagata curve", tolerance)


def discretize_nagata_normals(
    p1: Any, p2: Any, n1: Any, n2: Any, step: Any, *, spacing: str = "paper", tolerance: Any = None
) -> FloatArray:
    """Targets on one Nagata curve from two points and their unit normals (eqs 13-20).

    Use this with surface normals picked on a mesh. The normals' common sign does not matter
    (flipping both leaves c unchanged).

    Args:
        p1, p2: end points, shape (3,) [m].
        n1, n2: unit normals at ``p1`` and ``p2``, shape (3,).
        step: target spacing k [m], > 0.
        spacing: "paper" or "uniform".
        tolerance: largest chord error [m]; None: the step alone.

    Returns:
        Target positions, shape (N, 3) [m]; first exactly ``p1``, last exactly ``p2``.
    """
    a, b = as_point(p1, "p1"), as_point(p2, "p2")
    u, v = as_unit_vector(n1, "n1"), as_unit_vector(n2, "n2")
    return normals_positions(a, b, u, v, check_step(step), check_spacing(spacing), check_tolerance(tolerance))[0]
