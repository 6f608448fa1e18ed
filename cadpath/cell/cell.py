"""A robotic cell: named parts placed in the world, picking by ray, and surface normals.

Every query runs against all parts at once: the world-placed meshes are concatenated into one
mesh whose face ranges map back to the parts, so a ray or a closest-point query needs one call.
trimesh uses Embree for rays when embreex is installed.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from cadpath.cell.meshes import CellError
from cadpath.checks import FloatArray, as_point, as_points, as_unit_vector
from cadpath.path.poses import check_poses


@dataclass(frozen=True, eq=False)
class Part:
    """One cell part: its mesh in its own frame and its placement ``T_world_part``."""

    name: str
    mesh: trimesh.Trimesh
    """Vertices in the part's frame [m]."""
    pose: FloatArray
    """``T_world_part``, shape (4, 4)."""

    @property
    def world_mesh(self) -> trimesh.Trimesh:
        """A copy of the mesh placed in the world frame."""
        return self.mesh.copy().apply_transform(self.pose)


@dataclass(frozen=True)
class PickHit:
    """Where a ray meets the cell first."""

    part: str
    """Name of the part hit."""
    point: FloatArray
    """Hit point, shape (3,), world frame [m]."""
    normal: FloatArray
    """Unit outward face normal at the hit, shape (3,), world frame."""
    face: int
    """Index of the hit triangle within the part's mesh."""
    distance: float
    """Distance from the ray origin [m]."""


