"""Exact CAD: a STEP part's B-rep (solids, faces, edges) through OpenCascade, in metres.

The part keeps OpenCascade's exact curves and surfaces: an edge answers its kind, length, radius
and centre (circles), its faces and its points and tangents at curve parameters; a face answers
its kind and its exact outward normal at a point. The part also carries a triangle mesh
tessellated by OpenCascade (each triangle knows its face) for display, picking and collisions.

Edges and faces are numbered from 0 in OpenCascade's map order, which is the same every time a
file is read, so a project can refer to an edge by its index.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from cadpath.budget import MAX_CELL_FACES
from cadpath.checks import FloatArray
from cadpath.errors import CadError
from cadpath.path.polyline import distance_to_polyline

#: Edge kinds, from OpenCascade's curve types.
EDGE_KINDS = ("line", "circle", "ellipse", "bspline", "other")
#: Linear deflection of the display mesh [m] and its angular deflection [rad].
MESH_DEFLECTION = 3e-4
MESH_ANGLE = 0.15
#: The display mesh's deflection relative to the part's size (its bounding box's diagonal), when
#: that is coarser than :data:`MESH_DEFLECTION`: a large part is not tessellated to 0.3 mm.
RELATIVE_DEFLECTION = 1e-3
#: The largest part read [m] (its bounding box's diagonal): a robot cell's part.
MAX_PART_SIZE = 100.0
#: The farthest a part's geometry may lie from its own origin [m].
MAX_PART_OFFSET = 1000.0

_READ_LOCK = threading.Lock()  # the reader's unit setting is global to OpenCascade


def _occ() -> Any:
    try:
        import OCP
    except ImportError as err:  # pragma: no cover - a core dependency
        raise CadError("exact CAD needs OpenCascade: pip install cadquery-ocp-novtk") from err
    return OCP


def _vec(p: Any) -> FloatArray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Edge:
    """One B-rep edge of a part, in the part's frame [m]."""

    index: int
    kind: str
    """One of :data:`EDGE_KINDS`."""
    length: float
    first: float
    """Curve parameter at the edge's start (the edge runs from ``first`` to ``last``)."""
    last: float
    faces: tuple[int, ...]
    """Indices of the faces the edge bounds (two for an edge of a closed solid)."""
    radius: float | None = None
    center: FloatArray | None = None
    axis: FloatArray | None = None
    """For circles: radius [m], centre (3,) and unit axis (3,) (the curve turns positively about it)."""
    closed: bool = False
    _shape: Any = field(default=None, repr=False)
    _curve: Any = field(default=None, repr=False)

    @property
    def start(self) -> FloatArray:
        return self.points(np.array([self.first]))[0]

    @property
    def end(self) -> FloatArray:
        return self.points(np.array([self.last]))[0]

    def points(self, u: Any) -> FloatArray:
        """Points at curve parameters ``u`` (n,), shape (n, 3) [m]."""
        return np.array([_vec(self._curve.Value(float(x))) for x in np.atleast_1d(u)]).reshape(-1, 3)

    def tangents(self, u: Any) -> FloatArray:
        """Unit tangents (in the direction of increasing parameter) at ``u`` (n,), shape (n, 3)."""
        from OCP.gp import gp_Pnt, gp_Vec

        out = []
        for x in np.atleast_1d(u):
            p, v = gp_Pnt(), gp_Vec()
            self._curve.D1(float(x), p, v)
            t = _vec(v)
            out.append(t / np.linalg.norm(t))
        return np.array(out).reshape(-1, 3)

    def parameters_by_length(self, n: int) -> FloatArray:
        """``n`` >= 2 parameters evenly spaced in arc length from ``first`` to ``last``."""
        from OCP.GCPnts import GCPnts_AbscissaPoint

        out = [self.first]
        for k in range(1, n - 1):
            out.append(GCPnts_AbscissaPoint(self._curve, self.length * k / (n - 1), self.first).Parameter())
        out.append(self.last)
        return np.array(out)

    def dense(self, deflection: float, u0: float | None = None, u1: float | None = None) -> FloatArray:
        """Points along the edge (or its part from parameter ``u0`` to ``u1``) whose polyline is
        within ``deflection`` [m] of the exact curve."""
        from OCP.GCPnts import GCPnts_QuasiUniformDeflection

        a = self.first if u0 is None else float(u0)
        b = self.last if u1 is None else float(u1)
        sampler = GCPnts_QuasiUniformDeflection(self._curve, deflection, min(a, b), max(a, b))
        if not sampler.IsDone():  # pragma: no cover - OpenCascade refuses only degenerate curves
            raise CadError(f"edge {self.index}: could not sample it within {deflection:g} m")
        return np.array([_vec(sampler.Value(i)) for i in range(1, sampler.NbPoints() + 1)])


