"""Pose helpers several layers need (the approach line, a turn about the tool axis, the rigid-pose
check): kept here, below them all, so that no layer imports upwards for them."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cadpath.checks import FloatArray, as_array, to_float_array
from cadpath.path.frames import check_rigid


def check_poses(value: Any, name: str = "poses") -> FloatArray:
    """Rigid homogeneous poses, shape (N, 4, 4) (a single (4, 4) becomes (1, 4, 4))."""
    arr = (
        to_float_array(value, name, "poses, shape (N, 4, 4)") if isinstance(value, (list, tuple, np.ndarray)) else value
    )
    single = isinstance(arr, np.ndarray) and arr.ndim == 2
    poses = as_array(arr, name, (4, 4))[None] if single else as_array(arr, name, (None, 4, 4))
    check_rigid(poses, name)
    return poses


def approach_pose(first: FloatArray, distance: float) -> FloatArray:
    """The approach point: ``distance`` [m] back from the first target along its tool z axis."""
    out = np.array(first, dtype=np.float64)
    out[:3, 3] = first[:3, 3] - distance * first[:3, 2]
    return out


def approach_line(start: FloatArray, distance: float, step: float) -> FloatArray:
    """Poses from ``start`` (excluded) back along its tool z by ``distance`` [m] (included), at
    most ``step`` [m] apart, shape (M, 4, 4); none for a distance of 0."""
    if distance <= 0:
        return np.zeros((0, 4, 4))
    n = max(1, math.ceil(distance / step))
    return np.stack([approach_pose(start, distance * f) for f in np.linspace(0.0, 1.0, n + 1)[1:]])


def rotate_about_tool_z(poses: FloatArray, angles: FloatArray) -> FloatArray:
    """Poses (N, 4, 4) turned about their own tool z by ``angles`` (N,) [rad]: ``T Rz(angle)``."""
    c, s = np.cos(angles), np.sin(angles)
    rz = np.zeros((len(angles), 4, 4))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1] = c, -s, s, c
    rz[:, 2, 2] = rz[:, 3, 3] = 1.0
    return poses @ rz


__all__ = ["approach_line", "approach_pose", "check_poses", "rotate_about_tool_z"]
