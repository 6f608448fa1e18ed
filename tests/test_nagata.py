import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.integrate import quad

from cadpath import (
    GeometryError,
    circle_deviation,
    discretize_nagata,
    discretize_nagata_normals,
    nagata_coefficient,
)
from cadpath.path.nagata import NagataCurve

from .helpers import random_arc, random_rotation, seeds


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def planar_arc(radius, *angles_deg):
    a = np.radians(angles_deg)
    return [np.array([radius * np.cos(t), radius * np.sin(t), 0.0]) for t in a]


@given(seeds)
def test_coefficient_makes_end_tangents_orthogonal_to_normals(seed):
    rng = np.random.default_rng(seed)
    p1, p2 = rng.normal(size=3), rng.normal(size=3)
    n1, n2 = unit(rng.normal(size=3)), unit(rng.normal(size=3))
    assume(np.linalg.norm(np.cross(n1, n2)) > 1e-3)
    c = nagata_coefficient(p1, p2, n1, n2)
    d = p2 - p1
    scale = np.linalg.norm(d) / np.linalg.norm(np.cross(n1, n2)) ** 2
    assert abs((d - c) @ n1) < 1e-9 * scale  # tangent P'(0) = d - c
    assert abs((d + c) @ n2) < 1e-9 * scale  # tangent P'(1) = d + c
    assert abs(np.linalg.det(np.stack([c, n1, n2]))) < 1e-9 * scale  # c in span(n1, n2)


def test_coefficient_zero_for_parallel_normals():
    n = unit([0, 0, 1])
    np.testing.assert_array_equal(nagata_coefficient([0, 0, 0], [1, 0, 0], n, n), 0.0)
    np.testing.assert_array_equal(nagata_coefficient([0, 0, 0], [1, 0, 0], n, -n), 0.0)
    pts = discretize_nagata_normals([0, 0, 0], [1, 0, 0], n, n, 0.1)
    np.testing.assert_allclose(pts[:, 1:], 0, atol=1e-15)
    np.testing.assert_allclose(np.diff(pts[:, 0]), 0.1, rtol=1e-12)


@given(seeds, st.sampled_from(["paper", "uniform"]))
def test_nagata_on_circle_is_close_endpoints_exact(seed, spacing):
    rng = np.random.default_rng(seed)
    centre, radius, rot, p1, p2, p3, angles = random_arc(rng, max_sweep=np.radians(200))
    assume(angles[1] < np.radians(150) and angles[2] - angles[1] < np.radians(150))
    r = float(radius)
    step = r * angles[2] / rng.uniform(4.0, 100.0)
    pts = discretize_nagata(p1, p2, p3, step, spacing=spacing)
    np.testing.assert_array_equal(pts[0], p1)
    np.testing.assert_array_equal(pts[-1], p3)
    assert np.sum(np.all(pts == p2, axis=1)) == 1  # P2 exactly once
    err = np.linalg.norm(pts - centre, axis=1) - r
    biggest = max(angles[1], angles[2] - angles[1])
    assert np.all(err >= -1e-9 * r)  # the quadratic bulges outwards
    assert np.max(err) <= 0.023 * biggest**4 * r + 1e-9 * r  # alpha^4 / 128 of r for small alpha, growing
    local = (pts - centre) @ rot
    np.testing.assert_allclose(local[:, 2], 0, atol=1e-9 * r)


def test_table1_setup_values():
    # the paper's first and second sections: 33 and 21 degrees, 10 steps each
    for alpha, expected in ((33.0, 0.0884), (21.0, 0.01426)):
        r = 0.2
        p1, p2, p3 = planar_arc(r, 0, alpha, 2 * alpha)
        pts = discretize_nagata(p1, p2, p3, r * np.radians(alpha) / 10)
        assert len(pts) == 21
        prof = circle_deviation(pts[:11], p1, p2, p3)
        assert prof.max_abs_percent == pytest.approx(expected, rel=2e-3)
        assert np.argmax(prof.error_percent) == 5  # the largest error at half the angle
        np.testing.assert_allclose(prof.error_percent, prof.error_percent[::-1], atol=1e-12)


@pytest.mark.parametrize(("alpha", "expected"), [(90.0, 6.066), (120.0, 25.0)])
def test_deviation_grows_with_angle(alpha, expected):
    p1, p2, p3 = planar_arc(1.0, 0, alpha, 2 * alpha)
    pts = discretize_nagata(p1, p2, p3, 0.002)
    assert circle_deviation(pts, p1, p2, p3).max_abs_percent == pytest.approx(expected, rel=1e-3)


