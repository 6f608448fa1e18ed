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
    ) -> None:
        self.robot = robot
        self.contact_tolerance = float(contact_tolerance)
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
        tip_ids: list[int] = []
        full = float(np.linalg.norm(offset))
        tip_start = max(0.0, full - tip_clearance)
        tip_end = full - contact_tolerance - TIP_RADIUS
        if full > 1e-3 and tip_end > tip_start:
            flange = robot.model.frames[robot.flange_id]
            axis = offset / full
            rot = rotations_from_approach(axis[None], np.array([[1.0, 0.0, 0.0]]))[0]
            local = np.eye(4)
            local[:3, :3], local[:3, 3] = rot, axis * (tip_start + tip_end) / 2.0
            obj = pin.GeometryObject(
                TIP_NAME,
                flange.parentJoint,
                flange.parentFrame,
                pin.SE3(flange.placement.homogeneous @ local),
                coal.Capsule(TIP_RADIUS, tip_end - tip_start),
            )
            tip_ids.append(geom.addGeometryObject(obj))
        for pid in parts.values():
            for tid in tip_ids:
                geom.addCollisionPair(pin.CollisionPair(tid, pid))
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

    @property
    def pair_names(self) -> list[tuple[str, str]]:
        """Names of the two objects of every checked pair."""
        objs = self.geometry.geometryObjects
        return [(objs[p.first].name, objs[p.second].name) for p in self.geometry.collisionPairs]

    def colliding(self, q: FloatArray) -> NDArray[np.bool_]:
        """Which configurations ``q`` (M, 6) [rad] collide, shape (M,)."""
        if len(q) == 0:
            return np.zeros(0, dtype=bool)
        res = pin.computeCollisionsInParallel(2, self.pool, np.asfortranarray(q.T), True)
        return np.asarray(res, dtype=bool)

    def first_pair(self, q: FloatArray) -> str:
        """The first colliding pair of one configuration ``q`` (6,) as "a <-> b", or "".

        A tool tip inside a part is said with its depth: "tool tip 3.0 mm inside 'plate'".
        """
        pin.computeCollisions(self.robot.model, self.model_data, self.geometry, self.data, q, False)
        names = self.pair_names
        hits = [names[k] for k, result in enumerate(self.data.collisionResults) if result.isCollision()]
        for a, b in hits:
            if a == TIP_NAME and b.startswith("cell:"):
                depth = self.tip_depth(q, b[5:])
                if depth is not None:
                    return f"tool tip {depth * 1e3:.1f} mm inside {b[5:]!r}"
        for a, b in hits:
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
