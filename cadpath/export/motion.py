"""The motions of a robot program, independent of the language it is written in.

A program is: an optional home joint position, a joint move to the approach point, a linear
approach along the tool axis onto the first target, the path (linear moves, and circular moves for
arc segments), a linear retract along the tool axis from the last target, and optionally home
again. Poses are ``T_frame_tool`` in the work frame; the writers put the frame in front.

Arc segments become circular moves of at most :data:`MAX_CIRCLE_PIECE` each, ending on the
discretized targets where one lies near the wanted split, else on the exact circle. A controller
interpolates the tool orientation of a circular move from its start to its end pose (the via
point's orientation is ignored by UR and KUKA, and only chooses the turning direction on ABB), so
inside a piece the orientation is a Slerp between the piece's ends, where the discretized targets
Slerp between the arc's key orientations by arc length (eqs 21-22): the two agree at the piece
ends, and inside the piece as long as the key orientation does not change there (an arc's middle
key point falls inside a piece only when that piece spans it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from cadpath.checks import FloatArray
from cadpath.path.orientation import poses_from, quaternions_from_matrices, slerp_pair
from cadpath.path.poses import approach_pose

#: The largest sweep of one circular move [rad] (controllers refuse or mis-plan long ones).
MAX_CIRCLE_PIECE = math.pi / 2

_PIECE_PLAN = math.radians(75.0)  # planned piece; a target within 20 % of the split is used as the end


@dataclass(frozen=True, eq=False)
class ArcSpan:
    """Targets ``start..end`` (inclusive) lie on one circle (an arc segment)."""

    start: int
    end: int
    centre: FloatArray
    """Circle centre in the work frame, shape (3,) [m]."""
    normal: FloatArray
    """Unit normal of the circle's plane, direction of travel counter-clockwise about it, shape (3,)."""


@dataclass(frozen=True, eq=False)
class Move:
    """One motion instruction."""

    kind: str
    """"joint", "linear" or "circular"."""
    pose: FloatArray
    """``T_frame_tool`` at the end of the move, shape (4, 4) [m]."""
    label: str
    """"approach", "target 12", "retract", ... (a comment in the file)."""
    via: FloatArray | None = None
    """``T_frame_tool`` of the circular move's via point (on the circle), shape (4, 4) [m]."""
    exact: bool = True
    """The move must end exactly at its pose (no blend): approach, first and last target, retract."""
    tag: str = ""
    """A short name of the end point: the target index, "app", "ret", or "c<k>" for a circle point."""
    speed: float | None = None
    """TCP speed of this move [m/s]; None: the program's speed."""


def named_points(moves: list[Move], via_suffix: str) -> tuple[list[str], FloatArray]:
    """The moves' points in program order, each via point before its move's end: their tags
    (a via point's with ``via_suffix``) and poses (P, 4, 4), for declaring them in one batch."""
    tags: list[str] = []
    poses: list[FloatArray] = []
    for m in moves:
        if m.via is not None:
            tags.append(f"{m.tag}{via_suffix}")
            poses.append(m.via)
        tags.append(m.tag)
        poses.append(m.pose)
    return tags, np.array(poses).reshape(-1, 4, 4)


def _angles(span: ArcSpan, points: FloatArray) -> FloatArray:
    u = points[0] - span.centre
    v = points - span.centre
    sin = np.cross(u, v) @ span.normal
    cos = v @ u
    angles = np.mod(np.arctan2(sin, cos), 2 * np.pi)  # counter-clockwise about the normal, sweep < 360
    angles[0] = 0.0
    return angles


def _on_circle(span: ArcSpan, start: FloatArray, angle: float) -> FloatArray:
    """The point at ``angle`` [rad] from ``start`` about the circle's normal (Rodrigues)."""
    v = start - span.centre
    n = span.normal
    return span.centre + v * math.cos(angle) + np.cross(n, v) * math.sin(angle) + n * (n @ v) * (1 - math.cos(angle))


def _blend_pose(span: ArcSpan, poses: FloatArray, angles: FloatArray, angle: float) -> FloatArray:
    """A pose on the circle at ``angle``, oriented by Slerp between the neighbouring targets."""
    j = int(np.clip(np.searchsorted(angles, angle), 1, len(angles) - 1))
    t = (angle - angles[j - 1]) / (angles[j] - angles[j - 1])
    quats = quaternions_from_matrices(poses[[j - 1, j], :3, :3])
    q = slerp_pair(quats[0], quats[1], np.array([t]))
    return poses_from(_on_circle(span, poses[0, :3, 3], angle)[None], q)[0]


