"""A path of segments and its discretized, oriented targets (eqs 4-22 together)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from cadpath import tolerances as tol
from cadpath.checks import FloatArray, _show
from cadpath.compiled import Compiled, prange
from cadpath.errors import GeometryError
from cadpath.path.orientation import poses_from, quaternions_from_matrices, slerp_pair, slerp_params
from cadpath.path.segments import Sample, Segment

#: Targets oriented at a time while a path is discretized (keeps the temporaries in cache).
_BLOCK = 65536

_A = TypeVar("_A", bound=np.ndarray)


def _readonly(arr: _A) -> _A:
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Targets:
    """Discretized, oriented robot targets of a path (a frozen result)."""

    poses: FloatArray
    """World poses of the tool ``T_world_tool``, shape (N, 4, 4) [m]."""
    s: FloatArray
    """Arc length from the path start, shape (N,) [m], non-decreasing."""
    segment: NDArray[np.int64]
    """Index of the segment each target belongs to, shape (N,); a junction belongs to the earlier one."""
    chord: FloatArray | None = None
    """Chord error of each move between neighbours, shape (N - 1,) [m]; see :attr:`chord_error`."""

    def __len__(self) -> int:
        return len(self.s)

    @property
    def positions(self) -> FloatArray:
        """Target positions, shape (N, 3) [m]."""
        return self.poses[:, :3, 3]

    @property
    def quaternions(self) -> FloatArray:
        """Tool orientations ``wxyz`` with w >= 0, shape (N, 4)."""
        return quaternions_from_matrices(self.poses[:, :3, :3])

    @property
    def chord_error(self) -> FloatArray:
        """The error the robot makes between targets, shape (N - 1,) [m]: the largest distance
        between the straight move from target i to i + 1 and the intended curve over that stretch
        (``r - sqrt(r^2 - s^2 / 4)`` on arcs, the exact maximum for Nagata quadratics, 0 on lines).

        Raises:
            GeometryError: targets not made by :meth:`Path.discretize` (no curve to compare with).
        """
        if self.chord is None:
            raise GeometryError("these targets carry no chord error: it is known for targets from Path.discretize")
        return self.chord

    @property
    def steps(self) -> FloatArray:
        """Straight-line distance between consecutive targets, shape (N - 1,) [m]."""
        return np.linalg.norm(np.diff(self.positions, axis=0), axis=1)


def as_targets(value: Any, name: str = "targets") -> Targets:
    """``value`` as :class:`Targets`: a Targets as it is, or plain tool poses ``T_world_tool``
    (N, 4, 4) [m] with their arc length taken along the straight moves between them."""
    if isinstance(value, Targets):
        return value
    from cadpath.path.frames import _as_poses, check_rigid

    poses, _ = _as_poses(value, name)
    check_rigid(poses, name)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    return Targets(_readonly(poses.copy()), _readonly(s), _readonly(np.zeros(len(poses), dtype=np.int64)))


def orient(quaternions: FloatArray, key_s: FloatArray, s: FloatArray) -> FloatArray:
    """Slerp between key orientations by arc-length fraction (eqs 21-22, see ``orientation``).

    Args:
        quaternions: key orientations ``wxyz``, shape (K, 4).
        key_s: arc length of each key point, shape (K,) [m], increasing.
        s: arc length of each target, shape (N,) [m], non-decreasing.

    Returns:
        Orientation of each target, ``wxyz``, shape (N, 4).
    """
    out = np.empty((len(s), 4))
    bounds = [0, *np.searchsorted(s, key_s[1:-1], side="right").tolist(), len(s)]
    for k in range(len(key_s) - 1):
        lo, hi = bounds[k], bounds[k + 1]
        if hi > lo:
            t = np.clip((s[lo:hi] - key_s[k]) / (key_s[k + 1] - key_s[k]), 0.0, 1.0)
            out[lo:hi] = slerp_pair(quaternions[k], quaternions[k + 1], t)
    return out


def oriented_poses(
    quaternions: FloatArray, key_s: FloatArray, s: FloatArray, positions: FloatArray, out: FloatArray, first: int = 0
) -> None:
    """Poses of one segment's targets ``first:`` written into ``out[first:]`` (``out`` (N, 4, 4),
    its rows before ``first`` untouched): Slerp between the key orientations (:func:`orient`),
    then each quaternion's matrix (:func:`~cadpath.path.orientation.poses_from`).

    From :data:`~cadpath.path.orientation.COMPILED_FROM` targets on, in one compiled pass per
    key interval that writes each pose as its quaternion is made (the same arithmetic, so the
    same numbers); below it, in blocks through small temporaries.
    """
    from cadpath.path import orientation

    n = len(s)
    if n - first >= orientation.COMPILED_FROM and out.flags.c_contiguous:
        bounds = np.array([0, *np.searchsorted(s, key_s[1:-1], side="right").tolist(), n], dtype=np.int64)
        params = [slerp_params(quaternions[k], quaternions[k + 1]) for k in range(len(key_s) - 1)]
        a = np.array([p[0] for p in params]).reshape(-1, 4)
        b = np.array([p[1] for p in params]).reshape(-1, 4)
        theta = np.array([p[2] for p in params], dtype=np.float64)
        inv = np.array([p[3] for p in params], dtype=np.float64)
        small = np.array([p[4] for p in params], dtype=np.bool_)
        _ORIENTED(
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(s, dtype=np.float64),
            np.ascontiguousarray(key_s, dtype=np.float64),
            bounds,
            a,
            b,
            theta,
            inv,
            small,
            first,
            out,
        )
        return
    for lo in range(first, n, _BLOCK):
        hi = min(n, lo + _BLOCK)
        poses_from(positions[lo:hi], orient(quaternions, key_s, s[lo:hi]), out=out[lo:hi])


def _oriented(
    positions: FloatArray,
    s: FloatArray,
    key_s: FloatArray,
    bounds: NDArray[np.int64],
    a: FloatArray,
    b: FloatArray,
    theta: FloatArray,
    inv: FloatArray,
    small: NDArray[np.bool_],
    first: int,
    out: FloatArray,
) -> None:
    """:func:`orient` then :func:`~cadpath.path.orientation.poses_from`, target by target: the
    Slerp of :func:`~cadpath.path.orientation.slerp_pair` with its per-pair values given."""
    for k in range(len(key_s) - 1):
        lo, hi = max(bounds[k], first), bounds[k + 1]
        span = key_s[k + 1] - key_s[k]
        for i in prange(lo, hi):
            t = (s[i] - key_s[k]) / span
            t = min(max(t, 0.0), 1.0)
            if small[k]:
                q0 = (1.0 - t) * a[k, 0] + t * b[k, 0]
                q1 = (1.0 - t) * a[k, 1] + t * b[k, 1]
                q2 = (1.0 - t) * a[k, 2] + t * b[k, 2]
                q3 = (1.0 - t) * a[k, 3] + t * b[k, 3]
                norm = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
                w, x, y, z = q0 / norm, q1 / norm, q2 / norm, q3 / norm
            else:
                w0 = np.sin((1.0 - t) * theta[k]) * inv[k]
                w1 = np.sin(t * theta[k]) * inv[k]
                w = w0 * a[k, 0] + w1 * b[k, 0]
                x = w0 * a[k, 1] + w1 * b[k, 1]
                y = w0 * a[k, 2] + w1 * b[k, 2]
                z = w0 * a[k, 3] + w1 * b[k, 3]
            xx, yy, zz = x * x, y * y, z * z
            xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
            out[i, 0, 0] = 1.0 - 2.0 * (yy + zz)
            out[i, 0, 1] = 2.0 * (xy - wz)
            out[i, 0, 2] = 2.0 * (xz + wy)
            out[i, 1, 0] = 2.0 * (xy + wz)
            out[i, 1, 1] = 1.0 - 2.0 * (xx + zz)
            out[i, 1, 2] = 2.0 * (yz - wx)
            out[i, 2, 0] = 2.0 * (xz - wy)
            out[i, 2, 1] = 2.0 * (yz + wx)
            out[i, 2, 2] = 1.0 - 2.0 * (xx + yy)
            out[i, 0, 3] = positions[i, 0]
            out[i, 1, 3] = positions[i, 1]
            out[i, 2, 3] = positions[i, 2]
            out[i, 3, 0] = 0.0
            out[i, 3, 1] = 0.0
            out[i, 3, 2] = 0.0
            out[i, 3, 3] = 1.0


_ORIENTED = Compiled(_oriented, parallel=True)


@dataclass(frozen=True, eq=False)
class Path:
    """A continuous sequence of segments: segment i ends where segment i + 1 starts."""

    segments: Sequence[Segment]
    name: str = "path"

    def __post_init__(self) -> None:
        segs = tuple(self.segments)
        if not segs:
            raise GeometryError(f"path {self.name!r} has no segments; add at least one")
        for i, seg in enumerate(segs):
            if not isinstance(seg, Segment):
                raise GeometryError(f"path {self.name!r}: item {i} is {type(seg).__name__}, not a segment")
        wide: Any = ()
        if len(segs) > 1:  # the junctions' gaps at once, then those near the limit one by one
            ends = np.array([seg.end for seg in segs[:-1]], dtype=np.float64)
            starts = np.array([seg.start for seg in segs[1:]], dtype=np.float64)
            wide = np.flatnonzero(np.linalg.norm(starts - ends, axis=1) > tol.CONTINUITY * (1.0 - 1e-9))
        for i in map(int, wide):
            gap = float(np.linalg.norm(segs[i + 1].start - segs[i].end))
            if gap > tol.CONTINUITY:
                raise GeometryError(
                    f"path {self.name!r}: segment {i} ends at {_show(segs[i].end)} but segment {i + 1} starts at "
                    f"{_show(segs[i + 1].start)} ({gap:.6g} m apart); consecutive segments must meet "
                    f"within {tol.CONTINUITY:g} m"
                )
        object.__setattr__(self, "segments", segs)

    def discretize(self, *, process: bool = True) -> Targets:
        """All targets of the path, oriented, with the junction targets not duplicated.

        With ``process`` the segments' process angles are applied (see :func:`with_process_angles`).
        """
        # sample every segment first (for the count), then fill the preallocated result segment by
        # segment, orienting in blocks: the only full-size arrays are the result's
        samples: list[Sample | None] = []
        total = 0
        for i, seg in enumerate(self.segments):
            sampled = seg.sample()
            total += len(sampled.s) - (0 if i == 0 else 1)
            _refuse_over_path(total, self.name, i)
            samples.append(sampled)
        del sampled
        poses, s_all, seg_ids, chords = _result(total)
        at = c_at = 0
        offset = 0.0
        for i, seg in enumerate(self.segments):
            held = samples[i]
            assert held is not None
            samples[i] = None  # its memory goes once it is written
            sample = held
            first = 0 if i == 0 else 1
            n = len(sample.s) - first
            oriented_poses(
                seg.orientations, sample.key_s, sample.s, sample.positions, poses[at - first : at + n], first
            )
            np.add(sample.s[first:], offset, out=s_all[at : at + n])
            seg_ids[at : at + n] = i
            chords[c_at : c_at + len(sample.chord_error)] = sample.chord_error
            c_at += len(sample.chord_error)
            offset += float(sample.s[-1])
            at += n
        targets = Targets(_readonly(poses), _readonly(s_all), _readonly(seg_ids), _readonly(chords))
        return with_process_angles(targets, self) if process else targets


def _refuse_over_path(total: int, name: str, segment: int) -> None:
    if total > tol.MAX_TARGETS_PER_PATH:
        raise GeometryError(
            f"path {name!r} would have more than {tol.MAX_TARGETS_PER_PATH:,} targets "
            f"(reached at segment {segment}); use larger steps or split the path"
        )


def _result(total: int) -> tuple[FloatArray, FloatArray, NDArray[np.int64], FloatArray]:
    """A path's arrays to fill: poses, arc lengths, segment indices, chord errors."""
    return np.empty((total, 4, 4)), np.empty(total), np.empty(total, dtype=np.int64), np.empty(max(total - 1, 0))


