"""Paths from exact B-rep edges, and feature edges (concave, convex, smooth).

An edge becomes segments of the paper's kinds: a line a linear segment (eqs 4-5), a circle or
circular arc exact arc segments (eqs 6-10) of at most 120 degrees each, any other edge two-point
Nagata segments (eqs 13-20) with the face's exact normals at their ends, split until the targets
and the straight moves between them are all within the tolerance of the exact edge. The tool axis
is the inward normal of the chosen face (or the bisector of both faces, for seams) and tool x
is the part's x axis across it on a planar face (so corners do not spin the wrist; a segment's
``tool_x`` "tangent" makes it follow the travel) and along the edge on a curved face.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from cadpath import tolerances as tol
from cadpath.budget import MIN_EDGE_STEP, MIN_EDGE_TOLERANCE, refuse_over
from cadpath.cad.brep import BRepPart, CadError, Edge
from cadpath.checks import FloatArray, check_step, check_tolerance
from cadpath.errors import GeometryError
from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.path.polyline import distance_to_polyline
from cadpath.path.segments import ArcSegment, LinearSegment, NagataSegment, Segment
from cadpath.path.targets import Path

#: Tolerance of the Nagata fit to a free-form edge when none is given [m].
FIT_TOLERANCE = 1e-4
#: Edge ends closer than this meet [m].
JOIN = 1e-6
#: Largest arc segment cut from a circle [rad].
MAX_ARC = 2.0 * np.pi / 3.0
#: Two faces whose normals are closer than this along an edge meet smoothly [rad].
SMOOTH = np.radians(1.0)
#: Deepest halving of a free-form edge before the fit is given up.
MAX_SPLITS = 12

FaceChoice = int | str | None


def _default_face(part: BRepPart, edge: Edge) -> int:
    if not edge.faces:
        raise CadError(f"edge {edge.index} of {part.name!r} bounds no face: it gives no tool axis")
    planar = [f for f in edge.faces if part.faces[f].kind == "plane"]
    return planar[0] if planar else edge.faces[0]


def _inward(part: BRepPart, edge: Edge, face: FaceChoice, points: FloatArray) -> FloatArray:
    """The tool axis at edge points (n, 3): the chosen face's inward normal, or the faces' bisector."""
    if face == "bisector":
        if len(edge.faces) < 2:
            raise CadError(f"edge {edge.index} bounds one face: there is no bisector; choose the face")
        n = sum(-part.faces[f].normals(points) for f in edge.faces[:2])
        return np.asarray(n / np.linalg.norm(n, axis=1, keepdims=True))
    f = _default_face(part, edge) if face is None else face
    if not isinstance(f, (int, np.integer)) or f not in edge.faces:
        raise CadError(
            f"face {face!r} is not a face of edge {edge.index} (its faces: {', '.join(map(str, edge.faces))}); "
            "give one of them, 'bisector' or None"
        )
    return -part.faces[int(f)].normals(points)


def _orientations(axis: FloatArray, tangent: FloatArray) -> FloatArray:
    return quaternions_from_matrices(rotations_from_approach(axis, tangent))


def edge_segments(
    part: BRepPart,
    edge_index: int,
    *,
    step: float,
    tolerance: float | None = None,
    face: FaceChoice = None,
    reverse: bool = False,
    spacing: str = "paper",
    u_range: tuple[float, float] | None = None,
    pose: FloatArray | None = None,
) -> list[Segment]:
    """The segments that follow one edge exactly (see the module docstring).

    Args:
        part: the B-rep part.
        edge_index: which edge.
        step: distance k between targets [m].
        tolerance: largest distance of the targets and of the moves between them from the exact
            edge [m]; None: the step alone for lines and arcs, :data:`FIT_TOLERANCE` for the
            Nagata fit of other edges.
        face: the face whose inward normal is the tool axis (an index among the edge's faces),
            "bisector", or None (the planar face, else the first).
        reverse: run from the edge's end to its start.
        u_range: a part of the edge, as curve parameters within the edge's own range.
        pose: ``T_world_part`` (4, 4); None for the identity.
    """
    step = check_step(step)
    tolerance = check_tolerance(tolerance)
    if step < MIN_EDGE_STEP:
        raise CadError(f"the step along an edge must be at least {MIN_EDGE_STEP * 1e3:g} mm, got {step!r} m")
    if tolerance is not None and tolerance < MIN_EDGE_TOLERANCE:
        raise CadError(f"an edge's tolerance must be at least {MIN_EDGE_TOLERANCE * 1e3:g} mm, got {tolerance!r} m")
    edge = part.edge(edge_index)
    refuse_over(f"targets along edge {edge.index}", edge.length / step, tol.MAX_TARGETS_PER_PATH, "use a larger step")
    if edge._curve is None:
        raise CadError(f"edge {edge.index} of {part.name!r} is degenerate (a point); it has no path")
    u0, u1 = (edge.first, edge.last) if u_range is None else (float(u_range[0]), float(u_range[1]))
    lo, hi = min(edge.first, edge.last), max(edge.first, edge.last)
    if not (lo - 1e-12 <= min(u0, u1) and max(u0, u1) <= hi + 1e-12) or u0 == u1:
        raise CadError(f"u_range {u_range!r} must be two different parameters within the edge's [{lo:.6g}, {hi:.6g}]")
    if reverse:
        u0, u1 = u1, u0
    place = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64)
    rot, shift = place[:3, :3], place[:3, 3]
    sign = 1.0 if u1 > u0 else -1.0

    if (
        face is not None
        and face != "bisector"
        and (isinstance(face, bool) or not isinstance(face, (int, np.integer)) or int(face) not in edge.faces)
    ):
        raise CadError(
            f"face {face!r} is not a face of edge {edge.index} (its faces: {', '.join(map(str, edge.faces))}); "
            "give one of them, 'bisector' or None"
        )
    chosen = edge.faces if face == "bisector" else [_default_face(part, edge) if face is None else face]
    planar = all(isinstance(f, (int, np.integer)) and part.faces[int(f)].kind == "plane" for f in chosen)

    def keys(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        p = edge.points(u)
        axis = _inward(part, edge, face, p) @ rot.T
        tangent = sign * edge.tangents(u) @ rot.T
        # the Nagata curve's normals: across the edge within the face (the face normal turned
        # about the edge by 90 degrees), so that its end tangents follow the edge's
        side = np.cross(tangent, axis)
        # tool x: the part's x axis across the tool axis (its y where x is along the axis), the
        # same all round the edge so that corners do not spin the wrist; tool_x "tangent" turns it
        hint = np.where(np.abs(axis @ rot[:, 0])[:, None] < 0.99, rot[:, 0], rot[:, 1])
        if not planar:  # on a curved face the axis turns: x along the edge turns with it (exact on circles)
            hint = tangent
        return p @ rot.T + shift, _orientations(axis, hint), side / np.linalg.norm(side, axis=1, keepdims=True)

    common: dict[str, Any] = {"step": step, "spacing": spacing}
    if edge.kind == "line":
        p, q, _ = keys(np.array([u0, u1]))
        return [LinearSegment(p, q, **common)]
    if edge.kind == "circle":
        pieces = max(1, int(np.ceil(abs(u1 - u0) / MAX_ARC - 1e-9)))
        bounds = np.linspace(u0, u1, pieces + 1)
        out: list[Segment] = []
        for a, b in itertools.pairwise(bounds):
            p, q, _ = keys(np.array([a, (a + b) / 2, b]))
            out.append(ArcSegment(p, q, tolerance=tolerance, **common))
        return out
    fit = FIT_TOLERANCE if tolerance is None else tolerance
    return _nagata_fit(edge, u0, u1, fit, keys, lambda pts: pts @ rot.T + shift, common)


#: Points of the exact edge kept with each Nagata piece for its chord errors.
EXACT_SAMPLES = 513


def _nagata_fit(
    edge: Edge, u0: float, u1: float, fit: float, keys: Any, to_world: Any, common: dict[str, Any]
) -> list[Segment]:
    """Two-point Nagata segments along a free-form edge, halved until within ``fit`` of it: every
    target within ``fit`` of the exact edge and the exact edge within ``fit`` of the moves."""
    out: list[Segment] = []
    todo = [(u0, u1, 0)]
    while todo:
        a, b, depth = todo.pop()
        p, q, n = keys(np.array([a, b]))
        try:
            seg = NagataSegment(p, q, normals=n, tolerance=fit / 2, **common)
            targets = seg.positions()
        except GeometryError:  # an S-bend or a turn no quadratic can follow: halve it
            seg = None
        if seg is not None:
            # the exact piece, dense enough that its own chords are far inside the tolerance
            exact = to_world(edge.dense(fit / 20, a, b))
            near = distance_to_polyline(targets, exact).max() <= fit
            if near and distance_to_polyline(exact, targets).max() <= fit:
                # chord errors then against the exact edge, sampled finely in its parameter
                fine = to_world(edge.points(np.linspace(a, b, EXACT_SAMPLES)))
                out.append(replace(seg, exact=fine))
                continue
        if depth >= MAX_SPLITS:
            raise CadError(
                f"edge {edge.index}: no Nagata fit within {fit * 1e3:.4g} mm after {MAX_SPLITS} halvings; "
                "give a larger tolerance"
            )
        mid = (a + b) / 2
        todo.extend([(mid, b, depth + 1), (a, mid, depth + 1)])  # the first half is taken next
    return out


def chain_directions(part: BRepPart, edges: Sequence[int]) -> list[bool]:
    """Which edges to run reversed so that each starts where the previous one ends."""
    ends = [(part.edge(e).start, part.edge(e).end) for e in edges]
    if len(edges) == 1:
        return [False]
    a0, b0 = ends[0]
    a1, b1 = ends[1]
    first_rev = min(np.linalg.norm(a0 - a1), np.linalg.norm(a0 - b1)) < min(
        np.linalg.norm(b0 - a1), np.linalg.norm(b0 - b1)
    )
    rev = [bool(first_rev)]
    here = a0 if first_rev else b0
    for k in range(1, len(edges)):
        a, b = ends[k]
        da, db = float(np.linalg.norm(a - here)), float(np.linalg.norm(b - here))
        if min(da, db) > JOIN:
            raise CadError(
                f"edges {edges[k - 1]} and {edges[k]} of {part.name!r} do not meet ({min(da, db) * 1e3:.4g} mm apart); "
                "give edges that follow one another"
            )
        rev.append(db < da)
        here = a if db < da else b
    return rev


def path_from_edges(
    part: BRepPart,
    edges: Sequence[int],
    step: float,
    tolerance: float | None = None,
    face: FaceChoice | Sequence[FaceChoice] = None,
    *,
    closed: bool = False,
    spacing: str = "paper",
    pose: FloatArray | None = None,
    name: str = "edges",
) -> Path:
    """A :class:`~cadpath.path.targets.Path` along B-rep edges that follow one another.

    Edges are chained in the order given, each reversed where needed so that it starts where the
    previous one ends. With ``closed`` the path ends where it starts (a straight closing move is
    added when the last edge does not come back to the first).

    Args:
        part, step, tolerance, spacing, pose: as for :func:`edge_segments`.
        edges: edge indices, in path order.
        face: one face choice for all edges, or one per edge (see :func:`edge_segments`).

    Raises:
        CadError: no edges, edges that do not meet, a face that is not the edge's.
    """
    edges = [int(e) for e in edges]
    if not edges:
        raise CadError("give at least one edge")
    faces: list[FaceChoice] = list(face) if isinstance(face, (list, tuple)) else [face] * len(edges)  # type: ignore[list-item]
    if len(faces) != len(edges):
        raise CadError(f"give one face choice per edge ({len(edges)}), got {len(faces)}")
    segments: list[Segment] = []
    for e, rev, f in zip(edges, chain_directions(part, edges), faces, strict=True):
        segments.extend(
            edge_segments(part, e, step=step, tolerance=tolerance, face=f, reverse=rev, spacing=spacing, pose=pose)
        )
    if closed and np.linalg.norm(segments[-1].end - segments[0].start) > JOIN:
        last, first = segments[-1], segments[0]
        segments.append(
            LinearSegment([last.end, first.start], [last.orientations[-1], first.orientations[0]], step=step)
        )
    return Path(segments, name=name)


# -- feature edges ---------------------------------------------------------------------------


def classify_edge(part: BRepPart, edge_index: int) -> str:
    """ "convex", "concave" or "smooth" from the dihedral angle of the edge's two faces at its
    middle; "seam" for the seam of a closed face (a cylinder's), "boundary" for an open edge.

    Convex: the material's inside angle is under 180 degrees (a box's edges); concave: over 180
    degrees (the inner corner of an L, a weld seam); smooth: the faces' normals agree (a fillet's
    tangent edges).
    """
    edge = part.edge(edge_index)
    if len(edge.faces) < 2 or edge._curve is None:
        from OCP.BRep import BRep_Tool

        face = part.faces[edge.faces[0]]._shape if edge.faces else None
        return "seam" if face is not None and BRep_Tool.IsClosed_s(edge._shape, face) else "boundary"
    u = (edge.first + edge.last) / 2
    p, t = edge.points([u])[0], edge.tangents([u])[0]
    f1, f2 = part.faces[edge.faces[0]], part.faces[edge.faces[1]]
    n1, n2 = f1.normal(p), f2.normal(p)
    if np.arccos(np.clip(n1 @ n2, -1.0, 1.0)) < SMOOTH:
        return "smooth"
    into = _into_face(part, edge.faces[0], p, np.cross(n1, t), edge.length)
    return "concave" if float(into @ n2) > 0 else "convex"


def _into_face(part: BRepPart, face: int, p: FloatArray, d: FloatArray, scale: float) -> FloatArray:
    """``d`` or ``-d``: whichever points from edge point ``p`` into the face."""
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_IN

    shape = part.faces[face]._shape
    eps = min(1e-4, 0.01 * scale)
    d = d / np.linalg.norm(d)
    for sign in (1.0, -1.0):
        q = p + sign * eps * d
        if BRepClass_FaceClassifier(shape, gp_Pnt(*map(float, q)), 1e-7).State() == TopAbs_IN:
            return np.asarray(sign * d)
    raise CadError(f"face {face}: could not tell which side of the edge it lies on")  # pragma: no cover


def concave_edges(part: BRepPart, face: int) -> list[int]:
    """The concave edges of a face (the weld seams along it), in the face's edge order."""
    return [e for e in part.face(face).edges if classify_edge(part, e) == "concave"]


def face_boundary(part: BRepPart, face: int) -> list[int]:
    """The edges of a face's outer boundary in the order they run round it (trim or deburr)."""
    from OCP.BRepTools import BRepTools, BRepTools_WireExplorer

    shape = part.face(face)._shape
    wire = BRepTools.OuterWire_s(shape)
    out = []
    explorer = BRepTools_WireExplorer(wire)
    while explorer.More():
        current = explorer.Current()
        for e in part.faces[face].edges:
            if part.edges[e]._shape.IsSame(current):
                out.append(e)
                break
        explorer.Next()
    return out
