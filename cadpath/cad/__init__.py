"""Exact CAD through OpenCascade: STEP parts, their edges and faces, and paths along edges."""

from cadpath.cad.brep import EDGE_KINDS, BRepPart, CadError, Edge, Face, read_step
from cadpath.cad.edges import classify_edge, concave_edges, edge_segments, face_boundary, path_from_edges

__all__ = [
    "EDGE_KINDS",
    "BRepPart",
    "CadError",
    "Edge",
    "Face",
    "classify_edge",
    "concave_edges",
    "edge_segments",
    "face_boundary",
    "path_from_edges",
    "read_step",
]
