"""Orientation conventions of robot files, converted with scipy's ``Rotation``.

- quaternion: ``w, x, y, z`` (ABB, our own), sign chosen with w >= 0;
- KUKA A, B, C: intrinsic Z-Y-X Euler angles in degrees, ``R = Rz(A) Ry(B) Rx(C)``;
- Fanuc-style W, P, R: extrinsic X-Y-Z Euler angles in degrees, ``R = Rz(R) Ry(P) Rx(W)``;
- UR rotation vector: axis times angle [rad], angle in [0, pi].
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

from cadpath.checks import FloatArray
from cadpath.options import ROTATIONS  # re-exported


def quaternions(rot: FloatArray) -> FloatArray:
    """``wxyz`` with w >= 0, shape (N, 4), from rotation matrices (N, 3, 3)."""
    q = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    return np.where(q[:, :1] < 0.0, -q, q)


def euler_zyx_deg(rot: FloatArray) -> FloatArray:
    """KUKA A, B, C [deg], shape (N, 3): ``R = Rz(A) Ry(B) Rx(C)``; at B = +-90 deg, C = 0."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: scipy sets the last angle to 0
        return Rotation.from_matrix(rot).as_euler("ZYX", degrees=True)


def euler_xyz_deg(rot: FloatArray) -> FloatArray:
    """W, P, R [deg], shape (N, 3): extrinsic x-y-z, ``R = Rz(R) Ry(P) Rx(W)``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(rot).as_euler("xyz", degrees=True)


def rotvecs(rot: FloatArray) -> FloatArray:
    """UR rotation vectors [rad], shape (N, 3)."""
    return Rotation.from_matrix(rot).as_rotvec()


def convert(rot: FloatArray, kind: str) -> FloatArray:
    """Rotations (N, 3, 3) in one of :data:`ROTATIONS`."""
    table = {"quaternion": quaternions, "euler_zyx": euler_zyx_deg, "euler_xyz": euler_xyz_deg, "rotvec": rotvecs}
    if kind not in table:
        raise ValueError(f"rotation must be one of {', '.join(ROTATIONS)}, got {kind!r}")
    return table[kind](rot)


def matrices(values: FloatArray, kind: str) -> FloatArray:
    """Inverse of :func:`convert`: rotation matrices (N, 3, 3)."""
    if kind == "quaternion":
        return Rotation.from_quat(values, scalar_first=True).as_matrix()
    if kind == "euler_zyx":
        return Rotation.from_euler("ZYX", values, degrees=True).as_matrix()
    if kind == "euler_xyz":
        return Rotation.from_euler("xyz", values, degrees=True).as_matrix()
    if kind == "rotvec":
        return Rotation.from_rotvec(values).as_matrix()
    raise ValueError(f"rotation must be one of {', '.join(ROTATIONS)}, got {kind!r}")
