"""Tool orientation along a path: Slerp, eqs 21-22 of the paper (section 3.4).

Quaternions are ``wxyz`` (scalar first) unit quaternions.

As printed, eq. 21's weight ``(k - 1)/(n - 1)`` for ``k = 1 .. n-1`` repeats Q0 at k = 1 and never
reaches Qn. The paper's intent is orientation change proportional to position change, so the
weight here is each target's arc-length fraction ``t`` between two key orientations::

    theta = arccos(Q0 . Qn)                                                   (eq. 22)
    Q(t) = sin((1 - t) theta) / sin(theta) Q0 + sin(t theta) / sin(theta) Qn   (eq. 21)

with Qn negated first when ``Q0 . Qn < 0`` (the shortest of the two equivalent rotations), and
normalised linear interpolation when theta < 1e-6, where the two agree to O(theta^3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, _show, as_array, to_float_array
from cadpath.compiled import FROM, Compiled, prange
from cadpath.errors import GeometryError

_SMALL_ANGLE = 1e-6


def as_quaternions(value: Any, name: str) -> FloatArray:
    """Unit ``wxyz`` quaternions, shape (N, 4) (a single (4,) becomes (1, 4)), renormalised."""
    arr = (
        to_float_array(value, name, "unit quaternions (w, x, y, z)")
        if isinstance(value, (list, tuple, np.ndarray))
        else value
    )
    q = (
        as_array(arr, name, (4,))[None]
        if isinstance(arr, np.ndarray) and arr.ndim == 1
        else as_array(arr, name, (None, 4))
    )
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > tol.UNIT_NORMAL)
    if bad.size:
        raise GeometryError(
            f"{name} must be unit quaternions (w, x, y, z) with norm 1 +- {tol.UNIT_NORMAL:g}; "
            f"entry {bad[0]} is {_show(q[bad[0]])} with norm {norms[bad[0]]:.9g}"
        )
    return q / norms[:, None]


def slerp(q0: Any, q1: Any, fractions: Any) -> FloatArray:
    """Spherical linear interpolation between unit quaternions (eqs 21-22, shortest path).

    Args:
        q0: start orientation(s), ``wxyz``, shape (4,) or (N, 4).
        q1: end orientation(s), ``wxyz``, shape (4,) or (N, 4).
        fractions: interpolation weights t in [0, 1], shape (N,) (0 gives q0, 1 gives +-q1).

    Returns:
        Interpolated unit quaternions, ``wxyz``, shape (N, 4).
    """
    a, b = as_quaternions(q0, "q0"), as_quaternions(q1, "q1")
    t = as_array(np.atleast_1d(to_float_array(fractions, "fractions", "numbers from 0 to 1")), "fractions", (None,))
    if t.size and (t.min() < 0.0 or t.max() > 1.0):
        raise GeometryError(f"fractions must lie in [0, 1], got values from {t.min():.9g} to {t.max():.9g}")
    return slerp_unchecked(a, b, t)


def slerp_unchecked(a: FloatArray, b: FloatArray, t: FloatArray) -> FloatArray:
    """:func:`slerp` on validated (N|1, 4) unit quaternions and (N,) fractions."""
    dot = np.sum(a * b, axis=-1)
    b = np.where((dot < 0.0)[..., None], -b, b)
    theta = np.arccos(np.minimum(np.abs(dot), 1.0))
    return _weighted(a, b, np.broadcast_to(theta, t.shape), t)


def slerp_pair(a: FloatArray, b: FloatArray, t: FloatArray) -> FloatArray:
    """Eqs 21-22 between one pair of unit quaternions, shape (4,), at fractions ``t`` (M,).

    The angle is computed once, so the work per target is two sines and a weighted sum.

    Returns:
        ``wxyz`` unit quaternions, shape (M, 4).
    """
    a, b, theta, inv, small = slerp_params(a, b)
    if small:
        q = np.multiply.outer(1.0 - t, a) + np.multiply.outer(t, b)
        return q / np.linalg.norm(q, axis=1, keepdims=True)
    return np.multiply.outer(np.sin((1.0 - t) * theta) * inv, a) + np.multiply.outer(np.sin(t * theta) * inv, b)


def slerp_params(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, float, float, bool]:
    """What :func:`slerp_pair` computes once per pair: ``(a, b on a's side, angle [rad], 1 /
    sin(angle), below 1e-6 rad: normalised linear interpolation)``."""
    dot = float(a @ b)
    if dot < 0.0:
        b, dot = -b, -dot
    theta = float(np.arccos(min(dot, 1.0)))
    if theta < _SMALL_ANGLE:
        return a, b, theta, 0.0, True
    return a, b, theta, float(1.0 / np.sin(theta)), False


def _weighted(a: FloatArray, b: FloatArray, theta: FloatArray, t: FloatArray) -> FloatArray:
    """Eq. 21 for each row, with normalised linear interpolation below 1e-6 rad."""
    small = theta < _SMALL_ANGLE
    if np.any(small):
        sin_theta = np.where(small, 1.0, np.sin(theta))
        w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / sin_theta)
        w1 = np.where(small, t, np.sin(t * theta) / sin_theta)
    else:
        inv = 1.0 / np.sin(theta)
        w0 = np.sin((1.0 - t) * theta) * inv
        w1 = np.sin(t * theta) * inv
    q = w0[:, None] * a + w1[:, None] * b
    if np.any(small):
        q /= np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
    return q


def matrices_from_quaternions(q: FloatArray) -> FloatArray:
    """Rotation matrices, shape (N, 3, 3), from ``wxyz`` quaternions, shape (N, 4)."""
    return Rotation.from_quat(q, scalar_first=True).as_matrix()


def quaternions_from_matrices(rot: FloatArray) -> FloatArray:
    """``wxyz`` unit quaternions with w >= 0, shape (N, 4), from rotations, shape (N, 3, 3)."""
    q = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    return np.where(q[:, :1] < 0.0, -q, q)


_CHUNK = 8192


def poses_from(positions: FloatArray, quaternions: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """Homogeneous poses, shape (N, 4, 4), from positions (N, 3) [m] and unit ``wxyz`` (N, 4).

    The rotation is the standard quaternion matrix (the same as scipy's ``Rotation.as_matrix``,
    tested against it), written block by block through a small cache-resident buffer: at 10^6
    targets that is about 3x faster than going through ``Rotation`` (which copies, renormalises
    and writes the output with a stride). ``out`` (N, 4, 4), when given, is written and returned.
    """
    n = len(positions)
    poses = np.empty((n, 4, 4)) if out is None else out
    if n >= COMPILED_FROM and poses.flags.c_contiguous:
        _POSES(
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(quaternions, dtype=np.float64),
            poses,
        )
        return poses
    block = np.empty((min(n, _CHUNK), 16))
    block[:, 12:15] = 0.0
    block[:, 15] = 1.0
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        b = block[: stop - start]
        w, x, y, z = quaternions[start:stop].T
        xx, yy, zz = x * x, y * y, z * z
        xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
        b[:, 0] = 1.0 - 2.0 * (yy + zz)
        b[:, 1] = 2.0 * (xy - wz)
        b[:, 2] = 2.0 * (xz + wy)
        b[:, 4] = 2.0 * (xy + wz)
        b[:, 5] = 1.0 - 2.0 * (xx + zz)
        b[:, 6] = 2.0 * (yz - wx)
        b[:, 8] = 2.0 * (xz - wy)
        b[:, 9] = 2.0 * (yz + wx)
        b[:, 10] = 1.0 - 2.0 * (xx + yy)
        b[:, 3:12:4] = positions[start:stop]
        poses[start:stop].reshape(-1, 16)[:] = b
    return poses


#: From this many poses on, :func:`poses_from` writes them in one compiled pass (the same
#: arithmetic; below it the first call's loading would cost more than it saves).
COMPILED_FROM = FROM


def _poses(positions: FloatArray, quaternions: FloatArray, out: FloatArray) -> None:
    """:func:`poses_from`'s arithmetic, target by target, straight into ``out`` (N, 4, 4)."""
    for i in prange(len(positions)):
        w, x, y, z = quaternions[i, 0], quaternions[i, 1], quaternions[i, 2], quaternions[i, 3]
        xx, yy, zz = x * x, y * y, z * z
        xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
        out[i, 0, 0] = 1.0 - 2.0 * (yy + zz)
        out[i, 0, 1] = 2.0 * (xy - wz)
        out[i, 0, 2] = 2.0 * (xz + wy)
        out[i, 1, 0] = 2.0 * (xy + wz)
        out[i, 1, 1] = 1.0 - 2.0 * (xx + zz)
        out[i, 1, 2] = 2.0 * (yz - wx)
        out[i, 2, 0] = 2.0 * (xz - wy)
        out[i, 2, 1] = 2.0 * (yz + wx)
        out[i, 2, 2] = 1.0 - 2.0 * (xx + yy)
        out[i, 0, 3] = positions[i, 0]
        out[i, 1, 3] = positions[i, 1]
        out[i, 2, 3] = positions[i, 2]
        out[i, 3, 0] = 0.0
        out[i, 3, 1] = 0.0
        out[i, 3, 2] = 0.0
        out[i, 3, 3] = 1.0


_POSES = Compiled(_poses, parallel=True)


def rotations_from_approach(approach: FloatArray, x_hint: FloatArray) -> FloatArray:
    """Tool rotations (N, 3, 3) whose z axis is ``approach`` and x axis lies nearest ``x_hint``.

    Args:
        approach: tool z directions, shape (N, 3) (normalised here).
        x_hint: preferred tool x directions, shape (N, 3), e.g. the path tangent; where it is
            (nearly) parallel to z, world x or y is used instead.

    Returns:
        Right-handed rotation matrices, shape (N, 3, 3), columns x, y, z.
    """
    z = approach / np.linalg.norm(approach, axis=1, keepdims=True)
    x = x_hint - np.sum(x_hint * z, axis=1, keepdims=True) * z
    norm = np.linalg.norm(x, axis=1)
    weak = norm < 1e-6
    if np.any(weak):
        fallback = np.where(np.abs(z[weak, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        fx = fallback - np.sum(fallback * z[weak], axis=1, keepdims=True) * z[weak]
        x[weak] = fx
        norm = np.linalg.norm(x, axis=1)
    x = x / norm[:, None]
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)
