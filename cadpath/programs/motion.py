"""What the controller runs for a motion list: the TCP's trajectory with its blends, sampled
densely, and its deviation from the CAD curve.

The model, per move:

- linear moves run straight from the previous end; circular moves on the circle through the
  previous end, the via point and the end;
- a blend at a move's end (URScript ``r``, a RAPID zone's ``pzone_tcp``, KRL ``C_DIS``) leaves the
  move at distance r before its end and joins the next move at distance r after its start, on the
  quadratic Bezier curve through those two points with the corner as its control point (a
  parabolic blend: constant acceleration across the corner). UR's blends are parabolic in this
  sense; ABB's and KUKA's corner paths are higher-order polynomials within the same distance, so
  there it is an approximation (the corner cut's size is right within a few per cent, its shape
  is not the controller's to the micrometre);
- Fanuc's CNT n is no distance: the model rounds the corner as a blend of n % of half the shorter
  neighbouring move (an approximation; the real cut also grows with speed);
- joint moves are not Cartesian: they are left out of the trajectory (their TCP path needs the
  arm's joint interpolation, :func:`joint_move_path`).

A blend never starts before the previous blend ended: r is at most half of each neighbouring
move (as cadpath's exporters write it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cadpath.checks import FloatArray
from cadpath.programs.moves import Program


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The TCP positions the controller runs through, in the controller's base frame."""

    points: FloatArray
    """Shape (M, 3) [m]."""
    move: FloatArray
    """The index (in the program's moves) of the move each point belongs to, shape (M,)."""
    blended: FloatArray
    """Whether the point lies on a blend (a corner cut), shape (M,)."""

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


def _circle(a: FloatArray, via: FloatArray, b: FloatArray, step: float) -> FloatArray:
    """Points on the circle through a, via, b from a to b (via between), at most ``step`` apart."""
    u, v = via - a, b - a
    n = np.cross(u, v)
    nn = float(np.dot(n, n))
    if nn < 1e-24:  # on a line
        return np.linspace(a, b, max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1))
    centre = a + (np.dot(u, u) * np.cross(v, n) + np.dot(v, v) * np.cross(n, u)) / (2.0 * nn)
    radius = float(np.linalg.norm(a - centre))
    e1 = (a - centre) / radius
    e2 = np.cross(n / np.sqrt(nn), e1)

    def angle(p: FloatArray) -> float:
        d = p - centre
        return float(np.arctan2(np.dot(d, e2), np.dot(d, e1))) % (2 * np.pi)

    sweep = angle(b) or 2 * np.pi
    k = max(2, int(np.ceil(sweep * radius / step)) + 1)
    t = np.linspace(0.0, sweep, k)
    return centre + radius * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)


def _bezier(p0: FloatArray, corner: FloatArray, p1: FloatArray, step: float) -> FloatArray:
    span = float(np.linalg.norm(corner - p0) + np.linalg.norm(p1 - corner))
    intervals = max(2, int(np.ceil(span / step)))
    intervals += intervals % 2  # an even count: the middle, where a symmetric blend cuts deepest, is sampled
    t = np.linspace(0.0, 1.0, intervals + 1)[:, None]
    return (1 - t) ** 2 * p0 + 2 * t * (1 - t) * corner + t**2 * p1


def _walk_back(piece: FloatArray, distance: float) -> tuple[FloatArray, int]:
    """The point ``distance`` before the piece's end along it, and how many points stay before it."""
    seg = np.linalg.norm(np.diff(piece, axis=0), axis=1)
    left = distance
    for i in range(len(seg) - 1, -1, -1):
        if seg[i] >= left:
            f = (seg[i] - left) / seg[i] if seg[i] > 0 else 0.0
            return piece[i] + f * (piece[i + 1] - piece[i]), i + 1
        left -= seg[i]
    return piece[0], 1


