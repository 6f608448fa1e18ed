"""A placed robot: Pinocchio model, base placement, TCP, forward and inverse kinematics.

Frames: ``world`` is the cell's frame, ``base`` the robot's ``base_link``, ``flange`` its ``tool0``
and ``tool`` the TCP. ``T_world_tool = T_world_base @ T_base_flange(q) @ T_flange_tool``.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, as_array, to_float_array
from cadpath.errors import GeometryError
from cadpath.path.frames import invert_pose
from cadpath.path.poses import check_poses
from cadpath.robot import ur_ik
from cadpath.robot.controller import T_BASE_LINK_CONTROLLER
from cadpath.robot.kinematics import Chain
from cadpath.robot.models import RobotSpec, URParameters, share_dir, spec

_WORKERS = max(1, min(4, os.cpu_count() or 1))
_MIN_CHUNK = 2048
#: Largest block of poses solved at once (its temporaries are some 1.5 KB a pose).
_IK_BLOCK = 8192
_POOL: ThreadPoolExecutor | None = None


def _executor() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_WORKERS, thread_name_prefix="cadpath-ik")
    return _POOL


#: IK branches whose forward kinematics misses the pose by more than this are discarded [m, rad].
IK_RESIDUAL = 1e-9

# Pinocchio's base_link -> tool0 equals Rz(pi) @ T_DH(q): the DH base is the controller's Base frame
_DH_BASE_LINK = invert_pose(T_BASE_LINK_CONTROLLER)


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
    """A UR robot placed in the cell, with a tool."""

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
        self.lower = np.array(self.model.lowerPositionLimit, dtype=np.float64)
        self.upper = np.array(self.model.upperPositionLimit, dtype=np.float64)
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
        return str(share_dir() / self.spec.urdf)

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
        """Flange poses in the DH base frame the closed-form IK works in, shape (N, 4, 4)."""
        return _DH_BASE_LINK @ self.tool_to_flange_in_base(T_world_tool)

    def solve_ik(self, T_world_tool: Any, *, verify: str = "batch", q6_hint: float | None = None) -> IKSolution:
        """All closed-form IK branches of tool poses, verified by forward kinematics.

        Args:
            T_world_tool: tool poses, shape (N, 4, 4) or (4, 4), world frame [m].
            verify: "batch" checks every branch with the vectorised evaluation of the Pinocchio
                model (:class:`~cadpath.robot.kinematics.Chain`); "pinocchio" with
                ``pin.framesForwardKinematics`` one branch at a time (slower, the same result).
            q6_hint: where the first pose is wrist-singular, the q6 [rad] to stay nearest (the
                joints the robot starts from); later poses take their neighbour's.

        Returns:
            :class:`IKSolution`; branches whose FK misses by more than 1e-9 m / 1e-9 rad are unsolved.
        """
        if verify not in ("batch", "pinocchio"):
            raise GeometryError(f"verify must be 'batch' or 'pinocchio', got {verify!r}")
        poses = check_poses(T_world_tool, "T_world_tool")
        n = len(poses)
        if verify != "batch" or n <= _MIN_CHUNK:
            return self._solve_ik(poses, verify, q6_hint)
        # blocks of poses written into the result: the temporaries stay a block's size; numpy
        # releases the GIL in its loops, so the blocks run in parallel threads
        q = np.empty((n, 8, 6))
        solved = np.empty((n, 8), dtype=bool)
        in_limits = np.empty((n, 8), dtype=bool)
        block = max(_MIN_CHUNK, min(_IK_BLOCK, -(-n // (2 * _WORKERS))))

        def solve(a: int) -> None:
            b = min(n, a + block)
            part = self._solve_ik(poses[a:b], verify, q6_hint if a == 0 else None)
            q[a:b], solved[a:b], in_limits[a:b] = part.q, part.solved, part.in_limits

        list(_executor().map(solve, range(0, n, block)))
        return IKSolution(q, solved, in_limits)

    def _solve_ik(self, poses: FloatArray, verify: str, q6_hint: float | None = None) -> IKSolution:
        flange = self.tool_to_flange_in_base(poses)
        dh_pose = _DH_BASE_LINK @ flange  # as flange_in_dh, reusing the flange poses for the check below
        qs, solved = ur_ik.solve(self.dh, dh_pose[:, :3, :3], dh_pose[:, :3, 3])  # (6, 8, N), (8, N)
        n = len(poses)
        qs, solved = self._resolve_wrist_singular(dh_pose, qs, solved, q6_hint)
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

    def _resolve_wrist_singular(
        self, dh_pose: FloatArray, qs: FloatArray, solved: NDArray[np.bool_], q6_hint: float | None = None
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """At sin q5 = 0 the pose fixes only q4 + q6 (or q4 - q6), but q6 also moves the wrist's d5
        offset round the common axis, so it decides whether the forearm can close: choose, per
        branch, the q6 nearest the neighbouring target's (continuity) for which the arm closes.

        Candidates are the hint plus offsets of up to 180 degrees in 2.5 degree steps, nearest
        first; every one is verified by forward kinematics afterwards like any branch.
        """
        singular = np.abs(np.sin(qs[4])) < 1e-10  # (8, N)
        cols = np.flatnonzero(singular.any(axis=0))
        n = qs.shape[2]
        if cols.size == 0:
            return qs, solved
        # each run of singular poses holds the q6 of the pose before it (after it for a run at
        # the start; the joints the robot starts from where given), so the wrist stays continuous
        plain = ~singular.any(axis=0)
        idx = np.arange(n)
        before = np.maximum.accumulate(np.where(plain, idx, -1))[cols]
        after = np.minimum.accumulate(np.where(plain, idx, n)[::-1])[::-1][cols]
        anchor = np.where(before >= 0, before, np.minimum(after, n - 1))
        hint = qs[5][:, anchor].reshape(2, 2, 2, -1)[:, :, 0]  # q6 per shoulder, wrist
        hint = np.where(plain[anchor][None, None, :], hint, 0.0)
        if q6_hint is not None:  # the run at the start: nearest the joints the robot starts from
            hint[:, :, before < 0] = float(q6_hint)
        steps = np.radians(2.5) * np.arange(1, 73)
        offsets = np.concatenate([[0.0], np.ravel(np.column_stack([steps, -steps]))])[:-1]  # nearest first
        k, m = len(offsets), cols.size
        tiled = np.tile(cols, k)
        hints = (hint[:, :, None, :] + offsets[None, None, :, None]).reshape(2, 2, k * m)
        q_all, ok_all = ur_ik.solve(self.dh, dh_pose[tiled, :3, :3], dh_pose[tiled, :3, 3], hints)
        q_all = q_all.reshape(6, 8, k, m)
        ok_all = ok_all.reshape(8, k, m)
        first = np.argmax(ok_all, axis=1)  # (8, M): the nearest candidate that closes
        q_fix = np.take_along_axis(q_all, first[None, :, None, :], axis=2)[:, :, 0]
        ok_fix = np.take_along_axis(ok_all, first[:, None, :], axis=1)[:, 0]
        use = singular[:, cols]
        qs[:, :, cols] = np.where(use[None], q_fix, qs[:, :, cols])
        solved[:, cols] = np.where(use, ok_fix, solved[:, cols])
        return qs, solved

    def ik(self, T_world_tool: Any) -> tuple[FloatArray, NDArray[np.bool_]]:
        """All IK branches of tool poses: ``(q (N, 8, 6) [rad], valid (N, 8))``.

        Valid branches are solved in closed form, verified by forward kinematics and within the
        joint limits (angles offered modulo 2 pi). A target with no valid branch is proven
        unreachable (or outside the limits); see :meth:`solve_ik` for which.
        """
        sol = self.solve_ik(T_world_tool)
        return sol.q, sol.valid

    def within_limits(self, q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Representatives of ``q`` (..., 6) modulo 2 pi within the limits, nearest 0; and which all fit."""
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
        return np.min(np.minimum(q - self.lower, self.upper - q), axis=-1)

    # -- differential kinematics ---------------------------------------------------------------

    def manipulability(self, q: FloatArray) -> FloatArray:
        """Yoshikawa's measure ``|det J|`` for joint angles (..., 6); invariant to the tool offset.

        For UR arms ``det J = a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234)`` (tested against Pinocchio's
        Jacobian).
        """
        dh = self.dh
        return np.abs(dh.a2 * dh.a3 * np.sin(q[..., 2]) * np.sin(q[..., 4]) * self.shoulder_offset(q))

    def shoulder_offset(self, q: FloatArray) -> FloatArray:
        """``a2 c2 + a3 c23 + d5 s234`` [m]: zero at the shoulder singularity (wrist over the base axis)."""
        dh = self.dh
        q2, q23, q234 = q[..., 1], q[..., 1] + q[..., 2], q[..., 1] + q[..., 2] + q[..., 3]
        return dh.a2 * np.cos(q2) + dh.a3 * np.cos(q23) + dh.d5 * np.sin(q234)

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
    """Load a UR robot from example-robot-data through Pinocchio.

    Args:
        name: "ur3", "ur5" or "ur10".
        base: ``T_world_base``, the robot's base_link in the cell, shape (4, 4); identity by default.
        tcp: ``T_flange_tool``, the TCP in the flange (tool0) frame, shape (4, 4); identity by default.

    Returns:
        :class:`Robot` with its kinematic model, collision and visual geometry (SRDF pairs removed).
    """
    s = spec(name)
    root = share_dir()
    urdf, srdf = str(root / s.urdf), str(root / s.srdf)
    model = pin.buildModelFromUrdf(urdf)
    collision = pin.buildGeomFromUrdf(model, urdf, pin.COLLISION, package_dirs=[str(root)])
    visual = pin.buildGeomFromUrdf(model, urdf, pin.VISUAL, package_dirs=[str(root)])
    collision.addAllCollisionPairs()
    pin.removeCollisionPairs(model, collision, srdf)
    return Robot(s, model, collision, visual, np.eye(4) if base is None else base, np.eye(4) if tcp is None else tcp)
