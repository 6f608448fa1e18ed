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

TOOL_NAME = "tool"
TIP_NAME = "tool tip"
#: Radius of the capsule standing for the tool tip [m].
TIP_RADIUS = 0.001
#: A geometry this close to the last joint's axis [m] (and this parallel to it) turns round it
#: without moving: its collisions are the earlier joints' (see :attr:`CollisionChecker.arm_pairs`).
ROUND_TOLERANCE = 1e-9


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


#: Ray queries on the parts' meshes, one at a time (their engines are not thread-safe and are
#: shared by every checker built on the same meshes).
_RAY_LOCK = threading.Lock()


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
        self._query_lock = _RAY_LOCK  # the parts' ray engines are shared by every checker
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
                if _link_of(gname) not in robot.spec.mount_links:  # the base sits on its mounting surface
                    geom.addCollisionPair(pin.CollisionPair(gid, pid))
            if tool_id is not None:
                geom.addCollisionPair(pin.CollisionPair(tool_id, pid))
        if tool_id is not None:
            for gname, gid in robot_geoms.items():
                if _link_of(gname) not in robot.spec.tool_links:  # attached to it, or touching it by construction
                    geom.addCollisionPair(pin.CollisionPair(gid, tool_id))
        self.geometry = geom
        self.data = geom.createData()
        self.model_data = robot.model.createData()
        self.pool = pin.GeometryPool(robot.model, geom, 2)
        self._prepare_broad_phase(base_inv)
        self._tip_on_axis = self._tip is not None and self._tip_round()

    # -- broad phase -------------------------------------------------------------------------

    def _prepare_broad_phase(self, base_inv: FloatArray) -> None:
        """Bounding spheres of the robot's geometry (a few along each long link, in their joints'
        frames), boxes of groups of each part's triangles (in the robot's base frame), and the
        robot-robot pairs that cannot come into contact (dropped)."""
        objs = self.geometry.geometryObjects
        self._part_box: dict[int, tuple[FloatArray, FloatArray]] = {}
        """part geometry -> leaf boxes (lo (L, 3), hi (L, 3)) of its triangles"""
        self._spheres: dict[int, tuple[int, FloatArray, FloatArray]] = {}
        """geometry -> (joint, centres (K, 3) in the joint's frame, radii (K,))"""
        for i, g in enumerate(objs):
            if g.name.startswith("cell:"):
                mesh = self.meshes[g.name[5:]]
                verts = np.asarray(mesh.vertices) @ base_inv[:3, :3].T + base_inv[:3, 3]
                self._part_box[i] = _leaf_boxes(verts[np.asarray(mesh.faces)])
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
        self._never = np.array([self._cannot_touch(a, b) for a, b in self._pairs], dtype=bool)
        turning = {i for i, g in enumerate(objs) if not g.name.startswith("cell:") and not self._round_last(g)}
        self._arm_pair = np.array([a not in turning and b not in turning for a, b in self._pairs], dtype=bool)
        self._tested = {
            g for k, pair in enumerate(self._pairs) if not self._never[k] for g in pair if g not in self._part_box
        }
        parts = list(self._part_box)
        self._part_row = {g: row for row, g in enumerate(parts)}
        if parts:
            self._leaves = tuple(np.concatenate([self._part_box[g][side] for g in parts]) for side in (0, 1))
            self._leaf_starts = np.cumsum([0] + [len(self._part_box[g][0]) for g in parts[:-1]])
        else:
            self._leaves = (np.zeros((0, 3)), np.zeros((0, 3)))
            self._leaf_starts = np.zeros(0, dtype=np.int64)

    def _on_last_axis(self, joint: int, placement: FloatArray) -> bool:
        """Whether a frame (4, 4) on ``joint`` lies on the last joint's axis with its z along it."""
        model = self.robot.model
        if joint != model.njoints - 1:
            return False
        axis = np.eye(3)[self.robot.chain.axes[-1]]
        z, origin = placement[:3, 2], placement[:3, 3]
        return bool(
            np.linalg.norm(np.cross(z, axis)) < ROUND_TOLERANCE
            and np.linalg.norm(np.cross(origin, axis)) < ROUND_TOLERANCE
        )

    def _round_last(self, g: Any) -> bool:
        """Whether a robot geometry does not move with the last joint: it is on an earlier one, or
        it is a cylinder, capsule or sphere on the last joint's axis (turning about it leaves it)."""
        if g.parentJoint != self.robot.model.njoints - 1:
            return True
        if isinstance(g.geometry, coal.Sphere):
            axis = np.eye(3)[self.robot.chain.axes[-1]]
            return bool(np.linalg.norm(np.cross(g.placement.translation, axis)) < ROUND_TOLERANCE)
        if isinstance(g.geometry, coal.Cylinder | coal.Capsule):
            return self._on_last_axis(g.parentJoint, g.placement.homogeneous)
        return False

    def _tip_round(self) -> bool:
        """Whether the tool tip's segment lies on the last joint's axis (the flange-to-TCP line is it)."""
        flange = self.robot.model.frames[self.robot.flange_id]
        place = flange.placement.homogeneous.copy()
        offset = self.robot.tcp[:3, 3]
        z = place[:3, :3] @ (offset / max(float(np.linalg.norm(offset)), 1e-12))
        line = np.eye(4)
        line[:3, 3] = place[:3, 3]
        line[:3, 2] = z
        return self._on_last_axis(flange.parentJoint, line)

    @property
    def arm_pairs(self) -> NDArray[np.bool_]:
        """Which checked pairs do not move with the last joint (per :attr:`pair_names`): their
        verdict is a function of the joints before it, shared by every configuration that differs
        only in the last joint (a tool turned about its own axis, when the TCP is on that axis)."""
        return self._arm_pair.copy()

    def _cannot_touch(self, a: int, b: int) -> bool:
        """Whether two robot geometries are kept apart by the kinematics alone.

        Two bodies on the same joint have a fixed relative pose: apart there (or touching by
        construction, like the tool on the flange) means never to be tested. Two bodies one joint
        apart are swept through that joint's range in 1 degree steps: if their distance always
        exceeds what the joint's motion between two samples can move any point of the child body
        (its furthest point from the joint times the step), they never touch.
        """
        if a in self._part_box or b in self._part_box:
            return False
        ja, jb = self._spheres[a][0], self._spheres[b][0]
        if ja > jb:
            a, b, ja, jb = b, a, jb, ja
        model = self.robot.model
        if jb == ja:
            return True  # a fixed relative pose: a contact there would be in every configuration
        if model.parents[jb] != ja:
            return False
        _, centres, radii = self._spheres[b]
        reach = float(np.max(np.linalg.norm(centres, axis=1) + radii))  # from the joint's axis
        step = np.radians(1.0)
        lo, hi = float(model.lowerPositionLimit[jb - 1]), float(model.upperPositionLimit[jb - 1])
        q = pin.neutral(model)
        data, geom_data = model.createData(), self.geometry.createData()
        objs = self.geometry.geometryObjects
        request = coal.DistanceRequest()
        for angle in np.arange(lo, hi + step, step):
            q[jb - 1] = angle
            pin.updateGeometryPlacements(model, data, self.geometry, geom_data, q)
            result = coal.DistanceResult()
            place_a, place_b = geom_data.oMg[a], geom_data.oMg[b]
            coal.distance(
                objs[a].geometry,
                coal.Transform3s(place_a.rotation, place_a.translation),
                objs[b].geometry,
                coal.Transform3s(place_b.rotation, place_b.translation),
                request,
                result,
            )
            if result.min_distance <= reach * step:
                return False
        return True

    def _sphere_centres(self, q: FloatArray) -> dict[int, FloatArray]:
        """Centres of every robot geometry's spheres in the base frame, ``{geometry: (K, 3, M)}``."""
        frames = self.robot.chain.joint_frames(np.ascontiguousarray(q.T))
        out = {}
        for i, (j, centres, _) in self._spheres.items():
            if i not in self._tested:
                continue
            if j == 0:
                out[i] = np.repeat(centres[:, :, None], len(q), axis=2)
                continue
            rot, pos = frames[j - 1]  # (3, 3, M), (3, M)
            c = np.empty((len(centres), 3, len(q)))
            for k, (x, y, z) in enumerate(centres):  # R @ centre + p, one sphere at a time
                c[k] = pos + rot[:, 0] * x + rot[:, 1] * y + rot[:, 2] * z
            out[i] = c
        return out

    #: Consecutive configurations whose bounding volumes are swept together in the broad phase.
    CHUNK = 128
    #: Batches this small go to the narrow phase directly.
    FEW = 32

    def _active_pairs(self, q: FloatArray) -> NDArray[np.bool_]:
        """Which pairs may touch in each configuration, shape (M, P).

        Conservative: a pair left out of a configuration cannot collide in it. Per chunk of
        :attr:`CHUNK` consecutive configurations, each sphere's box swept over the chunk (inflated
        by its radius) is tested against the other body's swept boxes or the boxes of the part's
        triangle groups; robot-robot pairs that pass are then tested sphere against sphere in
        each configuration of the chunk. Pairs the kinematics keeps apart are never tested.
        """
        m = len(q)
        active = np.zeros((m, len(self._pairs)), dtype=bool)
        if m <= self.FEW:  # the broad phase would cost more than it saves
            active[:] = ~self._never
            return active
        starts = np.arange(0, m, self.CHUNK)
        chunk_of = np.arange(m) // self.CHUNK
        centres = self._sphere_centres(q)
        boxes = {}
        for i, c in centres.items():
            r = self._spheres[i][2][:, None, None]
            boxes[i] = (np.minimum.reduceat(c, starts, axis=2) - r, np.maximum.reduceat(c, starts, axis=2) + r)
        # every robot body against the triangle groups of all parts at once: (parts, chunks)
        leaf_lo, leaf_hi = self._leaves[0][:, :, None], self._leaves[1][:, :, None]  # (L, 3, 1)
        near_parts = {}
        for i, (alo, ahi) in boxes.items() if self._part_box else ():
            overlap = np.all((alo[:, None] <= leaf_hi[None] + 1e-6) & (leaf_lo[None] <= ahi[:, None] + 1e-6), axis=2)
            near_parts[i] = np.logical_or.reduceat(overlap.any(axis=0), self._leaf_starts, axis=0)
        for k, (a, b) in enumerate(self._pairs):
            if self._never[k]:
                continue
            if b in self._part_box:
                active[:, k] = near_parts[a][self._part_row[b]][chunk_of]
                continue
            (alo, ahi), (blo, bhi) = boxes[a], boxes[b]  # (K, 3, C)
            overlap = np.all((alo[:, None] <= bhi[None] + 1e-6) & (blo[None] <= ahi[:, None] + 1e-6), axis=2)
            near = overlap.any(axis=(0, 1))
            if not near.any():
                continue
            rows = np.flatnonzero(near[chunk_of])
            ca, cb = centres[a][:, :, rows], centres[b][:, :, rows]  # (K, 3, R)
            hit = np.zeros(len(rows), dtype=bool)
            for ra, xa in zip(self._spheres[a][2], ca, strict=True):
                for rb, xb in zip(self._spheres[b][2], cb, strict=True):
                    d = xa - xb
                    hit |= d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= (ra + rb + 1e-6) ** 2
            active[rows, k] = hit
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
    def pairs_kept_apart(self) -> list[tuple[str, str]]:
        """The robot pairs the broad phase never tests: the kinematics keeps them apart."""
        return [pair for pair, never in zip(self.pair_names, self._never, strict=True) if never]

    @property
    def pair_names(self) -> list[tuple[str, str]]:
        """Names of the two objects of every checked pair."""
        objs = self.geometry.geometryObjects
        return [(objs[p.first].name, objs[p.second].name) for p in self.geometry.collisionPairs]

    def colliding(self, q: FloatArray, *, arm_only: bool = False) -> NDArray[np.bool_]:
        """Which configurations ``q`` (M, 6) [rad] collide, shape (M,).

        A broad phase first: pairs whose bounding spheres (robot) and boxes (parts) are apart in
        every configuration of the batch are not tested; the tool tip is tested by ray casting.
        ``arm_only``: test only the :attr:`arm_pairs` (and the tool tip when it lies on the last
        joint's axis): what every configuration that differs from ``q`` in the last joint alone shares.
        """
        if len(q) == 0:
            return np.zeros(0, dtype=bool)
        active = self._active_pairs(q) if self.broad_phase else np.ones((len(q), len(self._pairs)), bool)
        if arm_only:
            active &= self._arm_pair
        out = np.zeros(len(q), dtype=bool)
        # group the configurations by their set of pairs, a row of bits as one opaque key
        packed = np.ascontiguousarray(np.packbits(active, axis=1))
        keys = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
        sets, first, which = np.unique(keys, return_index=True, return_inverse=True)
        for s_idx in range(len(sets)):
            pair_set = active[first[s_idx]]
            if not pair_set.any():
                continue
            rows = np.flatnonzero(which.ravel() == s_idx)
            for data in self.pool.getGeometryDatas():
                for k, on in enumerate(pair_set):
                    if on:
                        data.activateCollisionPair(k)
                    else:
                        data.deactivateCollisionPair(k)
            res = pin.computeCollisionsInParallel(2, self.pool, np.asfortranarray(q[rows].T), True)
            out[rows] |= np.asarray(res, dtype=bool)
        if not arm_only or self._tip_on_axis:
            for hit, _ in self._tip_hits(q):
                out |= hit
        return out

    def touches(self, q: FloatArray) -> bool:
        """Whether one configuration ``q`` (6,) has any colliding pair, every pair tested exactly and
        stopping at the first (no broad phase, no tool-tip ray test): a planner's fast check of one
        state, about ten times faster than :meth:`colliding` of one configuration."""
        return bool(pin.computeCollisions(self.robot.model, self.model_data, self.geometry, self.data, q, True))

    def tip_inside(self, q: FloatArray) -> tuple[str, float | None] | None:
        """The part the tool tip of configuration ``q`` (6,) passes into, with how deep the TCP is
        inside it [m] (None: the TCP is outside, the tip crosses a surface), or None."""
        for hit, part in self._tip_hits(q[None]):
            if hit[0]:
                return part, self.tip_depth(q, part)
        return None

    def first_pair(self, q: FloatArray, tip: tuple[str, float | None] | bool | None = True) -> str:
        """The first colliding pair of one configuration ``q`` (6,) as "a <-> b", or "".

        A tool tip inside a part is said with its depth: "tool tip 3.0 mm inside 'plate'".
        ``tip``: :meth:`tip_inside` of ``q`` when already known (True: find it here).
        """
        found = self.tip_inside(q) if tip is True else tip
        if isinstance(found, tuple):
            part, depth = found
            return f"tool tip {depth * 1e3:.1f} mm inside {part!r}" if depth is not None else f"{TIP_NAME} <-> {part}"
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


def _leaf_boxes(tris: FloatArray, leaves: int = 32) -> tuple[FloatArray, FloatArray]:
    """Boxes (lo (L, 3), hi (L, 3)) around groups of triangles ``tris`` (F, 3, 3), split at the
    median of their centroids along the longest side until there are about ``leaves`` groups.
    Boxes of the surface, not of the volume: like the triangle-mesh narrow phase, they see
    a link that touches a part's surface."""
    centroids = tris.mean(axis=1)
    groups = [np.arange(len(tris))]
    while len(groups) < leaves:
        big = max(range(len(groups)), key=lambda g: len(groups[g]))
        idx = groups[big]
        if len(idx) < 2:
            break
        c = centroids[idx]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = idx[np.argsort(c[:, axis], kind="stable")]
        half = len(order) // 2
        groups[big : big + 1] = [order[:half], order[half:]]
    lo = np.array([tris[g].reshape(-1, 3).min(axis=0) for g in groups])
    hi = np.array([tris[g].reshape(-1, 3).max(axis=0) for g in groups])
    return lo, hi


def _pretty(name: str) -> str:
    if name.startswith("cell:"):
        return name[5:]
    return name if name in (TOOL_NAME, TIP_NAME) else _link_of(name)