class Cell:
    """The parts of a cell, with ray picking and surface queries against all of them."""

    def __init__(self, parts: Iterable[Part] = ()) -> None:
        self.parts: dict[str, Part] = {}
        # trimesh's rtree (libspatialindex) and ray engines are not thread-safe: one query at a time
        self._lock = threading.Lock()
        for part in parts:
            self.add(part, rebuild=False)
        self._rebuild()

    def add(self, part: Part, *, rebuild: bool = True) -> None:
        """Add a part; names must be unique."""
        if part.name in self.parts:
            raise CellError(f"a part named {part.name!r} is already in the cell; names must be unique")
        check_poses(part.pose, f"pose of part {part.name!r}")
        self.parts[part.name] = part
        if rebuild:
            self._rebuild()

    def _rebuild(self) -> None:
        meshes = [p.world_mesh for p in self.parts.values()]
        self._names = list(self.parts)
        self._world_meshes = dict(zip(self._names, meshes, strict=True))
        counts = np.array([len(m.faces) for m in meshes], dtype=np.int64)
        self._offsets = np.concatenate([[0], np.cumsum(counts)])
        self._world: trimesh.Trimesh | None = trimesh.util.concatenate(meshes) if meshes else None  # type: ignore[assignment]
        self._intersector: Any = None
        self._corners: FloatArray | None = None
        self._tri_box: tuple[FloatArray, FloatArray] | None = None

    def world_meshes(self) -> dict[str, trimesh.Trimesh]:
        """Each part's mesh in the world frame, ``{name: mesh}``: placed once when the cell is
        built and shared (read them, do not change them)."""
        return dict(self._world_meshes)

    @property
    def bounds(self) -> FloatArray | None:
        """The world box of all parts, ``[[x, y, z] min, max]`` [m], or None for an empty cell."""
        return None if self._world is None else np.asarray(self._world.bounds, dtype=np.float64)

    def _part_of(self, faces: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        idx = np.searchsorted(self._offsets, faces, side="right") - 1
        return idx, faces - self._offsets[idx]

    def pick(self, ray_origin: Any, ray_direction: Any) -> PickHit | None:
        """The nearest hit of a ray on any part, or None.

        Args:
            ray_origin: shape (3,), world frame [m].
            ray_direction: shape (3,), any non-zero length (normalised here).
        """
        origin = as_point(ray_origin, "ray_origin")
        d = as_point(ray_direction, "ray_direction")
        norm = float(np.linalg.norm(d))
        if norm < 1e-12:
            raise CellError(f"ray_direction must be non-zero, got {d.tolist()}")
        if self._world is None:
            return None
        d = d / norm
        with self._lock:
            if self._intersector is None:
                self._intersector = self._world.ray
            locs, _, tris = self._intersector.intersects_location(origin[None], d[None], multiple_hits=True)
        if len(tris) == 0:
            return None
        dist = (locs - origin) @ d
        ahead = dist >= 0.0
        if not ahead.any():
            return None
        k = int(np.flatnonzero(ahead)[np.argmin(dist[ahead])])
        part_idx, local_face = self._part_of(np.array([tris[k]]))
        # the ray engine may work in float32 (Embree): intersect the hit triangle's plane in float64
        normal = np.asarray(self._world.face_normals[tris[k]], dtype=np.float64)
        v0 = np.asarray(self._world.triangles[tris[k]][0], dtype=np.float64)
        denom = float(normal @ d)
        t = float(normal @ (v0 - origin)) / denom if abs(denom) > 1e-12 else float(dist[k])
        return PickHit(
            part=self._names[int(part_idx[0])],
            point=origin + t * d,
            normal=normal,
            face=int(local_face[0]),
            distance=t,
        )

    def closest(self, points: Any) -> tuple[FloatArray, FloatArray, list[str]]:
        """Closest surface points, their smooth outward normals and part names.

        The normal interpolates the triangle's corner normals (each the mean of the normals of the
        faces round that corner within 30 degrees of the triangle's own), so it turns smoothly over
        a tessellated curved surface and stays exact on the flat faces of a sharp-edged part.

        Args:
            points: shape (N, 3), world frame [m].

        Returns:
            ``(closest (N, 3) [m], normals (N, 3) unit, part names (N,))``.
        """
        pts = as_points(points, "points")
        if self._world is None:
            raise CellError("the cell has no parts to query")
        with self._lock:
            closest, _, tris = trimesh.proximity.closest_point(self._world, pts)
        normals = self._smooth_normals(tris, closest)
        part_idx, _ = self._part_of(np.asarray(tris, dtype=np.int64))
        return closest, normals, [self._names[i] for i in part_idx]

    def along_axis(
        self, points: Any, axes: Any, reach: float, *, nearest: bool = True
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Where the line through each point along its axis meets the surface nearest the point
        (ahead or behind, within ``reach``), with the smooth outward normal there; with
        ``nearest=False`` the first surface the axis meets from ``reach`` behind the point (one
        hit a ray: several times faster, the same for points on or near a surface seen from
        outside).

        One batch of rays through the cell's ray engine (Embree with embreex), the hit refined on
        its triangle's plane in float64; the normal is :meth:`closest`'s (interpolated corner
        normals) on the hit triangle. Far faster than :meth:`closest` for many points, and the
        same point and normal where both find the same triangle.

        Args:
            points: shape (N, 3), world frame [m].
            axes: unit directions, shape (N, 3) (e.g. the tool z of targets).
            reach: largest distance from the point along the axis [m].

        A point within :data:`ON_SURFACE` of the surface whose axis meets it only farther away
        (past a face's boundary, to another face) takes the closest surface point instead: the
        surface it stands on.

        Returns:
            ``(hits (N, 3) [m], normals (N, 3), found (N,))``; rows not found are NaN.
        """
        pts = as_points(points, "points")
        ax = as_points(axes, "axes")
        n = len(pts)
        hits = np.full((n, 3), np.nan)
        normals = np.full((n, 3), np.nan)
        found = np.zeros(n, dtype=bool)
        if self._world is None or n == 0:
            return hits, normals, found
        origins = pts - ax * reach
        with self._lock:
            if self._intersector is None:
                self._intersector = self._world.ray
            if nearest:
                locs, rays, tris = self._intersector.intersects_location(origins, ax, multiple_hits=True)
            else:
                first_tri = np.asarray(self._intersector.intersects_first(origins, ax), dtype=np.int64)
                rays = np.flatnonzero(first_tri >= 0)
                tris = first_tri[rays]
                locs = None
        if len(rays) == 0:
            return hits, normals, found
        # refine each hit on its triangle's plane in float64 (the engine may work in float32)
        fn = np.asarray(self._world.face_normals, dtype=np.float64)[tris]
        v0 = np.asarray(self._world.vertices, dtype=np.float64)[np.asarray(self._world.faces)[tris, 0]]
        d = ax[rays]
        denom = np.einsum("ij,ij->i", fn, d)
        safe = np.abs(denom) > 1e-12
        t_plane = np.einsum("ij,ij->i", fn, v0 - origins[rays]) / np.where(safe, denom, 1.0)
        t_engine = t_plane if locs is None else np.einsum("ij,ij->i", locs - origins[rays], d)
        t_hit = np.where(safe, t_plane, t_engine)
        off = np.abs(t_hit - reach)
        if nearest:
            order = np.lexsort((off, rays))
            first = order[np.r_[True, rays[order][1:] != rays[order][:-1]]]
        else:
            first = np.arange(len(rays))
        keep = first[(off[first] <= reach) & safe[first]]
        r = rays[keep]
        p = origins[r] + t_hit[keep, None] * ax[r]
        hits[r], normals[r], found[r] = p, self._smooth_normals(tris[keep], p), True
        # a point standing on the surface whose axis slips past a face's boundary (a target on
        # the edge of a plate, its axis along the side) meets another face behind it: where the
        # surface itself is within ON_SURFACE of the point and the axis's hit is several times
        # farther, the point stands on the surface there
        far = np.flatnonzero(found & (np.linalg.norm(hits - pts, axis=1) > ON_SURFACE))
        if far.size:
            near, near_n = self._near_surface(pts[far])
            d_near = np.linalg.norm(near - pts[far], axis=1)  # NaN: no surface that near
            d_axis = np.linalg.norm(hits[far] - pts[far], axis=1)
            stands = np.isfinite(d_near) & (d_axis > 4.0 * np.nan_to_num(d_near))
            hits[far[stands]], normals[far[stands]] = near[stands], near_n[stands]
        return hits, normals, found

    def _near_surface(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The closest surface points and normals for ``points`` (M, 3) where the surface is within
        :data:`ON_SURFACE` (NaN rows elsewhere). Few points are compared with the triangles whose
        boxes come that near, without building the closest-point tree of the whole cell."""
        assert self._world is not None
        if len(points) > _NEAR_DIRECT:
            near, normals, _ = self.closest(points)
            far = np.linalg.norm(near - points, axis=1) > ON_SURFACE
            near[far], normals[far] = np.nan, np.nan
            return near, normals
        with self._lock:
            if self._tri_box is None:
                tri = np.asarray(self._world.triangles, dtype=np.float64)
                self._tri_box = (tri.min(axis=1), tri.max(axis=1))
            lo, hi = self._tri_box
        near = np.full((len(points), 3), np.nan)
        normals = np.full((len(points), 3), np.nan)
        for k, p in enumerate(points):
            cand = np.flatnonzero(np.all(lo - ON_SURFACE <= p, axis=1) & np.all(p <= hi + ON_SURFACE, axis=1))
            if not cand.size:
                continue
            tri = self._world.triangles[cand]
            on = trimesh.triangles.closest_point(tri, np.repeat(p[None], len(cand), axis=0))
            j = int(np.argmin(np.linalg.norm(on - p, axis=1)))
            if float(np.linalg.norm(on[j] - p)) <= ON_SURFACE:
                near[k] = on[j]
                normals[k] = self._smooth_normals(cand[j : j + 1], on[j : j + 1])[0]
        return near, normals

    def _smooth_normals(self, tris: NDArray[np.int64], points: FloatArray) -> FloatArray:
        """The smooth outward normals at ``points`` on triangles ``tris`` of the world mesh: the
        triangles' corner normals interpolated (the face normal where they cancel)."""
        assert self._world is not None
        with self._lock:
            if self._corners is None:
                self._corners = _corner_normals(self._world)
        bary = trimesh.triangles.points_to_barycentric(self._world.triangles[tris], points)
        normals = np.einsum("nk,nkj->nj", bary, self._corners[tris])
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        face_n = self._world.face_normals[tris]
        return np.where(length > 1e-9, normals / np.where(length > 1e-9, length, 1.0), face_n)

    def surface_along(self, points: Any, axes: Any, reach: float = 0.01) -> tuple[FloatArray, FloatArray]:
        """Surface points and normals for targets on or near the surface: along each target's
        axis (:meth:`along_axis`), the closest point (:meth:`closest`) where the axis misses."""
        hits, normals, found = self.along_axis(points, axes, reach, nearest=False)
        if not found.all():
            miss = np.flatnonzero(~found)
            hits[miss], normals[miss], _ = self.closest(np.asarray(points)[miss])
        return hits, normals

    def surface_normals(self, points: Any) -> FloatArray:
        """Outward unit surface normals (N, 3) at the surface points nearest ``points`` (N, 3) [m]."""
        return self.closest(points)[1]


#: A point this near the surface stands on it [m] (the display tessellation of STEP parts is
#: within 0.3 mm of the exact faces).
ON_SURFACE = 5e-4
#: More points than this near-surface test use the closest-point tree of the whole cell.
_NEAR_DIRECT = 256

#: Faces meeting at a sharper angle than this are not smoothed together [degrees].
SMOOTHING_ANGLE_DEG = 30.0


#: Corners of vertices with more faces round them than this keep their face's own normal: such
#: vertices are fan centres (CAD exporters draw discs so), where the faces are coplanar anyway, and
#: comparing every pair of their faces would cost the square of the degree.
MAX_SMOOTHED_DEGREE = 64

#: Face pairs compared per block, which bounds the memory of the smoothing.
_PAIR_BLOCK = 1 << 20


def _corner_normals(mesh: trimesh.Trimesh) -> FloatArray:
    """Per-corner normals (F, 3, 3): mean of the normals of the faces round each corner, within
    ``SMOOTHING_ANGLE_DEG`` of the face's own normal.

    Memory is O(faces): corners are sorted by vertex (a sorted adjacency, not a degree-padded
    array), and the face pairs round each vertex are compared in blocks of ``_PAIR_BLOCK``.
    """
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    n_faces = len(faces)
    vertex = faces.ravel()
    face_of = np.repeat(np.arange(n_faces), 3)
    order = np.argsort(vertex, kind="stable")
    v_sorted, f_sorted = vertex[order], face_of[order]
    starts = np.searchsorted(v_sorted, v_sorted, side="left")
    degree = np.searchsorted(v_sorted, v_sorted, side="right") - starts
    out = fn[f_sorted].copy()  # corners of high-degree vertices keep the face normal
    smooth = np.flatnonzero(degree <= MAX_SMOOTHED_DEGREE)
    cos_max = np.cos(np.radians(SMOOTHING_ANGLE_DEG))
    counts = degree[smooth]
    ends = np.cumsum(counts)
    first = 0
    while first < len(smooth):
        last = int(np.searchsorted(ends, (ends[first - 1] if first else 0) + _PAIR_BLOCK, side="right"))
        last = max(last, first + 1)
        block = smooth[first:last]
        c = counts[first:last]
        corner = np.repeat(np.arange(len(block)), c)
        offset = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        other = f_sorted[starts[block][corner] + offset]
        own = fn[f_sorted[block]][corner]
        nbr = fn[other]
        w = (np.einsum("ij,ij->i", nbr, own) > cos_max).astype(np.float64)
        for k in range(3):
            out[block, k] = np.bincount(corner, weights=w * nbr[:, k], minlength=len(block))
        first = last
    length = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.where(length > 1e-12, out / np.where(length > 1e-12, length, 1.0), fn[f_sorted])
    result = np.empty_like(out)
    result[order] = out
    return result.reshape(n_faces, 3, 3)


def inward_normal(normal: Any) -> FloatArray:
    """The tool approach direction (tool z) for an outward surface normal: its opposite."""
    return -as_unit_vector(normal, "normal")
