import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from cadpath import GeometryError, slerp

from .helpers import seeds


def eq21_written_out(q0, qn, t):
    """Eq. 21 with the arc-length weight t in place of (k - 1)/(n - 1), shortest path."""
    if q0 @ qn < 0:
        qn = -qn
    theta = np.arccos(np.clip(q0 @ qn, -1, 1))  # eq. 22
    return (np.sin((1 - t) * theta) / np.sin(theta)) * q0 + (np.sin(t * theta) / np.sin(theta)) * qn


def random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@given(seeds)
def test_slerp_matches_eq21_and_scipy(seed):
    rng = np.random.default_rng(seed)
    q0, q1 = random_quat(rng), random_quat(rng)
    t = np.sort(rng.uniform(0, 1, 17))
    ours = slerp(q0, q1, t)
    expected = np.stack([eq21_written_out(q0, q1, ti) for ti in t])
    np.testing.assert_allclose(ours, expected, atol=1e-12)
    rots = Rotation.from_quat(np.stack([q0, q1]), scalar_first=True)
    ref = Slerp([0.0, 1.0], rots)(t).as_quat(scalar_first=True)
    same_sign = np.sign(np.sum(ref * ours, axis=1))[:, None]
    np.testing.assert_allclose(ours, ref * same_sign, atol=1e-9)


@given(seeds)
def test_slerp_constant_angular_rate_and_unit(seed):
    rng = np.random.default_rng(seed)
    q0, q1 = random_quat(rng), random_quat(rng)
    t = np.linspace(0, 1, 11)
    q = slerp(q0, q1, t)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1, atol=1e-15)
    angles = 2 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), -1, 1))
    np.testing.assert_allclose(angles, angles[0], atol=1e-7)
    np.testing.assert_allclose(q[0], q0, atol=1e-15)


def test_slerp_shortest_path():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = -np.array([np.cos(0.1), np.sin(0.1), 0, 0])  # same rotation as +q1: 0.2 rad about x
    mid = slerp(q0, q1, [0.5])[0]
    np.testing.assert_allclose(mid, [np.cos(0.05), np.sin(0.05), 0, 0], atol=1e-15)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-7, 2e-6])
def test_slerp_stable_for_tiny_angles(angle):
    q0 = np.array([1.0, 0, 0, 0])
    q1 = np.array([np.cos(angle / 2), 0, 0, np.sin(angle / 2)])
    q = slerp(q0, q1, np.linspace(0, 1, 5))
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(q[:, 3], np.sin(np.linspace(0, 1, 5) * angle / 2), atol=1e-18)


@given(st.floats(-1e-3, 2.0))
def test_slerp_rejects_fractions_outside_unit_interval(t):
    if 0.0 <= t <= 1.0:
        assert slerp([1, 0, 0, 0], [0, 1, 0, 0], [t]).shape == (1, 4)
    else:
        with pytest.raises(GeometryError, match=r"fractions must lie in \[0, 1\]"):
            slerp([1, 0, 0, 0], [0, 1, 0, 0], [t])


@pytest.mark.parametrize(
    ("q0", "message"),
    [
        ([1, 1, 0, 0], "q0 must be unit quaternions .* norm 1.41421"),
        ([1, 0, 0], r"q0 must have shape \(4,\), got shape \(3,\)"),
        ([np.nan, 0, 0, 1], "finite"),
    ],
)
def test_slerp_errors(q0, message):
    with pytest.raises(GeometryError, match=message):
        slerp(q0, [1, 0, 0, 0], [0.5])


@given(seeds, st.sampled_from([1, 5, 8192, 8193, 20000]))
def test_poses_from_matches_scipy(seed, n):
    from cadpath.path.orientation import poses_from

    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.normal(size=(n, 3))
    poses = poses_from(p, q)
    np.testing.assert_allclose(poses[:, :3, :3], Rotation.from_quat(q, scalar_first=True).as_matrix(), atol=1e-14)
    np.testing.assert_array_equal(poses[:, :3, 3], p)
    np.testing.assert_array_equal(poses[:, 3], np.tile([0.0, 0, 0, 1], (n, 1)))


@given(seeds)
def test_slerp_pair_matches_slerp(seed):
    from cadpath.path.orientation import slerp_pair

    rng = np.random.default_rng(seed)
    a, b = random_quat(rng), random_quat(rng)
    t = rng.uniform(0, 1, 9)
    np.testing.assert_allclose(slerp_pair(a, b, t), slerp(a, b, t), atol=1e-13)
