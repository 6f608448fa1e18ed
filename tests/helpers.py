"""Shared test helpers: hypothesis strategies for points, rotations and well-conditioned triangles."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

coord = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord, coord).map(np.array)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (3, 3)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_arc(rng: np.random.Generator, max_sweep: float = 2 * np.pi * 0.97) -> tuple[np.ndarray, ...]:
    """Centre, radius, rotation, three arc points and their angles for a random arc in space."""
    centre = rng.uniform(-1, 1, 3)
    radius = rng.uniform(0.02, 2.0)
    rot = random_rotation(rng)
    sweep = rng.uniform(0.05, max_sweep)
    mid = rng.uniform(0.1, 0.9) * sweep
    angles = np.array([0.0, mid, sweep])
    local = np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], axis=1) * radius
    pts = centre + local @ rot.T
    return centre, np.array(radius), rot, pts[0], pts[1], pts[2], angles


def long_seam(doc, segments: int):
    """The demo document's first path (its seam) cut into ``segments`` straight segments along its
    first segment's chord, in place; returns that chord's ends (a, b)."""
    seam = doc.paths[0]
    first = seam.segments[0]
    a, b = np.asarray(first.points[0]), np.asarray(first.points[-1])
    pieces = []
    for k in range(segments):
        seg = first.model_copy(deep=True)
        seg.kind, seg.orientations = "linear", [first.orientations[0]]
        seg.points = [(a + (b - a) * k / segments).tolist(), (a + (b - a) * (k + 1) / segments).tolist()]
        pieces.append(seg)
    seam.segments = pieces
    return a, b
