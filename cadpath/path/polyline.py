"""Distances to a dense polyline that stands for an exact curve (a CAD edge sampled within a
small fraction of the tolerance): the distance of targets from it, and the chord error of the
straight moves between targets measured against it rather than against a fit."""

from __future__ import annotations

from typing import Any

import numpy as np

from cadpath.checks import FloatArray

#: Points compared against all of a polyline's pieces at a time (bounds the memory).
_BLOCK = 256


def _segment_distances(points: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distance of each point (P, 3) to each segment a-b (S, 3), and the segment parameter of the
    nearest point on it in [0, 1], both shape (P, S)."""
    ab = b - a
    ap = points[:, None, :] - a[None]
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("psj,sj->ps", ap, ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.asarray(np.linalg.norm(points[:, None, :] - closest, axis=2)), t


def distance_to_polyline(points: Any, line: Any) -> FloatArray:
    """Distance of each point (P, 3) to a polyline (n, 3), shape (P,) [m]."""
    pts, ln = np.asarray(points, dtype=np.float64).reshape(-1, 3), np.asarray(line, dtype=np.float64)
    if len(ln) == 1:
        return np.asarray(np.linalg.norm(pts - ln[0], axis=1))
    out = np.empty(len(pts))
    for lo in range(0, len(pts), _BLOCK):
        out[lo : lo + _BLOCK] = _segment_distances(pts[lo : lo + _BLOCK], ln[:-1], ln[1:])[0].min(axis=1)
    return out


def polyline_parameters(points: Any, line: Any) -> FloatArray:
    """Arc length along the polyline (n, 3) of the nearest polyline point to each point (P, 3) [m]."""
    return _nearest_on(points, line)[0]


def _nearest_on(points: Any, line: Any) -> tuple[FloatArray, FloatArray]:
    """Arc length along the polyline of the nearest polyline point to each point, and that point."""
    pts, ln = np.asarray(points, dtype=np.float64).reshape(-1, 3), np.asarray(line, dtype=np.float64)
    lengths = np.linalg.norm(np.diff(ln, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    out = np.empty(len(pts))
    near = np.empty((len(pts), 3))
    for lo in range(0, len(pts), _BLOCK):
        d, t = _segment_distances(pts[lo : lo + _BLOCK], ln[:-1], ln[1:])
        k = np.argmin(d, axis=1)
        tk = t[np.arange(len(k)), k]
        out[lo : lo + _BLOCK] = cum[k] + tk * lengths[k]
        near[lo : lo + _BLOCK] = ln[k] + tk[:, None] * (ln[k + 1] - ln[k])
    return out, near


def chord_errors_against(points: Any, line: Any) -> FloatArray:
    """For each straight move between neighbouring targets ``points`` (N, 3), the largest distance
    of the exact curve ``line`` (n, 3, dense) between the two targets from that move [m], (N - 1,)."""
    pts, ln = np.asarray(points, dtype=np.float64).reshape(-1, 3), np.asarray(line, dtype=np.float64)
    if len(pts) < 2:
        return np.zeros(0)
    u, near = _nearest_on(pts, ln)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ln, axis=0), axis=1))])
    out = np.zeros(len(pts) - 1)
    for i in range(len(pts) - 1):
        lo, hi = sorted((u[i], u[i + 1]))
        # the curve between the targets' nearest points on it, those points included
        inside = np.vstack([near[i : i + 2], ln[(cum > lo) & (cum < hi)]])
        out[i] = float(_segment_distances(inside, pts[i : i + 1], pts[i + 1 : i + 2])[0].max())
    return out


__all__ = ["chord_errors_against", "distance_to_polyline", "polyline_parameters"]
