"""Readable text summaries of discretized paths (used by the command line)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.path.deviation import segment_deviation
from cadpath.path.targets import Path, Targets


@dataclass(frozen=True)
class SegmentRow:
    """Statistics of one segment's targets (junction target with the previous segment included)."""

    index: int
    kind: str
    targets: int
    length: float
    """Arc length [m]."""
    step_min: float
    """Shortest straight-line step [m]."""
    step_mean: float
    step_max: float
    deviation_max: float | None
    """Largest distance of a target from the intended line or circle [m]; None for a two-point Nagata curve."""
    chord_max: float | None = None
    """Largest chord error: distance of the intended curve from a straight move between targets [m]."""


def segment_rows(path: Path, targets: Targets, surface: Any = None) -> list[SegmentRow]:
    """One :class:`SegmentRow` per segment of ``path``; with ``surface`` (a
    :class:`~cadpath.cell.Cell`) a curve from surface normals is measured from the surface."""
    rows = []
    for i, seg in enumerate(path.segments):
        idx = np.flatnonzero(targets.segment == i)
        if i > 0:
            idx = np.concatenate([[idx[0] - 1], idx])
        pts = targets.positions[idx]
        steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        dev = segment_deviation(seg, pts)
        if dev is None and surface is not None:
            on_surface, _ = surface.surface_along(pts, targets.poses[idx, :3, 2])  # along the tool axis
            dev = np.linalg.norm(pts - on_surface, axis=1)
        chord = None if targets.chord is None else targets.chord[idx[:-1]]
        kind = seg.kind if seg.kind != "nagata" else f"nagata ({'normals' if len(seg.points) == 2 else '3 points'})"
        rows.append(
            SegmentRow(
                i,
                kind,
                len(pts),
                float(targets.s[idx[-1]] - targets.s[idx[0]]),
                float(steps.min()),
                float(steps.mean()),
                float(steps.max()),
                None if dev is None else float(np.max(np.abs(dev))),
                None if chord is None or not len(chord) else float(np.max(chord)),
            )
        )
    return rows


def format_summary(path: Path, targets: Targets, surface: Any = None) -> str:
    """A fixed-width table of :func:`segment_rows` in millimetres, and the totals."""
    head = (
        f"{'#':>2}  {'kind':<20}{'targets':>8}{'length mm':>11}{'step min':>10}{'mean':>8}{'max':>8}{'max dev mm':>12}"
        f"{'chord mm':>10}"
    )
    lines = [f"path {path.name!r}", head, "-" * len(head)]
    for r in segment_rows(path, targets, surface):
        dev = "n/a" if r.deviation_max is None else f"{r.deviation_max * 1e3:.4f}"
        chord = "n/a" if r.chord_max is None else f"{r.chord_max * 1e3:.4f}"
        lines.append(
            f"{r.index:>2}  {r.kind:<20}{r.targets:>8}{r.length * 1e3:>11.2f}{r.step_min * 1e3:>10.3f}"
            f"{r.step_mean * 1e3:>8.3f}{r.step_max * 1e3:>8.3f}{dev:>12}{chord:>10}"
        )
    steps = targets.steps
    lines.append("-" * len(head))
    lines.append(
        f"    {'total':<20}{len(targets):>8}{targets.s[-1] * 1e3:>11.2f}{steps.min() * 1e3:>10.3f}"
        f"{steps.mean() * 1e3:>8.3f}{steps.max() * 1e3:>8.3f}"
    )
    if targets.chord is not None and len(targets.chord):
        lines[-1] += f"{'':>12}{float(np.max(targets.chord)) * 1e3:>10.4f}"
    lines.append(
        "steps: straight-line distance between targets; dev: distance of the targets from the intended line or"
    )
    where = "" if surface is not None else ", n/a without the cell"
    lines.append(
        f"circle (the exact edge for pieces of a CAD edge), or from the surface for curves from surface normals{where};"
    )
    lines.append(
        "chord: the error the robot makes between targets, the largest distance of the intended curve (the exact"
    )
    lines.append("edge for pieces of a CAD edge) from the straight move")
    return "\n".join(lines)
