import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from cadpath import GeometryError, frame_from_points, invert_pose, transform_points

from .helpers import point, random_rotation, seeds


def test_frame_axes_closed_form():
    pose = frame_from_points([1, 2, 3], [3, 2, 3], [1, 5, 3])
    np.testing.assert_allclose(pose, [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], atol=1e-15)


def test_c_below_x_axis_flips_z():
    pose = frame_from_points([0, 0, 0], [1, 0, 0], [0.3, -2, 0])
    np.testing.assert_allclose(pose[:3, 1], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, -1], atol=1e-15)


@given(point, point, point)
def test_frame_is_orthonormal_right_handed_with_c_on_plus_y(a, b, c):
    ab, ac = b - a, c - a
    assume(np.linalg.norm(ab) > 1e-3 and np.linalg.norm(ac) > 1e-3)
    assume(np.linalg.norm(np.cross(ab, ac)) > 1e-3 * np.linalg.norm(ab) * np.linalg.norm(ac))
    pose = frame_from_points(a, b, c)
    rot = pose[:3, :3]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(pose[:3, 3], a)
    local = transform_points(invert_pose(pose), np.stack([a, b, c]))
    np.testing.assert_allclose(local[0], 0, atol=1e-12)
    assert local[1, 0] > 0 and abs(local[1, 1]) < 1e-9 and abs(local[1, 2]) < 1e-9  # B on +x
    assert local[2, 1] > 0 and abs(local[2, 2]) < 1e-9  # C in the +xOy half-plane


@given(seeds)
def test_invert_pose_round_trip(seed):
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (5, 1, 1))
    for p in poses:
        p[:3, :3] = random_rotation(rng)
        p[:3, 3] = rng.normal(size=3)
    inv = invert_pose(poses)
    np.testing.assert_allclose(inv @ poses, np.tile(np.eye(4), (5, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(invert_pose(poses[0]), np.linalg.inv(poses[0]), atol=1e-12)


@given(seeds, st.integers(1, 20))
def test_transform_points_matches_matrix_product(seed, n):
    rng = np.random.default_rng(seed)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = random_rotation(rng), rng.normal(size=3)
    pts = rng.normal(size=(n, 3))
    expected = (pose @ np.c_[pts, np.ones(n)].T).T[:, :3]
    np.testing.assert_allclose(transform_points(pose, pts), expected, atol=1e-12)
    np.testing.assert_allclose(transform_points(pose, pts[0]), expected[0], atol=1e-12)


@pytest.mark.parametrize(
    ("a", "b", "c", "message"),
    [
        ([0, 0, 0], [0, 0, 0], [0, 1, 0], "A and B .* coincident"),
        ([0, 0, 0], [1, 0, 0], [0, 0, 0], "A and C .* coincident"),
        ([0, 0, 0], [1, 0, 0], [3, 0, 0], "C .* lies on the x axis"),
        ([0, 0, np.nan], [1, 0, 0], [0, 1, 0], "A must be finite"),
        ([0, 0], [1, 0, 0], [0, 1, 0], r"A must have shape \(3,\), got shape \(2,\)"),
        ("abc", [1, 0, 0], [0, 1, 0], "A must be numeric"),
    ],
)
def test_frame_errors(a, b, c, message):
    with pytest.raises(GeometryError, match=message):
        frame_from_points(a, b, c)


def test_pose_shape_errors():
    with pytest.raises(GeometryError, match=r"pose must have shape \(N, 4, 4\)"):
        invert_pose(np.zeros((3, 3, 3)))
    with pytest.raises(GeometryError, match=r"points must have shape \(N, 3\)"):
        transform_points(np.eye(4), np.zeros((4, 2)))