@dataclass(frozen=True, eq=False)
class Face:
    """One B-rep face of a part."""

    index: int
    kind: str
    """"plane", "cylinder", "cone", "sphere", "torus", "bspline", "extrusion", "revolution" or "other"."""
    edges: tuple[int, ...]
    area: float
    _shape: Any = field(default=None, repr=False)

    def normal(self, point: Any) -> FloatArray:
        """The exact outward unit normal (3,) at the point of the face nearest ``point`` (3,) [m]."""
        return self.normals(np.asarray(point, dtype=np.float64)[None])[0]

    def normals(self, points: Any) -> FloatArray:
        """Outward unit normals at the face points nearest ``points`` (n, 3), shape (n, 3)."""
        from OCP.BRep import BRep_Tool
        from OCP.BRepAdaptor import BRepAdaptor_Surface
        from OCP.BRepLProp import BRepLProp_SLProps
        from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
        from OCP.gp import gp_Pnt
        from OCP.TopAbs import TopAbs_REVERSED

        surface = BRep_Tool.Surface_s(self._shape)
        adaptor = BRepAdaptor_Surface(self._shape)
        flip = -1.0 if self._shape.Orientation() == TopAbs_REVERSED else 1.0
        out = []
        for p in np.asarray(points, dtype=np.float64).reshape(-1, 3):
            proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, p)), surface)
            if proj.NbPoints() == 0:
                raise CadError(f"face {self.index}: no point of the face near {p.tolist()}")
            u, v = proj.LowerDistanceParameters()
            props = BRepLProp_SLProps(adaptor, u, v, 1, 1e-9)
            if not props.IsNormalDefined():
                raise CadError(f"face {self.index}: the normal is not defined at {p.tolist()} (a singular point)")
            out.append(flip * _vec(props.Normal()))
        return np.array(out).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class BRepPart:
    """A STEP part: its exact faces and edges and a tessellated mesh, in the part's frame [m]."""

    name: str
    edges: tuple[Edge, ...]
    faces: tuple[Face, ...]
    mesh: trimesh.Trimesh
    face_of_triangle: Any
    """Index of the B-rep face each mesh triangle belongs to, shape (F,)."""
    solids: int
    shape: Any = field(default=None, repr=False)

    def edge(self, index: int) -> Edge:
        if not isinstance(index, (int, np.integer)) or not 0 <= index < len(self.edges):
            raise CadError(f"part {self.name!r} has edges 0 to {len(self.edges) - 1}, got edge {index!r}")
        return self.edges[int(index)]

    def face(self, index: int) -> Face:
        if not isinstance(index, (int, np.integer)) or not 0 <= index < len(self.faces):
            raise CadError(f"part {self.name!r} has faces 0 to {len(self.faces) - 1}, got face {index!r}")
        return self.faces[int(index)]

    def polylines(self, deflection: float = 2e-4) -> list[FloatArray]:
        """Each edge as a polyline (n_i, 3) [m] within ``deflection`` of the exact curve (for display)."""
        return [e.dense(deflection) for e in self.edges]

    def nearest_edge(self, point: Any, *, within: float = 0.01) -> tuple[int, float] | None:
        """The edge nearest ``point`` (3,) [m] and its distance, or None when none is within ``within``."""
        p = np.asarray(point, dtype=np.float64)
        best: tuple[int, float] | None = None
        for i, line in enumerate(self._pick_lines):
            d = float(distance_to_polyline(p[None], line)[0]) if len(line) > 1 else np.inf
            if d <= within and (best is None or d < best[1]):
                best = (i, d)
        return best

    @cached_property
    def _pick_lines(self) -> list[FloatArray]:
        """The edges as polylines within 0.1 mm, for picking (made once)."""
        return self.polylines(1e-4)


