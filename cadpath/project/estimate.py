"""How many targets a document's paths will have, estimated from their segments' key points,
steps and tolerances before anything is discretized (see :mod:`cadpath.budget`). Edge segments
are counted when their part is read (:func:`cadpath.cad.edges.edge_segments`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cadpath import budget
from cadpath import tolerances as tol
from cadpath.project.schema import kept


def _circle(points: np.ndarray) -> tuple[float, float]:
    """(radius, swept angle through the three points) [m, rad]; (inf, 0) when they are collinear."""
    a, b, c = points
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    nn = float(n @ n)
    if nn <= 1e-30:
        return math.inf, 0.0
    centre = a + (np.cross(n, ab) * float(ac @ ac) + np.cross(ac, n) * float(ab @ ab)) / (2.0 * nn)
    r = float(np.linalg.norm(a - centre))
    u, w = a - centre, c - centre
    sweep = math.atan2(float(np.linalg.norm(np.cross(u, w))), float(u @ w)) % (2 * math.pi)
    # through b: the long way round when b is not between a and c
    if float(np.cross(u, b - centre) @ n) * float(np.cross(b - centre, w) @ n) < 0:
        sweep = 2 * math.pi - sweep
    return r, sweep


def segment_targets(seg: Any) -> float:
    """The targets of one segment document, estimated (an upper bound within a few per cent)."""
    if seg.kind == "edge" or not seg.points:
        return 0.0
    pts = np.asarray(seg.points, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):  # a length past 1e154 m: inf, refused by the budget
        chord = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    length, radius = chord, math.inf
    if len(pts) == 3:
        radius, sweep = _circle(pts)
        if math.isfinite(radius):
            length = max(chord, radius * sweep)
    elif seg.kind == "nagata":
        length, radius = 1.6 * chord, chord  # a quadratic bulging at most a chord off its chord
    n = length / seg.step
    if seg.tolerance is not None and math.isfinite(radius) and seg.kind != "linear":
        per_step = 2.0 * math.sqrt(max(2.0 * radius * seg.tolerance, 1e-300))  # the sagitta's chord
        n = max(n, length / per_step)
    if seg.angle_tolerance_deg is not None and seg.orientations is not None and len(seg.orientations) > 1:
        q = np.asarray(seg.orientations, dtype=np.float64)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        turn = float(np.sum(2.0 * np.arccos(np.clip(np.abs(np.sum(q[:-1] * q[1:], axis=1)), 0.0, 1.0))))
        n = max(n, math.degrees(turn) / seg.angle_tolerance_deg)
    return n + 1.0


def path_targets(path: Any) -> float:
    """The targets of one path document, estimated (each segment's estimate kept on it while it
    is unchanged: :meth:`~cadpath.project.schema.SegmentDoc.memo`)."""
    return float(sum(kept(path.segments, "targets", segment_targets)))


def budget_problems(doc: Any) -> list[str]:
    """``field: message`` lines for paths (and the whole document) past the target limits."""
    problems = []
    counts = {p.name: path_targets(p) for p in doc.paths}
    for i, p in enumerate(doc.paths):
        n = counts[p.name]
        if n > tol.MAX_TARGETS_PER_PATH:
            problems.append(
                f"paths[{i}]: path {p.name!r} would have about {n:,.0f} targets, more than the limit of "
                f"{tol.MAX_TARGETS_PER_PATH:,}; use larger steps or tolerances"
            )
    total = sum(counts.values())
    if not problems and total > budget.MAX_DOCUMENT_TARGETS:
        largest = ", ".join(f"{k!r} {v:,.0f}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1])[:3])
        problems.append(
            f"paths: the paths would have about {total:,.0f} targets together, more than the limit of "
            f"{budget.MAX_DOCUMENT_TARGETS:,} (largest: {largest}); use larger steps or fewer paths"
        )
    return problems


__all__ = ["budget_problems", "path_targets", "segment_targets"]
