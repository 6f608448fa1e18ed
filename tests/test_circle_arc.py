import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cadpath import GeometryError, circle_from_points, discretize_arc

from .helpers import random_arc, seeds


@given(seeds)
def test_circle_recovers_centre_radius_normal(seed):
    centre, radius, rot, p1, p2, p3, _ = random_arc(np.random.default_rng(seed))
    circle = circle_from_points(p1, p2, p3)
    np.testing.assert_allclose(circle.centre, centre, atol=1e-8 * max(1.0, float(radius)))
    assert circle.radius == pytest.approx(float(radius), rel=1e-8)
    np.testing.assert_allclose(circle.normal, rot[:, 2], atol=1e-8)


@given(seeds, st.sampled_from(["paper", "uniform"]))
def test_arc_targets_on_circle_and_between_ends(seed, spacing):
    rng = np.random.default_rng(seed)
    centre, radius, rot, p1, p2, p3, angles = random_arc(rng)
    r = float(radius)
    step = r * angles[2] / rng.uniform(2.0, 200.0)
    pts = discretize_arc(p1, p2, p3, step, spacing=spacing)
    np.testing.assert_array_equal(pts[0], p1)
    np.testing.assert_array_equal(pts[-1], p3)
    np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), r, rtol=1e-9)
    local = (pts - centre) @ rot
    np.testing.assert_allclose(local[:, 2], 0, atol=1e-9 * r)
    phi = np.unwrap(np.arctan2(local[:, 1], local[:, 0]))
    arc_steps = np.diff(phi) * r
    assert np.all(arc_steps > 0)  # monotonic, same direction as P1 -> P2 -> P3
    assert phi[-1] == pytest.approx(angles[2], abs=1e-9)
    if spacing == "paper":
        np.testing.assert_allclose(arc_steps[:-1], step, rtol=1e-7)
        assert arc_steps[-1] <= step * (1 + 1e-7)
    else:
        np.testing.assert_allclose(arc_steps, arc_steps[0], rtol=1e-7)
        assert arc_steps[0] <= step * (1 + 1e-9)
        assert len(pts) - 1 == int(np.ceil(r * angles[2] / step - 1e-9))


def test_arc_beyond_180_degrees_exact_count():
    # 270 degrees of a unit circle at step pi/4: eq. 7's arccos would give 90 degrees
    p1, p2, p3 = [1, 0, 0], [-1, 0, 0], [0, -1, 0]
    pts = discretize_arc(p1, p2, p3, np.pi / 4)
    assert len(pts) == 7
    np.testing.assert_allclose(pts[2], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(pts[4], [-1, 0, 0], atol=1e-15)


def test_arc_direction_follows_p2():
    pts = discretize_arc([1, 0, 0], [0, -1, 0], [-1, 0, 0], 0.1)
    assert np.all(pts[1:-1, 1] < 0)  # through -y, not +y


def test_arc_shorter_last_step_and_absorb():
    pts = discretize_arc([1, 0, 0], [0, 1, 0], [-1, 0, 0], 1.0)  # length pi: 1, 1, 1, 0.14159
    assert len(pts) == 5
    near = discretize_arc([1, 0, 0], [0, 1, 0], [-1, 0, 0], np.pi / 3 * (1 - 1e-8))  # remainder 3e-8 k
    assert len(near) == 4


@pytest.mark.parametrize(
    ("pts", "message"),
    [
        (([0, 0, 0], [1, 1, 1], [2, 2, 2]), "collinear: no circle"),
        (([0, 0, 0], [0, 0, 0], [1, 0, 0]), "P1 and P2 are coincident"),
        (([0, 0, 0], [1, 0, 0], [0, 0, 0]), "P1 and P3 are coincident"),
        (([0, 0, 0], [1, 0, 0], [np.inf, 0, 0]), "P3 must be finite"),
    ],
)
def test_circle_errors(pts, message):
    with pytest.raises(GeometryError, match=message):
        circle_from_points(*pts)
    with pytest.raises(GeometryError, match=message):
        discretize_arc(*pts, 0.01)


def test_arc_count_cap():
    with pytest.raises(GeometryError, match="limit of 1,000,000 per segment"):
        discretize_arc([1, 0, 0], [0, 1, 0], [-1, 0, 0], 1e-7)