_CURVES = {"GeomAbs_Line": "line", "GeomAbs_Circle": "circle", "GeomAbs_Ellipse": "ellipse"}
_SURFACES = {
    "GeomAbs_Plane": "plane",
    "GeomAbs_Cylinder": "cylinder",
    "GeomAbs_Cone": "cone",
    "GeomAbs_Sphere": "sphere",
    "GeomAbs_Torus": "torus",
    "GeomAbs_BSplineSurface": "bspline",
    "GeomAbs_BezierSurface": "bspline",
    "GeomAbs_SurfaceOfExtrusion": "extrusion",
    "GeomAbs_SurfaceOfRevolution": "revolution",
}


def _curve_kind(curve: Any) -> str:
    name = curve.GetType().name
    if name in _CURVES:
        return _CURVES[name]
    return "bspline" if name in ("GeomAbs_BSplineCurve", "GeomAbs_BezierCurve") else "other"


def read_step(path: str | Path, *, name: str | None = None, isolated: bool = True) -> BRepPart:
    """Read a STEP file into a :class:`BRepPart` in metres, whatever unit the file is written in.

    With ``isolated`` the file is first read and tessellated in a worker process with a time and
    memory limit (:mod:`cadpath.isolation`), so a file that crashes OpenCascade's reader or runs
    away in it is a named error; only a file the worker read is then read here.

    Raises:
        CadError: no such file, not a regular file, not a STEP file, no shape in it, a part larger
            than :data:`MAX_PART_SIZE`, more triangles than the cell's limit.
        IsolationError: the worker crashed or ran past its limits.
    """
    p = Path(path)
    if not p.is_file():
        raise CadError(f"{p}: no such STEP file")
    if isolated:
        from cadpath.isolation import run_isolated

        run_isolated(_probe_step, str(p), what=p.name)
    return _read_step(p, name)


def _probe_step(path: str) -> int:
    """Read and tessellate a STEP file (in a worker process); its triangle count."""
    return len(_read_step(Path(path), None).mesh.faces)


def _read_step(path: Path, name: str | None) -> BRepPart:
    _occ()
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_Reader

    p = path
    with _READ_LOCK:
        reader = STEPControl_Reader()  # (its first construction sets the defaults: set the unit after it)
        previous = Interface_Static.CVal_s("xstep.cascade.unit")
        Interface_Static.SetCVal_s("xstep.cascade.unit", "M")  # OpenCascade converts from the file's unit
        try:
            status = reader.ReadFile(str(p))
            if status != IFSelect_ReturnStatus.IFSelect_RetDone:
                raise CadError(f"{p.name}: not a readable STEP file ({status.name})")
            reader.TransferRoots()
            shape = reader.OneShape()
        finally:  # the setting is global: leave it as it was (a STEP writer reads it too)
            Interface_Static.SetCVal_s("xstep.cascade.unit", previous)
    if shape is None or shape.IsNull():
        raise CadError(f"{p.name}: the STEP file holds no shape")
    return part_from_shape(shape, name or p.stem)