@dataclass(frozen=True, eq=False)
class Piece:
    """One segment's oriented targets before a path joins them (its first sample included): what
    a project keeps per segment, so that an edit of one segment of a long path orients only it."""

    poses: FloatArray
    """Shape (n, 4, 4)."""
    s: FloatArray
    """Arc length from the segment's start, shape (n,) [m]."""
    chord: FloatArray
    """Chord error of each move, shape (n - 1,) [m]."""


def piece_of(seg: Segment) -> Piece:
    """A segment's :class:`Piece`: sampled and oriented as :meth:`Path.discretize` does it."""
    sample = seg.sample()
    poses = np.empty((len(sample.s), 4, 4))
    oriented_poses(seg.orientations, sample.key_s, sample.s, sample.positions, poses)
    return Piece(_readonly(poses), _readonly(np.asarray(sample.s)), _readonly(np.asarray(sample.chord_error)))


def join_pieces(pieces: Sequence[Piece], name: str = "path") -> Targets:
    """The path's targets from its segments' pieces, the junction targets not duplicated: the
    same numbers as :meth:`Path.discretize` without process angles."""
    if not pieces:
        raise GeometryError(f"path {name!r} has no segments; add at least one")
    counts = np.fromiter((len(piece.s) for piece in pieces), dtype=np.int64, count=len(pieces))
    counts[1:] -= 1
    over = np.flatnonzero(np.cumsum(counts) > tol.MAX_TARGETS_PER_PATH)
    if over.size:
        _refuse_over_path(int(np.sum(counts[: over[0] + 1])), name, int(over[0]))
    # each piece's arc length offset by the sum of the earlier pieces' lengths, summed in order
    # (np.add.accumulate is sequential: the sums of a loop over the pieces, to the bit)
    ends = np.fromiter((piece.s[-1] for piece in pieces), dtype=np.float64, count=len(pieces))
    offsets = np.zeros(len(pieces))
    np.cumsum(ends[:-1], out=offsets[1:])
    rest = pieces[1:]
    poses = np.concatenate([pieces[0].poses, *(p.poses[1:] for p in rest)])
    s_all = np.concatenate([pieces[0].s, *(p.s[1:] for p in rest)])
    s_all += np.repeat(offsets, counts)
    seg_ids = np.repeat(np.arange(len(pieces), dtype=np.int64), counts)
    chords = np.concatenate([piece.chord for piece in pieces])
    return Targets(_readonly(poses), _readonly(s_all), _readonly(seg_ids), _readonly(chords))


def with_process_angles(targets: Targets, path: Path) -> Targets:
    """Targets with each segment's tool x, lead, tilt and spin applied (``cadpath.path.process``).

    A segment's targets include the junction with the previous segment, for the direction of travel;
    the junction's own orientation stays the earlier segment's.
    """
    from cadpath.path.process import apply_process

    segs = [(i, seg) for i, seg in enumerate(path.segments) if seg.has_process_angles]
    if not segs:
        return targets
    poses = targets.poses.copy()
    for i, seg in segs:
        idx = np.flatnonzero(targets.segment == i)
        around = np.concatenate([[idx[0] - 1], idx]) if idx[0] > 0 else idx
        rot = apply_process(
            targets.poses[around, :3, :3],
            targets.positions[around],
            tool_x=seg.tool_x,
            lead=seg.lead,
            tilt=seg.tilt,
            spin=seg.spin,
        )
        poses[idx, :3, :3] = rot[len(around) - len(idx) :]
    return Targets(_readonly(poses), targets.s, targets.segment, targets.chord)