def circle_pieces(span: ArcSpan, poses: FloatArray) -> list[tuple[FloatArray, FloatArray, int | None]]:
    """The circular moves ``[(via, to, index of the target at 'to' or None)]`` of one arc's targets
    ``poses`` (M, 4, 4), each at most 90 deg."""
    angles = _angles(span, poses[:, :3, 3])
    sweep = float(angles[-1])
    m = max(1, math.ceil(sweep / _PIECE_PLAN - 1e-9))
    piece = sweep / m
    ends: list[tuple[float, FloatArray, int | None]] = [(0.0, poses[0], 0)]
    for k in range(1, m + 1):
        want = k * piece
        j = int(np.argmin(np.abs(angles - want)))
        if k == m:
            ends.append((sweep, poses[-1], len(poses) - 1))
        elif abs(angles[j] - want) <= 0.2 * piece:
            ends.append((float(angles[j]), poses[j], j))
        else:
            ends.append((want, _blend_pose(span, poses, angles, want), None))
    out = []
    for (a0, p0, _), (a1, p1, j1) in itertools.pairwise(ends):
        mid = 0.5 * (a0 + a1)
        ends_q = quaternions_from_matrices(np.stack([p0[:3, :3], p1[:3, :3]]))
        via_q = slerp_pair(ends_q[0], ends_q[1], np.array([0.5]))
        via = poses_from(_on_circle(span, poses[0, :3, 3], mid)[None], via_q)[0]
        out.append((via, p1, j1))
    return out


def path_moves(poses: FloatArray, arcs: tuple[ArcSpan, ...] = ()) -> list[Move]:
    """The moves from the first target to the last: linear, and circular over ``arcs``."""
    moves: list[Move] = []
    starts = {a.start: a for a in arcs}
    i, n = 1, len(poses)
    while i < n:
        span = starts.get(i - 1)
        if span is not None and span.end > span.start:
            for k, (via, to, j) in enumerate(circle_pieces(span, poses[span.start : span.end + 1])):
                at = f"target {span.start + j}" if j is not None else "a point on the circle"
                tag = str(span.start + j) if j is not None else f"c{span.start}_{k}"
                moves.append(Move("circular", to, f"arc to {at}", via=via, exact=False, tag=tag))
            i = span.end + 1
            continue
        moves.append(Move("linear", poses[i], f"target {i}", exact=False, tag=str(i)))
        i += 1
    if moves:
        last = moves[-1]
        moves[-1] = Move(last.kind, last.pose, last.label, last.via, exact=True, tag=last.tag)
    return moves


def program_moves(poses: FloatArray, approach: float, arcs: tuple[ArcSpan, ...] = ()) -> list[Move]:
    """Joint move to the approach point, linear approach, the path, linear retract.

    With ``approach`` 0 the joint move goes to the first target and there is no retract.
    """
    if approach <= 0:
        return [Move("joint", poses[0], "target 0", tag="0"), *path_moves(poses, arcs)]
    return [
        Move("joint", approach_pose(poses[0], approach), "approach point", tag="app"),
        Move("linear", poses[0], "target 0 (approach along the tool axis)", tag="0"),
        *path_moves(poses, arcs),
        Move("linear", approach_pose(poses[-1], approach), "retract along the tool axis", tag="ret"),
    ]


def blend_radii(points: FloatArray, exact: list[bool], wanted: float, quantum: float) -> FloatArray:
    """Blend radius at the end of every move, rounded down to ``quantum`` [same unit as points].

    ``points`` (M, 3) are the moves' end positions as printed in the file. Each radius is at most
    half the distance to each neighbouring end, less a thousandth of the quantum, then rounded down,
    so ``r_i + r_{i+1} <= |p_{i+1} - p_i|`` holds for the printed numbers; exact ends get 0.
    """
    n = len(points)
    r = np.full(n, float(wanted))
    if n >= 2:
        half = np.linalg.norm(np.diff(points, axis=0), axis=1) / 2 - 1e-3 * quantum
        r[:-1] = np.minimum(r[:-1], half)
        r[1:] = np.minimum(r[1:], half)
    r = np.floor(np.maximum(r, 0.0) / quantum + 1e-9) * quantum
    r[np.asarray(exact, dtype=bool)] = 0.0
    if n:
        r[-1] = 0.0
    return r
