"""Collision checking of robot configurations with Pinocchio's collision geometry (coal).

The geometry model holds the robot's collision meshes (from the URDF; pairs the SRDF disables are
not checked), the tool as a cylinder from the flange to ``tip_clearance`` short of the TCP and a
thin capsule (the tool tip) from there to ``contact_tolerance`` short of the TCP, and the cell
parts as triangle-mesh BVHs fixed in the world. So a tip on the surface (a contact process) is
fine, and a tip deeper inside a part than the contact tolerance is a collision, reported with the
depth. Checked pairs: robot-robot (per the SRDF), robot-cell and
tool-cell, and tool against the arm links it does not touch by construction. The part the robot
stands on is not checked against the base link, which rests on it.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cadpath.checks import FloatArray
from cadpath.path.frames import invert_pose
from cadpath.path.orientation import rotations_from_approach
from cadpath.robot.robot import Robot

#: Robot links never checked against the cell: the base sits on its mounting surface.
_MOUNT_LINKS = ("base_link",)
#: Links the tool cylinder is attached to or touches by construction.
_TOOL_NEIGHBOURS = ("wrist_3_link", "wrist_2_link")
TOOL_NAME = "tool"
TIP_NAME = "tool tip"
#: Radius of the capsule standing for the tool tip [m].
TIP_RADIUS = 0.001


def _link_of(geom_name: str) -> str:
    return geom_name.rsplit("_", 1)[0]


def _bvh(mesh: Any) -> coal.BVHModelOBBRSS:
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    model = coal.BVHModelOBBRSS()
    model.beginModel(len(faces), len(verts))
    model.addVertices(verts)
    model.addTriangles(faces)
    model.endModel()
    return model


class CollisionChecker:
    """Checks batches of configurations of one robot in one cell.

    Args:
        robot: the placed robot.
        cell: cell part meshes in the world frame ``{name: trimesh.Trimesh}`` [m], or None.
        tool_radius: radius of the cylinder standing for the tool [m].
        tip_clearance: the cylinder stops this far short of the TCP [m], so that a tool meant to
            touch the work-piece (a contact process) does not count as colliding with it; no
            tool geometry when the TCP is closer to the flange than this.
    """

    def __init__(
        self,
        robot: Robot,
        cell: Mapping[str, Any] | None = None,
        *,
        tool_radius: float = 0.015,
        tip_clearance: float = 0.01,
        contact_tolerance: float = 0.0005,
        broad_phase: bool = True,
    ) -> None:
        self.robot = robot
        self.contact_tolerance = float(contact_tolerance)
        self.broad_phase = broad_phase
        self.meshes = dict(cell or {})
        self._query_lock = threading.Lock()
        geom = robot.collision_model.copy()
        robot_geoms = {g.name: i for i, g in enumerate(geom.geometryObjects)}
        base_inv = invert_pose(robot.base)
        parts: dict[str, int] = {}
        for name, mesh in (cell or {}).items():
            obj = pin.GeometryObject(f"cell:{name}", 0, 0, pin.SE3(base_inv), _bvh(mesh))
            parts[name] = geom.addGeometryObject(obj)
        tool_id = None
        offset = robot.tcp[:3, 3]
        length = float(np.linalg.norm(offset)) - tip_clearance
        if length > 1e-3:
            flange = robot.model.frames[robot.flange_id]
            axis = offset / np.linalg.norm(offset)
            rot = rotations_from_approach(axis[None], np.array([[1.0, 0.0, 0.0]]))[0]  # a cylinder: any x
            local = np.eye(4)
            local[:3, :3], local[:3, 3] = rot, axis * length / 2.0
            place = flange.placement.homogeneous @ local
            obj = pin.GeometryObject(
                TOOL_NAME, flange.parentJoint, flange.parentFrame, pin.SE3(place), coal.Cylinder(tool_radius, length)
            )
            tool_id = geom.addGeometryObject(obj)
        full = float(np.linalg.norm(offset))
        # the tool tip: the segment from tip_clearance to contact_tolerance short of the TCP, tested
        # exactly against the parts by ray casting (all configurations in one call)
        self._tip = (max(0.0, full - tip_clearance), full - contact_tolerance) if full > contact_tolerance else None
        for pid in parts.values():
            for gname, gid in robot_geoms.items():
                if _link_of(gname) not in _MOUNT_LINKS:
                    geom.addCollisionPair(pin.CollisionPair(gid, pid))
            if tool_id is not None:
                geom.addCollisionPair(pin.CollisionPair(tool_id, pid))
        if tool_id is not None:
            for gname, gid in robot_geoms.items():
                if _link_of(gname) not in _TOOL_NEIGHBOURS:
                    geom.addCollisionPair(pin.CollisionPair(gid, tool_id))
        self.geometry = geom
        self.data = geom.createData()
        self.model_data = robot.model.createData()
        self.pool = pin.GeometryPool(robot.model, geom, 2)
        self._prepare_broad_phase(base_inv)

    # -- broad phase -------------------------------------------------------------------------

    def _prepare_broad_phase(self, base_inv: FloatArray) -> None:
        """Bounding spheres of the robot's geometry (a few along each long link, in their joints'
        frames) and boxes of the parts (in the robot's base frame)."""
        objs = self.geometry.geometryObjects
        self._part_box: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._spheres: dict[int, tuple[int, FloatArray, FloatArray]] = {}
        """geometry -> (joint, centres (K, 3) in the joint's frame, radii (K,))"""
        for i, g in enumerate(objs):
            if g.name.startswith("cell:"):
                mesh = self.meshes[g.name[5:]]
                verts = np.asarray(mesh.vertices) @ base_inv[:3, :3].T + base_inv[:3, 3]
                self._part_box[i] = (verts.min(axis=0), verts.max(axis=0))
                continue
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            lo, hi = np.asarray(box.min_), np.asarray(box.max_)
            size = hi - lo
            long = int(np.argmax(size))
            k = max(1, int(np.ceil(size[long] / max(np.sort(size)[1], 1e-3))))
            piece = size.copy()
            piece[long] /= k
            local = np.array([lo + piece / 2 + np.eye(3)[long] * piece[long] * j for j in range(k)])
            place = g.placement.homogeneous
            centres = local @ place[:3, :3].T + place[:3, 3]
            self._spheres[i] = (int(g.parentJoint), centres, np.full(k, float(np.linalg.norm(piece)) / 2))
        self._pairs = [(p.first, p.second) for p in self.geometry.collisionPairs]

    def _sphere_centres(self, q: FloatArray) -> dict[int, FloatArray]:
        """Centres of every robot geometry's spheres in the base frame, ``{geometry: (K, 3, M)}``."""
        frames = self.robot.chain.joint_frames(np.ascontiguousarray(q.T))
        out = {}
        for i, (j, centres, _) in self._spheres.items():
            if j == 0:
                out[i] = np.repeat(centres[:, :, None], len(q), axis=2)
            else:
                rot, pos = frames[j - 1]
                out[i] = np.einsum("abm,kb->kam", rot, centres) + pos[None]
        return out

    #: Consecutive configurations whose bounding volumes are swept together in the broad phase.
    CHUNK = 128

    def _active_pairs(self, q: FloatArray) -> NDArray[np.bool_]:
        """Which pairs may touch in each chunk of :attr:`CHUNK` consecutive configurations,
        shape (P, chunks): each sphere's box swept over the chunk (inflated by its radius) against
        the other's swept boxes or the part's box. Conservative: a pair left out of a chunk cannot
        collide in any of its configurations."""
        starts = np.arange(0, len(q), self.CHUNK)
        boxes = {}
        for i, c in self._sphere_centres(q).items():
            r = self._spheres[i][2][:, None, None]
            boxes[i] = (np.minimum.reduceat(c, starts, axis=2) - r, np.maximum.reduceat(c, starts, axis=2) + r)
        for i, (lo, hi) in self._part_box.items():
            boxes[i] = (lo[None, :, None], hi[None, :, None])
        active = np.zeros((len(self._pairs), len(starts)), dtype=bool)
        for k, (a, b) in enumerate(self._pairs):
            (alo, ahi), (blo, bhi) = boxes[a], boxes[b]  # (K, 3, C) or (1, 3, 1)
            overlap = np.all((alo[:, None] <= bhi[None] + 1e-6) & (blo[None] <= ahi[:, None] + 1e-6), axis=2)
            active[k] = overlap.any(axis=(0, 1))
        return active

    def _tip_hits(self, q: FloatArray) -> list[tuple[NDArray[np.bool_], str]]:
        """Per part, which configurations put the tool tip segment through the part's surface."""
        if self._tip is None or not self.meshes:
            return []
        start, end = self._tip
        tool = self.robot.fk(q)
        offset = self.robot.tcp[:3, 3]
        full = float(np.linalg.norm(offset))
        # the flange-to-TCP direction in the world: R_world_flange @ offset / |offset|
        axis = np.einsum("nij,j->ni", tool[:, :3, :3], self.robot.tcp[:3, :3].T @ (offset / full))
        origins = tool[:, :3, 3] - (full - start) * axis
        length = end - start
        out = []
        for name, mesh in self.meshes.items():
            lo, hi = mesh.bounds
            near = np.flatnonzero(np.all((origins >= lo - length) & (origins <= hi + length), axis=1))
            hit = np.zeros(len(q), dtype=bool)
            if near.size:
                o, d = origins[near], axis[near]
                with self._query_lock:  # the ray engine is not thread-safe
                    tri = np.asarray(mesh.ray.intersects_first(o, d))
                rays = np.flatnonzero(tri >= 0)
                if rays.size:
                    # distance along the ray to the hit triangle's plane, in float64
                    normal = mesh.face_normals[tri[rays]]
                    corner = mesh.triangles[tri[rays], 0]
                    along = np.einsum("ij,ij->i", normal, d[rays])
                    safe = np.where(np.abs(along) > 1e-12, along, 1.0)
                    dist = np.einsum("ij,ij->i", normal, corner - o[rays]) / safe
                    hit[near[rays[dist <= length]]] = True
            out.append((hit, name))
        return out

    @property
    def pair_names(self) -> list[tuple[str, str]]:
        """Names of the two objects of every checked pair."""
        objs = self.geometry.geometryObjects
        return [(objs[p.first].name, objs[p.second].name) for p in self.geometry.collisionPairs]

    def colliding(self, q: FloatArray) -> NDArray[np.bool_]:
        """Which configurations ``q`` (M, 6) [rad] collide, shape (M,).

        A broad phase first: pairs whose bounding spheres (robot) and boxes (parts) are apart in
        every configuration of the batch are not tested; the tool tip is tested by ray casting.
        """
        if len(q) == 0:
            return np.zeros(0, dtype=bool)
        active = self._active_pairs(q) if self.broad_phase else np.ones((len(self._pairs), 1), dtype=bool)
        chunk_of = np.arange(len(q)) // (self.CHUNK if self.broad_phase else len(q))
        out = np.zeros(len(q), dtype=bool)
        sets, which = np.unique(active.T, axis=0, return_inverse=True)
        for s_idx, pair_set in enumerate(sets):
            if not pair_set.any():
                continue
            rows = np.flatnonzero(which.ravel()[chunk_of] == s_idx)
            for data in self.pool.getGeometryDatas():
                for k, on in enumerate(pair_set):
                    if on:
                        data.activateCollisionPair(k)
                    else:
                        data.deactivateCollisionPair(k)
            res = pin.computeCollisionsInParallel(2, self.pool, np.asfortranarray(q[rows].T), True)
            out[rows] |= np.asarray(res, dtype=bool)
        for hit, _ in self._tip_hits(q):
            out |= hit
        return out

    def first_pair(self, q: FloatArray) -> str:
        """The first colliding pair of one configuration ``q`` (6,) as "a <-> b", or "".

        A tool tip inside a part is said with its depth: "tool tip 3.0 mm inside 'plate'".
        """
        for hit, part in self._tip_hits(q[None]):
            if hit[0]:
                depth = self.tip_depth(q, part)
                return (
                    f"tool tip {depth * 1e3:.1f} mm inside {part!r}" if depth is not None else f"{TIP_NAME} <-> {part}"
                )
        pin.computeCollisions(self.robot.model, self.model_data, self.geometry, self.data, q, False)
        names = self.pair_names
        for k, result in enumerate(self.data.collisionResults):
            if result.isCollision():
                a, b = names[k]
                return f"{_pretty(a)} <-> {_pretty(b)}"
        return ""

    def tip_depth(self, q: FloatArray, part: str) -> float | None:
        """How deep the TCP of configuration ``q`` (6,) is inside a cell part [m], or None if outside."""
        import trimesh

        tcp = self.robot.fk(q[None])[0][:3, 3]
        mesh = self.meshes[part]
        with self._query_lock:  # trimesh's rtree is not thread-safe
            closest, dist, tri = trimesh.proximity.closest_point(mesh, tcp[None])
        outward = np.asarray(mesh.face_normals[tri[0]])
        inside = float((tcp - closest[0]) @ outward) < 0.0
        return float(dist[0]) if inside else None


def _pretty(name: str) -> str:
    if name.startswith("cell:"):
        return name[5:]
    return name if name in (TOOL_NAME, TIP_NAME) else _link_of(name)
