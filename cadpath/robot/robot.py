"""A placed robot: Pinocchio model, base placement, TCP, forward and inverse kinematics.

The closed form is the arm's structure's (:attr:`RobotSpec.kinematics`, :mod:`cadpath.robot.structure`);
this module knows no structure's formulas. Joint limits hold for the controller's joint angles
(:func:`~cadpath.robot.models.controller_joints`), which are the model's except on Fanuc arms.

Frames: ``world`` is the cell's frame, ``base`` the robot's ``base_link``, ``flange`` its ``tool0``
and ``tool`` the TCP. ``T_world_tool = T_world_base @ T_base_flange(q) @ T_flange_tool``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, as_array, float_bits, to_float_array
from cadpath.errors import GeometryError
from cadpath.path.frames import invert_pose
from cadpath.path.poses import check_poses
from cadpath.robot.kinematics import Chain
from cadpath.robot.models import RobotSpec, controller_joints, model_joints, spec
from cadpath.robot.ur_ik import URParameters

_WORKERS = max(1, min(4, os.cpu_count() or 1))
_MIN_CHUNK = 2048
#: Largest block of poses solved at once (its temporaries are some 1.5 KB a pose); a long batch of
#: tool poses is solved in blocks of this size from its start, whatever its length, so that an
#: edit inside a long path leaves the other blocks as they were (:meth:`Robot.solve_ik_again`).
_IK_BLOCK = 2048
#: Largest block of a batch of placements' poses (:meth:`Robot.solve_ik_from_bases`).
_BASES_BLOCK = 8192
_POOL: ThreadPoolExecutor | None = None


def _executor() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_WORKERS, thread_name_prefix="cadpath-ik")
    return _POOL


def _in_blocks(n: int, solve: Callable[[int, int], IKSolution], block: int) -> IKSolution:
    """``solve(a, b)`` of poses ``a:b`` in blocks of ``block`` written into one result: the
    temporaries stay a block's size; numpy releases the GIL in its loops, so the blocks run in
    parallel threads."""
    q = np.empty((n, 8, 6))
    solved = np.empty((n, 8), dtype=bool)
    in_limits = np.empty((n, 8), dtype=bool)

    def one(a: int) -> None:
        b = min(n, a + block)
        part = solve(a, b)
        q[a:b], solved[a:b], in_limits[a:b] = part.q, part.solved, part.in_limits

    list(_executor().map(one, range(0, n, block)))
    return IKSolution(q, solved, in_limits)


#: IK branches whose forward kinematics misses the pose by more than this are discarded [m, rad].
IK_RESIDUAL = 1e-9


@dataclass(frozen=True, eq=False)
class IKSolution:
    """All IK branches of a batch of tool poses, with why each branch is or is not usable."""

    q: FloatArray
    """Joint angles, shape (N, 8, 6) [rad], each the representative modulo 2 pi within the limits nearest 0."""
    solved: NDArray[np.bool_]
    """The closed form has this branch and Pinocchio FK reproduces the pose, shape (N, 8)."""
    in_limits: NDArray[np.bool_]
    """Every joint has a representative within the model's limits, shape (N, 8)."""

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Solved and within limits, shape (N, 8)."""
        return self.solved & self.in_limits


@dataclass(eq=False)
class Robot:
    """An arm placed in the cell, with a tool."""

    spec: RobotSpec
    model: Any
    """Pinocchio ``Model``."""
    collision_model: Any
    """Pinocchio ``GeometryModel`` of the collision meshes."""
    visual_model: Any
    """Pinocchio ``GeometryModel`` of the visual meshes."""
    base: FloatArray = field(default_factory=lambda: np.eye(4))
    """``T_world_base``, shape (4, 4)."""
    tcp: FloatArray = field(default_factory=lambda: np.eye(4))
    """``T_flange_tool``, shape (4, 4)."""

    def __post_init__(self) -> None:
        self.base = check_poses(self.base, "base")[0]
        self.tcp = check_poses(self.tcp, "tcp")[0]
        self.chain = Chain.from_pinocchio(self.model, self.spec.flange, self.spec.base)
        if self.spec.limits_deg:  # the controller's ranges (Fanuc's J3 is not the model's joint 3)
            self.lower = np.radians([lo for lo, _ in self.spec.limits_deg])
            self.upper = np.radians([hi for _, hi in self.spec.limits_deg])
        else:
            self.lower = np.array(self.model.lowerPositionLimit, dtype=np.float64)
            self.upper = np.array(self.model.upperPositionLimit, dtype=np.float64)
        self.kinematics = self.spec.kinematics
        self._to_kinematics = invert_pose(self.kinematics.base_in_model)
        self.data = self.model.createData()
        self.flange_id = self.model.getFrameId(self.spec.flange)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dh(self) -> URParameters:
        return self.spec.dh

    @property
    def urdf_path(self) -> str:
        return str(self.spec.urdf_file())

    def to_controller(self, q: Any) -> FloatArray:
        """The controller's joint angles (..., 6) of the model's ``q`` [rad]."""
        return controller_joints(self.spec, np.asarray(q, dtype=np.float64))

    def from_controller(self, joints: Any) -> FloatArray:
        """The model's joint angles of the controller's ``joints`` (..., 6) [rad]."""
        return model_joints(self.spec, np.asarray(joints, dtype=np.float64))

    # -- forward kinematics --------------------------------------------------------------------

    def _check_q(self, q: Any) -> FloatArray:
        arr = to_float_array(q, "q", f"joint angles, shape (N, {self.model.nq}) [rad]")
        return as_array(arr[None] if arr.ndim == 1 else arr, "q", (None, self.model.nq))

    def flange_in_base(self, q: Any) -> FloatArray:
        """``T_base_flange`` for joint angles ``q`` (N, 6) [rad]: shape (N, 4, 4)."""
        return self.chain.forward_matrices(self._check_q(q))

    def fk(self, q: Any) -> FloatArray:
        """World poses of the tool ``T_world_tool`` for joint angles ``q`` (N, 6) [rad]: (N, 4, 4)."""
        return self.base @ self.flange_in_base(q) @ self.tcp

    def fk_pinocchio(self, q: Any) -> FloatArray:
        """:meth:`fk` computed one configuration at a time by ``pin.framesForwardKinematics``."""
        qs = self._check_q(q)
        out = np.empty((len(qs), 4, 4))
        for i, qi in enumerate(qs):
            pin.framesForwardKinematics(self.model, self.data, qi)
            out[i] = self.data.oMf[self.flange_id].homogeneous
        return self.base @ out @ self.tcp

    # -- inverse kinematics --------------------------------------------------------------------

    def tool_to_flange_in_base(self, poses: FloatArray) -> FloatArray:
        """``T_base_flange`` from ``T_world_tool``, shape (N, 4, 4)."""
        return invert_pose(self.base) @ poses @ invert_pose(self.tcp)

    def flange_in_dh(self, T_world_tool: FloatArray) -> FloatArray:
        """Flange poses in the frame the closed form works in, shape (N, 4, 4)."""
        return self._to_kinematics @ self.tool_to_flange_in_base(T_world_tool)

    def explain(self, T_world_tool: FloatArray) -> str:
        """Why no branch reaches a tool pose (4, 4), in the structure's words."""
        pose = self.flange_in_dh(np.asarray(T_world_tool)[None])[0]
        return str(self.kinematics.explain(pose[:3, :3], pose[:3, 3]))

    def solve_ik(self, T_world_tool: Any, *, verify: str = "batch", q6_hint: float | None = None) -> IKSolution:
        """All closed-form IK branches of tool poses, verified by forward kinematics.

        Args:
            T_world_tool: tool poses, shape (N, 4, 4) or (4, 4), world frame [m].
            verify: "batch" checks every branch with the vectorised evaluation of the Pinocchio
                model (:class:`~cadpath.robot.kinematics.Chain`); "pinocchio" with
                ``pin.framesForwardKinematics`` one branch at a time (slower, the same result).
            q6_hint: where the first pose is wrist-singular, the free joint's angle [rad] to stay
                nearest (UR: q6, OPW arms: q4; the joints the robot starts from); later poses take
                their neighbour's.

        Returns:
            :class:`IKSolution`; branches whose FK misses by more than 1e-9 m / 1e-9 rad are unsolved.
        """
        if verify not in ("batch", "pinocchio"):
            raise GeometryError(f"verify must be 'batch' or 'pinocchio', got {verify!r}")
        return self.solve_ik_rigid(check_poses(T_world_tool, "T_world_tool"), verify=verify, q6_hint=q6_hint)

    def solve_ik_rigid(self, poses: FloatArray, *, verify: str = "batch", q6_hint: float | None = None) -> IKSolution:
        """:meth:`solve_ik` of poses (N, 4, 4) known to be rigid, not checked again: turned copies
        of checked targets, say (the rotation search's grid, where the check would cost about a
        tenth of the IK)."""
        if verify not in ("batch", "pinocchio"):
            raise GeometryError(f"verify must be 'batch' or 'pinocchio', got {verify!r}")
        if verify != "batch" or len(poses) <= _MIN_CHUNK:
            return self._solve_ik(poses, verify, q6_hint)
        return _in_blocks(
            len(poses), lambda a, b: self._solve_ik(poses[a:b], verify, q6_hint if a == 0 else None), _IK_BLOCK
        )

    def solve_ik_again(
        self, T_world_tool: Any, earlier: tuple[FloatArray, IKSolution] | None, *, q6_hint: float | None = None
    ) -> IKSolution:
        """:meth:`solve_ik` of tool poses, taking from ``earlier`` (poses and this robot's
        :meth:`solve_ik` of them, with the same ``q6_hint``) each block of the batch whose poses
        are the same to the bit: the result is :meth:`solve_ik`'s to the bit, in the time of the
        blocks that changed (an edit inside a long path solves the blocks it touches)."""
        poses = check_poses(T_world_tool, "T_world_tool")
        n = len(poses)
        if earlier is None or n <= _MIN_CHUNK or len(earlier[0]) <= _MIN_CHUNK or len(earlier[1].q) != len(earlier[0]):
            return self.solve_ik_rigid(poses, q6_hint=q6_hint)
        old_poses, old = earlier
        bits, old_bits = float_bits(poses), float_bits(old_poses)

        def part(a: int, b: int) -> IKSolution:
            # the earlier batch solved the same block (its poses and its bounds): the same result
            if b == min(a + _IK_BLOCK, len(old_poses)) and np.array_equal(bits[a:b], old_bits[a:b]):
                return IKSolution(old.q[a:b], old.solved[a:b], old.in_limits[a:b])
            return self._solve_ik(poses[a:b], "batch", q6_hint if a == 0 else None)

        return _in_blocks(n, part, _IK_BLOCK)

    def solve_ik_from_bases(self, bases: FloatArray, T_world_tool: Any) -> IKSolution:
        """The IK of the same tool poses from several base placements, in one batch: shape
        (B * N, ...), placement by placement. Each placement's part is what the robot placed there
        gives (``replace(robot, base=b).solve_ik(poses)``: the same arithmetic), except that a
        wrist-singular pose may take its free joint from the previous placement's last pose.

        Args:
            bases: ``T_world_base`` of each placement, shape (B, 4, 4).
            T_world_tool: tool poses, shape (N, 4, 4).
        """
        poses = check_poses(T_world_tool, "T_world_tool")
        bases = check_poses(bases, "bases")
        tcp_inv = invert_pose(self.tcp)
        flange = np.concatenate([invert_pose(b) @ poses @ tcp_inv for b in bases]) if len(bases) else poses[:0]
        if len(flange) <= _MIN_CHUNK:
            return self._solve_flange(flange, "batch")
        block = max(_MIN_CHUNK, min(_BASES_BLOCK, -(-len(flange) // (2 * _WORKERS))))
        return _in_blocks(len(flange), lambda a, b: self._solve_flange(flange[a:b], "batch"), block)

    def _solve_ik(self, poses: FloatArray, verify: str, q6_hint: float | None = None) -> IKSolution:
        return self._solve_flange(self.tool_to_flange_in_base(poses), verify, q6_hint)

    def _solve_flange(self, flange: FloatArray, verify: str, q6_hint: float | None = None) -> IKSolution:
        """IK of flange poses ``T_base_flange`` (N, 4, 4)."""
        kin_pose = self._to_kinematics @ flange  # as flange_in_dh, reusing the flange poses for the check below
        qs, solved = self.kinematics.solve(kin_pose[:, :3, :3], kin_pose[:, :3, 3], q6_hint)  # (6, 8, N), (8, N)
        n = len(flange)
        flat = qs.reshape(6, 8 * n)
        if verify == "batch":
            rot, pos = self.chain.forward(flat)  # (3, 3, 8N), (3, 8N)
        else:
            mats = self.tool_to_flange_in_base(self.fk_pinocchio(flat.T))
            rot, pos = np.moveaxis(mats[:, :3, :3], 0, -1), mats[:, :3, 3].T
        want_rot = np.moveaxis(flange[:, :3, :3], 0, -1)[:, :, None, :]  # (3, 3, 1, N)
        want_pos = flange[:, :3, 3].T[:, None, :]  # (3, 1, N)
        pos_err = np.sqrt(np.sum((pos.reshape(3, 8, n) - want_pos) ** 2, axis=0))
        rot_err = np.max(np.abs(rot.reshape(3, 3, 8, n) - want_rot), axis=(0, 1))
        solved = (solved & (pos_err <= IK_RESIDUAL) & (rot_err <= IK_RESIDUAL)).T  # (N, 8)
        q, in_limits = self.within_limits(np.transpose(qs, (2, 1, 0)))
        q = np.where(solved[..., None], q, 0.0)
        return IKSolution(q, solved, in_limits & solved)

    def ik(self, T_world_tool: Any) -> tuple[FloatArray, NDArray[np.bool_]]:
        """All IK branches of tool poses: ``(q (N, 8, 6) [rad], valid (N, 8))``.

        Valid branches are solved in closed form, verified by forward kinematics and within the
        joint limits (angles offered modulo 2 pi). A target with no valid branch is proven
        unreachable (or outside the limits); see :meth:`solve_ik` for which.
        """
        sol = self.solve_ik(T_world_tool)
        return sol.q, sol.valid

    def within_limits(self, q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Representatives of ``q`` (..., 6) modulo 2 pi within the limits, nearest 0; and which all fit.

        The limits hold for the controller's joints; the representatives are chosen there."""
        if self.spec.j23_coupling:
            rep, ok = self._within_limits(self.to_controller(q))
            return self.from_controller(rep), ok
        return self._within_limits(q)

    def _within_limits(self, q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        if np.all(self.lower <= -np.pi) and np.all(self.upper >= np.pi) and np.all(np.abs(q) <= np.pi):
            return q, np.ones(q.shape[:-1], dtype=bool)
        lo, hi = self.lower - tol.JOINT_LIMIT, self.upper + tol.JOINT_LIMIT
        fits = (q >= lo) & (q <= hi)
        up, down = q + 2 * np.pi, q - 2 * np.pi
        fits_up = (up >= lo) & (up <= hi)
        fits_down = (down >= lo) & (down <= hi)
        out = np.where(fits, q, np.where(fits_up & ((np.abs(up) <= np.abs(down)) | ~fits_down), up, down))
        ok = fits | fits_up | fits_down
        return out, np.all(ok, axis=-1)

    def limit_margin(self, q: FloatArray) -> FloatArray:
        """Smallest distance of any joint to its limit [rad], shape q.shape[:-1]; negative outside."""
        return np.min(self.limit_distances(q), axis=-1)

    def limit_distances(self, q: FloatArray) -> FloatArray:
        """Each joint's distance to its nearer limit [rad] (the controller's joints), shape q.shape."""
        c = self.to_controller(q) if self.spec.j23_coupling else q
        return np.minimum(c - self.lower, self.upper - c)

    # -- differential kinematics ---------------------------------------------------------------

    def manipulability(self, q: FloatArray) -> FloatArray:
        """Yoshikawa's measure ``|det J|`` for joint angles (..., 6) (the structure's closed form,
        tested against Pinocchio's Jacobian); invariant to the tool offset."""
        return np.asarray(self.kinematics.manipulability(q))

    def singularity_ratios(self, q: FloatArray, options: Any) -> FloatArray:
        """The wrist, elbow and shoulder measures over their thresholds, shape (3, ...)."""
        from cadpath.robot.structure import singularity_ratios

        q = np.asarray(q)
        if q.ndim != 2 or len(q) < 4 * _MIN_CHUNK * _WORKERS:
            return singularity_ratios(self.kinematics, q, options)
        # many configurations: in blocks on the IK's threads (numpy releases the GIL in its loops)
        out = np.empty((3, len(q)))
        edges = np.linspace(0, len(q), 2 * _WORKERS + 1).astype(np.int64)

        def block(k: int) -> None:
            a, b = edges[k], edges[k + 1]
            out[:, a:b] = singularity_ratios(self.kinematics, q[a:b], options)

        list(_executor().map(block, range(len(edges) - 1)))
        return out

    def shoulder_offset(self, q: FloatArray) -> FloatArray:
        """The shoulder measure [m]: zero with the wrist over the base axis."""
        return np.asarray(self.kinematics.singularity_measures(q)[2])

    def refine(
        self, T_world_tool: Any, q0: Any, *, iterations: int = 50, damping: float = 1e-6
    ) -> tuple[FloatArray, bool]:
        """Damped-least-squares IK with Pinocchio from ``q0``, for poses at the edge of precision.

        Returns:
            ``(q (6,) [rad], converged)``; converged when the error twist is below 1e-10.
        """
        target = pin.SE3(self.tool_to_flange_in_base(check_poses(T_world_tool, "T_world_tool"))[0])
        q = np.array(q0, dtype=np.float64).reshape(self.model.nq)
        for _ in range(iterations):
            pin.framesForwardKinematics(self.model, self.data, q)
            err = pin.log6(self.data.oMf[self.flange_id].actInv(target)).vector
            if np.linalg.norm(err) < 1e-10:
                return q, True
            jac = pin.computeFrameJacobian(self.model, self.data, q, self.flange_id, pin.LOCAL)
            step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), err)
            q = pin.integrate(self.model, q, step)
        return q, False


def load_robot(name: str = "ur5", *, base: Any = None, tcp: Any = None) -> Robot:
    """Load an arm through Pinocchio (UR arms from example-robot-data, the others from the URDF
    made from their parameters).

    Args:
        name: a key of :data:`cadpath.robot.models.ROBOTS` ("ur5", "irb2400", "kr16", ...).
        base: ``T_world_base``, the robot's base_link in the cell, shape (4, 4); identity by default.
        tcp: ``T_flange_tool``, the TCP in the flange (tool0) frame, shape (4, 4); identity by default.

    Returns:
        :class:`Robot` with its kinematic model, collision and visual geometry (SRDF pairs removed).
    """
    s = spec(name)
    root = s.urdf_file().parents[4] if s.urdf else s.urdf_file().parent
    urdf, srdf = str(s.urdf_file()), str(s.srdf_file())
    model = pin.buildModelFromUrdf(urdf)
    collision = pin.buildGeomFromUrdf(model, urdf, pin.COLLISION, package_dirs=[str(root)])
    visual = pin.buildGeomFromUrdf(model, urdf, pin.VISUAL, package_dirs=[str(root)])
    collision.addAllCollisionPairs()
    pin.removeCollisionPairs(model, collision, srdf)
    return Robot(s, model, collision, visual, np.eye(4) if base is None else base, np.eye(4) if tcp is None else tcp)
