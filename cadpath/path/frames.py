"""Work frames from three points and rigid transforms: eqs 1-3 of the paper (section 2.2).

Poses are 4x4 homogeneous float64 matrices; ``T_a_b`` is the pose of frame b in frame a, so
``p_a = T_a_b @ p_b``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, _show, as_array, as_point, check_finite_result, distinct, to_float_array
from cadpath.errors import GeometryError


def frame_from_points(a: Any, b: Any, c: Any) -> FloatArray:
    """Pose of the frame defined by three points, eq. 1.

    A is the origin, B lies on the +x axis and C in the +xOy half-plane (y > 0)::

        x = AB / |AB|,   z = (AB x AC) / |AB x AC|,   y = z x x

    Args:
        a, b, c: points, shape (3,), in the parent frame L [m].

    Returns:
        ``T_L_M``, shape (4, 4): the new frame M expressed in L.

    Raises:
        GeometryError: coincident points (|AB| or |AC| below 1e-9 m) or collinear points.
    """
    pa, pb, pc = as_point(a, "A"), as_point(b, "B"), as_point(c, "C")
    ab_len = distinct(pa, pb, "A and B (origin and +x point)")
    ac_len = distinct(pa, pc, "A and C (origin and xOy point)")
    ab, ac = pb - pa, pc - pa
    e = np.cross(ab, ac)
    e_len = float(np.linalg.norm(e))
    check_finite_result([ab_len, ac_len, e_len], "frame_from_points")
    if e_len <= tol.COLLINEAR * ab_len * ac_len:
        raise GeometryError(
            f"C {_show(pc)} lies on the x axis through A {_show(pa)} and B {_show(pb)}; "
            "C must be off that line, on the +y side of the new frame"
        )
    x = ab / ab_len
    z = e / e_len
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, y, z, pa
    return pose


def _as_poses(value: Any, name: str) -> tuple[FloatArray, bool]:
    arr = (
        to_float_array(value, name, "poses, shape (N, 4, 4)") if isinstance(value, (list, tuple, np.ndarray)) else value
    )
    single = isinstance(arr, np.ndarray) and arr.ndim == 2
    poses = as_array(arr, name, (4, 4)) if single else as_array(arr, name, (None, 4, 4))
    return (poses[None] if single else poses), single


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def check_rigid(poses: FloatArray, name: str) -> None:
    """Refuse a matrix that is not a rigid motion (scaled, sheared, mirrored, or a bad last row)."""
    with np.errstate(all="ignore"):  # a huge value overflows: not finite, so refused below
        ortho, det = _rigidity(poses)
    bottom = np.max(np.abs(poses[:, 3] - [0.0, 0.0, 0.0, 1.0]), axis=1, initial=0.0)
    bad = np.flatnonzero(~(ortho <= 1e-6) | ~(det >= 0.0) | ~(bottom <= 1e-12))  # NaN is bad too
    if bad.size:
        i = int(bad[0])
        raise GeometryError(
            f"{name}[{i}] is not a rigid pose (rotation orthonormal to 1e-6 with det +1, last row 0 0 0 1): "
            f"|R^T R - I| = {ortho[i]:.3g}, det R = {det[i]:.6g}, last row {_show(poses[i, 3])}"
        )


def _rigidity(poses: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``max |R^T R - I|`` and ``det R`` of each pose."""
    if len(poses) > 2048:
        # many poses: the columns' dot products (R^T R is symmetric: six of them) and
        # det R = c0 . (c1 x c2) as plain array arithmetic, a third of a batched einsum and det
        c0, c1, c2 = poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2]
        ortho = np.zeros(len(poses))
        for a, b, unit in ((c0, c0, 1.0), (c1, c1, 1.0), (c2, c2, 1.0), (c0, c1, 0.0), (c0, c2, 0.0), (c1, c2, 0.0)):
            np.maximum(ortho, np.abs(_dot(a, b) - unit), out=ortho)
        det = _dot(c0, np.cross(c1, c2))
    else:  # a few: fewer, larger operations
        rot = poses[:, :3, :3]
        gram = np.matmul(np.swapaxes(rot, 1, 2), rot) - np.eye(3)
        ortho = np.abs(gram, out=gram).max(axis=(1, 2), initial=0.0)
        a, b, c = rot[:, 0], rot[:, 1], rot[:, 2]
        det = (
            a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
            - a[:, 1] * (b[:, 0] * c[:, 2] - b[:, 2] * c[:, 0])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
        )
    return ortho, det


def invert_pose(pose: Any) -> FloatArray:
    """Inverse of a rigid pose, eq. 2: ``[R^T, -R^T p; 0, 1]``.

    Args:
        pose: ``T_a_b``, shape (4, 4) or (N, 4, 4).

    Returns:
        ``T_b_a`` with the same shape.
    """
    poses, single = _as_poses(pose, "pose")
    check_rigid(poses, "pose")
    rot_t = np.swapaxes(poses[:, :3, :3], 1, 2)
    out = np.zeros_like(poses)
    out[:, :3, :3] = rot_t
    out[:, :3, 3] = -np.einsum("nij,nj->ni", rot_t, poses[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out[0] if single else out


def transform_points(pose: Any, points: Any) -> FloatArray:
    """Apply a pose to points, eq. 3: ``p_a = T_a_b @ p_b``.

    Args:
        pose: ``T_a_b``, shape (4, 4).
        points: ``p_b``, shape (N, 3) or (3,) [m].

    Returns:
        ``p_a`` with the shape of ``points`` [m].
    """
    t = as_array(pose, "pose", (4, 4))
    pts = to_float_array(points, "points", "points, shape (N, 3) [m]")
    single = pts.ndim == 1
    p = as_array(pts[None] if single else pts, "points", (None, 3))
    out = check_finite_result(p @ t[:3, :3].T + t[:3, 3], "transform_points")
    return out[0] if single else out
