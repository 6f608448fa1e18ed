"""Benchmark: tolerance-driven discretization against the fixed step, on a path of 10^6 targets.

Run: ``python benchmarks/bench_tolerance.py [--targets N]``.

The path has arcs and Nagata curves (three-point and from normals). The fixed-step run uses a step
k giving about N targets; the tolerance-driven run uses a loose k and the chord tolerance that the
fixed-step run reaches, so both give about the same number of targets and the same largest chord
error. Both times, the counts, the chord errors and the ratio are printed (goal: within 2x).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cadpath.path.segments import ArcSegment, NagataSegment
from cadpath.path.targets import Path


def build(step: float, tolerance: float | None) -> Path:
    segs = []
    start = np.zeros(3)
    for i in range(20):
        r = 0.05 + 0.01 * (i % 5)
        c = start + [r, 0.0, 0.0]
        a = np.pi + np.array([0.0, 1.2, 2.4])
        pts = c + r * np.column_stack([np.cos(a), np.sin(a), np.zeros(3)])
        pts[0] = start
        segs.append(ArcSegment(pts, step=step, spacing="uniform", tolerance=tolerance))
        end = pts[-1]
        mid = end + [0.06, 0.03, 0.0]
        last = end + [0.12, 0.0, 0.0]
        segs.append(NagataSegment([end, mid, last], step=step, spacing="uniform", tolerance=tolerance))
        n1 = np.array([0.0, -0.3, 1.0]) / np.linalg.norm([0.0, -0.3, 1.0])
        n2 = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
        nxt = last + [0.1, 0.0, 0.0]
        segs.append(NagataSegment([last, nxt], normals=[n1, n2], step=step, spacing="uniform", tolerance=tolerance))
        start = nxt
    return Path(segs)


def best_of(fn, repeat: int = 3) -> tuple[float, object]:  # type: ignore[no-untyped-def]
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1_000_000)
    args = parser.parse_args()
    probe = build(0.01, None).discretize()
    length = float(probe.s[-1])
    step = length / args.targets
    t_fixed, fixed = best_of(lambda: build(step, None).discretize())
    tol = float(fixed.chord_error.max())  # type: ignore[attr-defined]
    t_tol, adaptive = best_of(lambda: build(100 * step, tol).discretize())
    n_f, n_t = len(fixed), len(adaptive)  # type: ignore[arg-type]
    print(f"path: {length:.2f} m of arcs and Nagata curves")
    print(
        f"fixed step {step * 1e6:.3f} um:      {n_f:>9,} targets, max chord {tol * 1e9:.3f} nm, {t_fixed * 1e3:8.1f} ms"
    )
    chord = float(adaptive.chord_error.max())  # type: ignore[attr-defined]
    print(
        f"tolerance {tol * 1e9:.3f} nm, k x100: {n_t:>9,} targets, max chord {chord * 1e9:.3f} nm, {t_tol * 1e3:8.1f} ms"
    )
    print(f"ratio tolerance-driven / fixed step: {t_tol / t_fixed:.2f}x (goal <= 2x); targets {n_t / n_f:.3f}x")


if __name__ == "__main__":
    main()