def trajectory(program: Program, step: float = 0.0002) -> Trajectory:
    """The blended TCP trajectory of a program's Cartesian moves, points at most ``step`` apart."""
    cart = [i for i, m in enumerate(program.moves) if m.pose is not None and m.kind != "joint"]
    if not cart:
        return Trajectory(np.zeros((0, 3)), np.zeros(0, dtype=int), np.zeros(0, dtype=bool))
    starts = {}
    prev = None
    for i, m in enumerate(program.moves):
        if m.pose is not None:
            if m.kind != "joint" and prev is not None:
                starts[i] = prev
            prev = np.asarray(m.pose)[:3, 3]
    pieces: list[FloatArray] = []
    owners: list[int] = []
    for i in cart:
        if i not in starts:
            continue
        a, b = starts[i], np.asarray(program.moves[i].pose)[:3, 3]
        m = program.moves[i]
        if m.kind == "circular" and m.via is not None:
            pts = _circle(a, np.asarray(m.via)[:3, 3], b, step)
        else:
            pts = np.linspace(a, b, max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1))
        pieces.append(pts)
        owners.append(i)
    out_pts: list[FloatArray] = []
    out_move: list[FloatArray] = []
    out_blend: list[FloatArray] = []
    enter: FloatArray | None = None  # where the previous blend joined this piece
    enter_d = 0.0
    for k, i in enumerate(owners):
        piece = pieces[k]
        if enter is not None:  # skip the part the previous blend cut
            seg = np.linalg.norm(np.diff(piece, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            keep = cum > enter_d
            piece = np.vstack([enter[None], piece[keep]])
        d = blend_distance(program, k, owners, pieces)
        if d > 0 and k + 1 < len(pieces):
            leave, stay = _walk_back(piece, d)
            nxt = pieces[k + 1]
            seg = np.linalg.norm(np.diff(nxt, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            j = int(np.searchsorted(cum, d))
            j = min(max(j, 1), len(nxt) - 1)
            f = (d - cum[j - 1]) / seg[j - 1] if seg[j - 1] > 0 else 0.0
            join = nxt[j - 1] + f * (nxt[j] - nxt[j - 1])
            body = np.vstack([piece[:stay], leave[None]])
            curve = _bezier(leave, piece[-1], join, step)[1:]
            out_pts += [body, curve]
            out_move += [np.full(len(body), i), np.full(len(curve), i)]
            out_blend += [np.zeros(len(body), dtype=bool), np.ones(len(curve), dtype=bool)]
            enter, enter_d = join, d
        else:
            out_pts.append(piece)
            out_move.append(np.full(len(piece), i))
            out_blend.append(np.zeros(len(piece), dtype=bool))
            enter, enter_d = None, 0.0
    pts = np.vstack(out_pts)
    return Trajectory(pts, np.concatenate(out_move), np.concatenate(out_blend))


def blend_distance(program: Program, k: int, owners: list[int], pieces: list[FloatArray]) -> float:
    """The distance [m] before the corner at which the blend at the end of Cartesian move ``k``
    (program move ``owners[k]``) starts: its radius, at most half of each neighbouring move."""
    i = owners[k]
    move = program.moves[i]
    if move.blend <= 0 or k + 1 >= len(pieces) or owners[k + 1] != i + 1:
        return 0.0
    before = float(np.sum(np.linalg.norm(np.diff(pieces[k], axis=0), axis=1)))
    after = float(np.sum(np.linalg.norm(np.diff(pieces[k + 1], axis=0), axis=1)))
    if program.language == "fanuc":
        return float(move.blend) * 0.5 * min(before, after)
    return float(min(move.blend, 0.5 * before, 0.5 * after))


def deviation(traj: Trajectory, curve: FloatArray) -> FloatArray:
    """Each trajectory point's distance [m] from the CAD curve ``curve`` (K, 3), a dense polyline."""
    from cadpath.path.polyline import distance_to_polyline

    return np.asarray(distance_to_polyline(traj.points, np.asarray(curve, dtype=np.float64)))


def per_move(traj: Trajectory, dist: FloatArray, n_moves: int) -> FloatArray:
    """The largest deviation [m] on each move (0 where a move has no Cartesian path), shape (n_moves,)."""
    out = np.zeros(n_moves)
    np.maximum.at(out, traj.move.astype(int), dist)
    return out


__all__ = ["Trajectory", "blend_distance", "deviation", "per_move", "trajectory"]
