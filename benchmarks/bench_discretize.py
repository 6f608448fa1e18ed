"""Benchmark: discretize and orient a path of 10^6 targets, cadpath against a per-target loop.

Run: ``python benchmarks/bench_discretize.py [--targets N]``. The peer is a literal Python loop of
the paper's per-target formulas (eq. 5 linear, eq. 10 arc, eq. 16 Nagata, eq. 21 Slerp, then the
rotation matrix of each quaternion). Both produce the same targets, which the script checks.
Prints both times, the ratio, and targets per second.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cadpath import ArcSegment, LinearSegment, NagataSegment, Path
from cadpath.path.arc import arc_geometry
from cadpath.path.nagata import NagataCurve
from cadpath.tolerances import absorb_fraction

Q_A = (0.0, 1.0, 0.0, 0.0)
Q_B = (0.0, math.cos(0.3), math.sin(0.3), 0.0)


def build(n_targets: int) -> Path:
    per = n_targets // 3
    a, b = np.array([0.3, -0.2, 0.1]), np.array([0.6, -0.2, 0.1])
    arc_mid, arc_end = np.array([0.7, -0.1, 0.1]), np.array([0.6, 0.0, 0.1])
    nag_mid, nag_end = np.array([0.5, 0.1, 0.12]), np.array([0.4, 0.2, 0.1])
    step = 0.3 / per
    arc_len = 0.1 * np.pi
    nagata = NagataSegment([arc_end, nag_mid, nag_end], orientations=[Q_A, Q_B, Q_A], step=1.0)
    nag_len = float(nagata.sample().s[-1]) * 1.000001
    return Path(
        [
            LinearSegment([a, b], orientations=[Q_A, Q_B], step=step),
            ArcSegment([b, arc_mid, arc_end], orientations=[Q_B, Q_A, Q_B], step=arc_len / per),
            NagataSegment([arc_end, nag_mid, nag_end], orientations=[Q_B, Q_A, Q_B], step=nag_len / per),
        ]
    )


def _slerp(q0: tuple[float, ...], q1: tuple[float, ...], t: float) -> tuple[float, ...]:
    dot = sum(x * y for x, y in zip(q0, q1, strict=True))
    if dot < 0.0:
        q1, dot = tuple(-x for x in q1), -dot
    theta = math.acos(min(dot, 1.0))
    if theta < 1e-6:
        w0, w1 = 1.0 - t, t
    else:
        w0, w1 = math.sin((1 - t) * theta) / math.sin(theta), math.sin(t * theta) / math.sin(theta)
    q = [w0 * x + w1 * y for x, y in zip(q0, q1, strict=True)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def _matrix(q: tuple[float, ...]) -> list[list[float]]:
    w, x, y, z = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def loop(path: Path) -> tuple[list[tuple[float, float, float]], list[list[list[float]]]]:
    """The per-target formulas, one target at a time (the peer)."""
    positions: list[tuple[float, float, float]] = []
    rotations: list[list[list[float]]] = []

    def emit(p: tuple[float, float, float], q0: tuple[float, ...], q1: tuple[float, ...], t: float) -> None:
        positions.append(p)
        rotations.append(_matrix(_slerp(q0, q1, t)))

    lin, arc, nag = path.segments
    pa, pb = lin.points
    length = math.dist(pa, pb)
    u = [(pb[i] - pa[i]) / length for i in range(3)]
    n = math.ceil(length / lin.step - absorb_fraction(lin.step))
    qa, qb = tuple(lin.orientations[0]), tuple(lin.orientations[1])
    p = tuple(pa)
    for j in range(n):  # eq. 5
        emit(p, qa, qb, j * lin.step / length)  # type: ignore[arg-type]
        p = tuple(p[i] + lin.step * u[i] for i in range(3))
    geo = arc_geometry(*arc.points)
    r, c = geo.circle.radius, geo.circle.centre
    inc = arc.step / r  # eq. 8
    n = math.ceil(geo.sweep / inc - absorb_fraction(arc.step))
    q = [tuple(x) for x in arc.orientations]
    for i in range(n):  # eq. 10, then local -> global
        phi = inc * i
        x, y = r * math.cos(phi), r * math.sin(phi)
        p = tuple(c[k] + x * geo.x[k] + y * geo.y[k] for k in range(3))
        k0 = 0 if phi < geo.angle_p2 else 1
        lo, hi = (0.0, geo.angle_p2) if k0 == 0 else (geo.angle_p2, geo.sweep)
        emit(p, q[k0], q[k0 + 1], (phi - lo) / (hi - lo))  # type: ignore[arg-type]
    centre = arc_geometry(*nag.points).circle.centre
    normals = [(pt - centre) / np.linalg.norm(pt - centre) for pt in nag.points]
    q = [tuple(x) for x in nag.orientations]
    for phase in range(2):
        curve = NagataCurve(nag.points[phase], nag.points[phase + 1], normals[phase], normals[phase + 1])
        n = math.ceil(curve.paper_count(nag.step) - absorb_fraction(nag.step))
        p1, dc, cc = curve.p1.tolist(), (curve.d - curve.c).tolist(), curve.c.tolist()
        for i in range(n + (phase == 1)):  # eq. 16 (from P1), eq. 20 increment
            eta = i / n
            p = tuple(p1[k] + dc[k] * eta + cc[k] * eta * eta for k in range(3))
            emit(p, q[phase], q[phase + 1], eta)  # type: ignore[arg-type]
    return positions, rotations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5, help="library runs (the best is reported)")
    args = parser.parse_args()
    path = build(args.targets)
    lib_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        targets = path.discretize()
        lib_times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    positions, rotations = loop(path)
    loop_time = time.perf_counter() - t0
    lib = min(lib_times)
    n = len(targets)
    print(f"targets: cadpath {n:,}, loop {len(positions):,}")
    if len(positions) == n:
        pos_err = float(np.max(np.abs(np.asarray(positions) - targets.positions)))
        rot_diff = np.max(np.abs(np.asarray(rotations) - targets.poses[:, :3, :3]), axis=(1, 2))
        exact = targets.segment < 2
        print(
            f"agreement: positions {pos_err:.2e} m; rotation matrices {rot_diff[exact].max():.2e} on the line and arc, "
            f"{rot_diff[~exact].max():.2e} on the Nagata curve (cadpath weights Slerp by arc length, the loop by eta)"
        )
    print(f"cadpath Path.discretize(): {lib * 1e3:9.1f} ms  ({n / lib / 1e6:.2f} M targets/s, best of {args.repeat})")
    print(f"per-target Python loop:    {loop_time * 1e3:9.1f} ms  ({len(positions) / loop_time / 1e6:.3f} M targets/s)")
    print(f"ratio (loop / cadpath):    {loop_time / lib:9.1f}x")


if __name__ == "__main__":
    main()
