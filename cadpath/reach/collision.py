"""Collision checking of robot configurations with Pinocchio's collision geometry (coal).

The geometry model holds the robot's collision meshes (from the URDF; pairs the SRDF disables are
not checked), a cylinder standing for the tool from the flange to the TCP, and the cell parts as
triangle-mesh BVHs fixed in the world. Checked pairs: robot-robot (per the SRDF), robot-cell and
tool-cell, and tool against the arm links it does not touch by construction. The part the robot
stands on is not checked against the base link, which rests on it.
"""

from __future__ import annotations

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
    ) -> None:
        self.robot = robot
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
        """The first colliding pair of one configuration ``q`` (6,) as "a <-> b", or ""."""
        pin.computeCollisions(self.robot.model, self.model_data, self.geometry, self.data, q, False)
        names = self.pair_names
        for k, result in enumerate(self.data.collisionResults):
            if result.isCollision():
                a, b = names[k]
                return f"{_pretty(a)} <-> {_pretty(b)}"
        return ""


def _pretty(name: str) -> str:
    if name.startswith("cell:"):
        return name[5:]
    return name if name == TOOL_NAME else _link_of(name)