def part_from_shape(shape: Any, name: str) -> BRepPart:
    """A :class:`BRepPart` of an OpenCascade shape already in metres."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
    from OCP.BRepGProp import BRepGProp
    from OCP.GCPnts import GCPnts_AbscissaPoint
    from OCP.GProp import GProp_GProps
    from OCP.OCP.collections import (
        IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher as EdgeFaces,
    )
    from OCP.OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeMap
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS

    face_map, edge_map, solid_map, edge_faces = ShapeMap(), ShapeMap(), ShapeMap(), EdgeFaces()
    TopExp.MapShapes_s(shape, TopAbs_FACE, face_map)
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edge_map)
    TopExp.MapShapes_s(shape, TopAbs_SOLID, solid_map)
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, edge_faces)
    face_edges: list[list[int]] = [[] for _ in range(face_map.Extent())]
    edges = []
    for i in range(1, edge_map.Extent() + 1):
        e = TopoDS.Edge(edge_map.FindKey(i))
        if BRep_Tool.Degenerated_s(e):
            faces: tuple[int, ...] = ()
            edges.append(Edge(i - 1, "other", 0.0, 0.0, 0.0, faces, _shape=e, _curve=None))
            continue
        curve = BRepAdaptor_Curve(e)
        kind = _curve_kind(curve)
        first, last = curve.FirstParameter(), curve.LastParameter()
        length = GCPnts_AbscissaPoint.Length_s(curve)
        faces = tuple(sorted({face_map.FindIndex(f) - 1 for f in edge_faces.FindFromKey(e)}))
        for f in faces:
            face_edges[f].append(i - 1)
        extra: dict[str, Any] = {}
        if kind == "circle":
            circ = curve.Circle()
            pos = circ.Position()
            extra = {
                "radius": float(circ.Radius()),
                "center": _vec(circ.Location()),
                "axis": _vec(pos.Direction()),
            }
        closed = (
            bool(BRep_Tool.IsClosed_s(e))
            or float(np.linalg.norm(_vec(curve.Value(first)) - _vec(curve.Value(last)))) < 1e-9
        )
        edges.append(
            Edge(
                i - 1,
                kind,
                float(length),
                float(first),
                float(last),
                faces,
                closed=closed,
                _shape=e,
                _curve=curve,
                **extra,
            )
        )
    face_list = []
    for j in range(1, face_map.Extent() + 1):
        f = TopoDS.Face(face_map.FindKey(j))
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props)
        kind = _SURFACES.get(BRepAdaptor_Surface(f).GetType().name, "other")
        face_list.append(Face(j - 1, kind, tuple(face_edges[j - 1]), float(props.Mass()), _shape=f))
    mesh, face_of_triangle = _tessellate(shape, face_map)
    return BRepPart(name, tuple(edges), tuple(face_list), mesh, face_of_triangle, int(solid_map.Extent()), shape=shape)


def _tessellate(shape: Any, face_map: Any) -> tuple[trimesh.Trimesh, Any]:
    """OpenCascade's triangulation of every face, outward-facing, and each triangle's face."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRep import BRep_Tool
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    if box.IsVoid():
        raise CadError("the shape has no extent")
    lo, hi = _vec(box.CornerMin()), _vec(box.CornerMax())
    size = float(np.linalg.norm(hi - lo))
    far = float(np.max(np.abs(np.concatenate([lo, hi]))))
    if not np.isfinite(far) or far > MAX_PART_OFFSET:
        raise CadError(
            f"the part reaches {far:.6g} m from its origin, more than {MAX_PART_OFFSET:g} m; check its units"
        )
    if not np.isfinite(size) or size > MAX_PART_SIZE:
        raise CadError(
            f"the part is {size:.6g} m across, more than the {MAX_PART_SIZE:g} m a cell's part may be; check its units"
        )
    BRepMesh_IncrementalMesh(shape, max(MESH_DEFLECTION, RELATIVE_DEFLECTION * size), False, MESH_ANGLE, True)
    count = 0
    for j in range(1, face_map.Extent() + 1):
        tri = BRep_Tool.Triangulation_s(TopoDS.Face(face_map.FindKey(j)), TopLoc_Location())
        count += 0 if tri is None else tri.NbTriangles()
    if count > MAX_CELL_FACES:
        raise CadError(f"{count:,} triangles is more than the limit of {MAX_CELL_FACES:,} per cell")
    verts, tris, owner = [], [], []
    offset = 0
    for j in range(1, face_map.Extent() + 1):
        f = TopoDS.Face(face_map.FindKey(j))
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(f, loc)
        if tri is None:
            continue
        trsf = loc.Transformation()
        pts = np.array([_vec(tri.Node(k).Transformed(trsf)) for k in range(1, tri.NbNodes() + 1)])
        idx = np.array([tri.Triangle(k).Get() for k in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if f.Orientation() == TopAbs_REVERSED:
            idx = idx[:, ::-1]
        verts.append(pts)
        tris.append(idx + offset)
        owner.append(np.full(len(idx), j - 1))
        offset += len(pts)
    if not tris:
        raise CadError("the shape has no faces to show")
    mesh = trimesh.Trimesh(np.vstack(verts), np.vstack(tris), process=False)
    return mesh, np.concatenate(owner)