def test_paper_spacing_constant_eta_increment():
    r, alpha = 0.1, np.radians(40)
    p1, p2, p3 = planar_arc(r, 0, 40, 80)
    step = 0.003
    pts = discretize_nagata(p1, p2, p3, step)
    n = int(np.ceil(r * alpha / step))
    assert len(pts) == 2 * n + 1
    curve = NagataCurve(p1, p2, unit(p1), unit(p2))
    np.testing.assert_allclose(pts[: n + 1], curve.point(np.arange(n + 1) / n), atol=1e-15)


@given(seeds)
def test_uniform_spacing_equal_arc_length(seed):
    rng = np.random.default_rng(seed)
    rot = random_rotation(rng)
    alpha = rng.uniform(0.1, 2.5)
    tilt = rng.uniform(-0.3, 0.3)
    n1 = rot @ unit([-np.sin(alpha / 2 + tilt), np.cos(alpha / 2 + tilt), 0.0])
    n2 = rot @ unit([np.sin(alpha / 2), np.cos(alpha / 2), rng.uniform(-0.2, 0.2)])
    p1, p2 = rot @ np.array([-0.5, 0, 0]), rot @ np.array([0.5, 0, 0])
    curve = NagataCurve(p1, p2, n1, unit(n2))
    assume(curve.tangent(np.array([0.0]))[0] @ curve.d > 0.1 and curve.tangent(np.array([1.0]))[0] @ curve.d > 0.1)
    assume(np.linalg.norm(curve.c) / 4 <= np.linalg.norm(curve.d))  # bulging farther is refused (tested apart)
    length = quad(lambda e: float(curve.speed(np.array([e]))[0]), 0, 1, epsabs=1e-14, epsrel=1e-13)[0]
    assert curve.length == pytest.approx(length, rel=1e-10)
    step = length / rng.uniform(3, 60)
    pts = discretize_nagata_normals(p1, p2, n1, unit(n2), step, spacing="uniform")
    n = len(pts) - 1
    assert n == int(np.ceil(length / step - 1e-9))
    s = np.linspace(0, length, n + 1)
    eta = curve.eta_at(s)
    np.testing.assert_allclose(curve.point(eta)[1:-1], pts[1:-1], atol=1e-15)
    quads = [
        quad(lambda e: float(curve.speed(np.array([e]))[0]), eta[i], eta[i + 1], epsabs=1e-15)[0] for i in range(n)
    ]
    np.testing.assert_allclose(quads, length / n, rtol=1e-6)
    assert np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= step * (1 + 1e-9))


def test_normals_sign_invariant():
    p1, p2 = [0, 0, 0], [1, 0, 0.1]
    n1, n2 = unit([-0.3, 0, 1]), unit([0.4, 0.1, 1])
    a = discretize_nagata_normals(p1, p2, n1, n2, 0.05)
    b = discretize_nagata_normals(p1, p2, -n1, -n2, 0.05)
    np.testing.assert_allclose(a, b, atol=1e-15)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: discretize_nagata(*planar_arc(1, 0, 100, 290), 0.01), "second Nagata phase .* turns by 190"),
        (lambda: discretize_nagata(*planar_arc(1, 0, 200, 220), 0.01), "first Nagata phase .* less than 180"),
        (lambda: discretize_nagata([0, 0, 0], [1, 0, 0], [2, 0, 0], 0.01), "collinear"),
        (
            lambda: discretize_nagata_normals([0, 0, 0], [1, 0, 0], [0, 0, 2], [0, 0, 1], 0.1),
            "n1 must be a unit vector",
        ),
        (
            lambda: discretize_nagata_normals([0, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, 0], 0.1),
            "n2 must be a unit vector",
        ),
        (lambda: discretize_nagata_normals([0, 0, 0], [0, 0, 0], [0, 0, 1], [0, 0, 1], 0.1), "coincident"),
        (
            lambda: discretize_nagata_normals([0, 0, 0], [1, 0, 0], unit([-1, 0, 1]), unit([-1, 0, 1e-3]), 0.1),
            "turn back",
        ),
        (lambda: discretize_nagata(*planar_arc(1, 0, 30, 60), 0.0), "step must be a finite number of metres > 0"),
        (lambda: discretize_nagata(*planar_arc(1, 0, 30, 60), 0.1, spacing="even"), "spacing must be one of"),
        (lambda: discretize_nagata(*planar_arc(1, 0, 30, 60), 1e-7), "limit of 1,000,000"),
        (lambda: discretize_nagata(*planar_arc(1, 0, 30, 60), 1e-7, spacing="uniform"), "limit of 1,000,000"),
    ],
)
def test_nagata_errors(call, message):
    with pytest.raises(GeometryError, match=message):
        call()
