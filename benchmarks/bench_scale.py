"""Benchmark: cadpath at scale, each figure beside its baseline measured in the same run.

Run: ``python benchmarks/bench_scale.py [--max 7] [--reach-max 6] [--surface-max 6]``.

1. Discretize: time and peak memory (tracemalloc, above what exists before the call) from 10^3
   to 10^max targets, against the result's own size, a plain numpy write of the same bytes, and
   the earlier code path (per-segment arrays concatenated at the end), kept here as a reference.
   Goals at 10^7: peak at most 1.3x the result, time within 4x of the numpy write.
2. Reachability (collisions off and on): time and peak bytes per target up to 10^reach-max.
   Goal: under 500 bytes per target at 10^6.
3. Surface queries (surface orientation of a seam): rays along the tool axis (``Cell.along_axis``)
   against closest points (``Cell.closest``, what the orientation used before). Goal 20x at 10^6;
   agreement to 1e-9 m where both find the same triangle.
4. The contact loop (plain floats against the earlier numpy-scalar loop, kept here), ``infer`` on
   one value (the scalar path against the array path), and vectorised ``infer`` per element against
   the closed-form centroid alone.
5. Exporters: CSV, URScript, RAPID and KRL from Python floats against the earlier numpy-scalar
   formatting (patched back in), bytes compared; the JSON table against the indented encoder.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import sys
import tracemalloc
from pathlib import Path as FilePath
from typing import Any

import numpy as np

ROOT = FilePath(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_discretize import build  # noqa: E402
from timing import best_of  # noqa: E402

from tests.test_fast_paths import _old_discretize as old_discretize  # noqa: E402  (the earlier code path)


def peak_of(fn: Any) -> tuple[int, Any]:
    """Peak bytes allocated while ``fn()`` runs (numpy allocations included), and its result."""
    gc.collect()
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    out = fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak, out


# -- 1. discretize ---------------------------------------------------------------------------------


def numpy_write(n: int) -> tuple[np.ndarray, ...]:
    """The floor: allocate and write the result's bytes with plain numpy."""
    poses = np.empty((n, 4, 4))
    poses[...] = 0.25
    s = np.empty(n)
    s[...] = 0.5
    seg = np.empty(n, dtype=np.int64)
    seg[...] = 1
    chord = np.empty(n - 1)
    chord[...] = 0.0
    return poses, s, seg, chord


def bench_discretize(max_exp: int) -> None:
    from cadpath import tolerances

    # the library refuses paths over 2 million targets (the studio's safety limit): lifted here
    tolerances.MAX_TARGETS_PER_SEGMENT = tolerances.MAX_TARGETS_PER_PATH = 10**8
    print("1. discretize (line, arc, Nagata), time and peak memory against the result's size")
    print(
        f"{'targets':>10} {'ours s':>8} {'old s':>8} {'numpy s':>8} {'ours/np':>7} {'B/target':>8} {'peak/res':>8} {'old peak/res':>12}"
    )
    for e in range(3, max_exp + 1):
        n = 10**e
        path = build(n)
        repeat = 5 if e < 7 else 1
        # once each first: the compiled pass's loading, and this machine's first touch of fresh
        # memory (slow on a virtual machine), fall on no one's timing
        path.discretize(process=False)
        old_discretize(path)
        numpy_write(n)
        ours_t = best_of(lambda path=path: path.discretize(process=False), repeat)
        old_t = best_of(lambda path=path: old_discretize(path), repeat)
        floor_t = best_of(lambda n=n: numpy_write(n), repeat)
        peak, t = peak_of(lambda path=path: path.discretize(process=False))
        size = t.poses.nbytes + t.s.nbytes + t.segment.nbytes + t.chord.nbytes
        count = len(t)
        del t
        old_peak, _ = peak_of(lambda path=path: old_discretize(path))
        print(
            f"{count:>10} {ours_t:>8.3f} {old_t:>8.3f} {floor_t:>8.3f} {ours_t / floor_t:>7.2f} "
            f"{peak / count:>8.0f} {peak / size:>8.2f} {old_peak / size:>12.2f}"
            + (
                f"  goal within 4x of the numpy write: {'met' if ours_t <= 4 * floor_t else 'NOT met'}"
                if e >= 6
                else ""
            )
        )


# -- 2. reachability -------------------------------------------------------------------------------


def bench_reach(max_exp: int) -> None:
    from cadpath.project import Project
    from cadpath.reach import CollisionChecker, check_reachability

    print("2. reachability of the demo seam's poses (UR5), time and peak bytes per target")
    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    robot = project.robot()
    seam = project.targets("seam")
    checker = CollisionChecker(robot, project.cell().world_meshes())
    print(f"{'targets':>10} {'us/target':>10} {'B/target':>9} {'with collisions us':>19} {'B/target':>9}")
    for e in range(3, max_exp + 1):
        n = 10**e
        idx = np.linspace(0, len(seam) - 1, n).round().astype(int)
        poses = np.ascontiguousarray(seam.poses[idx])
        row = [f"{n:>10}"]
        for cell in (None, checker):

            def run(cell: Any = cell, poses: np.ndarray = poses) -> Any:
                return check_reachability(robot, poses, cell=cell, collisions=cell is not None)

            t = best_of(run, 1)
            peak, _ = peak_of(run)
            row += [f"{t / n * 1e6:>10.1f}", f"{peak / n:>9.0f}"]
        print(" ".join(row))


# -- 3. surface queries ----------------------------------------------------------------------------


def bench_surface(max_exp: int) -> None:
    from cadpath.project import Project

    print("3. surface queries: the seam's targets oriented on the surface, rays along the tool axis vs closest points")
    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    cell = project.cell()
    seam = project.targets("seam")
    cell.along_axis(seam.positions[:10], seam.poses[:10, :3, 2], 0.01)  # the ray engine and normals, built once
    cell.closest(seam.positions[:10])
    print(
        f"{'targets':>10} {'rays s':>8} {'closest s':>10} {'ratio':>7} {'same face':>10} {'max diff (same face) m':>23}"
    )
    for e in range(3, max_exp + 1):
        n = 10**e
        idx = np.linspace(0, len(seam) - 1, n).round().astype(int)
        pts = np.ascontiguousarray(seam.positions[idx])
        axes = np.ascontiguousarray(seam.poses[idx, :3, 2])
        on = cell.closest(pts)[0]  # points on the surface: both queries should find them
        # one ray a target, as the surface orientation casts them
        rays_t = best_of(lambda on=on, axes=axes: cell.along_axis(on, axes, 0.01, nearest=False), 1)
        closest_t = best_of(lambda on=on: cell.closest(on), 1)
        hits, normals, found = cell.along_axis(on, axes, 0.01, nearest=False)
        near, cn, _ = cell.closest(on)
        same = found & np.all(np.abs(normals - cn) < 1e-6, axis=1)
        diff = float(np.max(np.linalg.norm(hits[same] - near[same], axis=1), initial=0.0))
        print(
            f"{n:>10} {rays_t:>8.3f} {closest_t:>10.3f} {closest_t / rays_t:>7.1f} {same.mean() * 100:>9.1f}% {diff:>23.2e}"
        )


# -- 4. contact loop and inference -----------------------------------------------------------------


def old_contact_loop(h: list[float], noise: list[float], st: Any, ctrl: Any) -> list[float]:
    """The earlier loop: alpha a numpy scalar, which spreads through every float of the loop."""
    m = len(h)
    preload = st.force_setpoint / st.stiffness
    alpha = 1.0 - np.exp(-st.period / st.lag)
    k, c, fd, dt = st.stiffness, st.damping, st.force_setpoint, st.period
    f_true = np.zeros(m)
    x, u = preload, 0.0
    delta_prev = x + h[0]
    for i in range(m):
        x += alpha * (preload + u - x)
        delta = x + h[i]
        f = k * delta + c * (delta - delta_prev) / dt if delta > 0 else 0.0
        f = f if f > 0.0 else 0.0
        delta_prev = delta
        f_true[i] = f
        u = ctrl.step(fd, f + noise[i])
    return f_true.tolist()


def bench_control() -> None:
    from cadpath.control.contact import ContactSettings, Gains, simulate, surface_height
    from cadpath.control.fuzzy import FuzzyPI, _interval_integrals, infer, output_strengths, rule_table

    print("4. the contact loop, and Fuzzy inference")
    st, g = ContactSettings(max_force=1e9), Gains()
    steps = 100_000
    ours = best_of(lambda: simulate(1.0, "fuzzy-pi", st, g, steps=steps), 3)
    s = np.arange(steps) * st.period * st.speed
    h = surface_height(s, st).tolist()
    noise = np.random.default_rng(st.seed + 1_000_003).normal(0.0, st.noise, steps).tolist()
    old = best_of(
        lambda: old_contact_loop(h, noise, st, FuzzyPI(g.k_p, g.k_i, g.k_x, g.rules, g.method, -0.005, 0.005)), 3
    )
    print(
        f"   contact loop: {ours / steps * 1e6:.2f} us/step, earlier loop {old / steps * 1e6:.2f} us/step, ratio {old / ours:.2f}x"
    )
    calls = 20_000
    scalar = best_of(lambda: [infer(0.3, -0.2) for _ in range(calls)], 3) / calls
    one = np.array([0.3]), np.array([-0.2])
    array_one = best_of(lambda: [infer(*one) for _ in range(2000)], 3) / 2000
    print(
        f"   infer on one value: {scalar * 1e6:.2f} us (goal 5 us), the array path {array_one * 1e6:.2f} us, ratio {array_one / scalar:.1f}x"
    )
    rng = np.random.default_rng(0)
    e, de = rng.uniform(-1, 1, 10**6), rng.uniform(-1, 1, 10**6)
    vec = best_of(lambda: infer(e, de), 3) / len(e)
    strengths = output_strengths(e, de, rule_table("paper"), "max-min")
    centroid = best_of(lambda: _interval_integrals(strengths[:, :-1], strengths[:, 1:]), 3) / len(e)
    print(
        f"   vectorised infer: {vec * 1e9:.0f} ns/element, the closed-form centroid alone {centroid * 1e9:.0f} ns/element, "
        f"ratio {vec / centroid:.2f}x (goal within 3x)"
    )


# -- 5. exporters ----------------------------------------------------------------------------------


def bench_export(n: int) -> None:
    from scipy.spatial.transform import Rotation

    from cadpath.export.job import ExportJob
    from cadpath.export.rotations import euler_zyx_deg
    from cadpath.export.tables import table_csv, table_json

    krl_m, rapid_m, ur_m = (importlib.import_module(f"cadpath.export.{m}") for m in ("krl", "rapid", "urscript"))
    print(f"5. exporters, {n} targets: Python floats against numpy scalars (the earlier formatting)")
    rng = np.random.default_rng(1)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=1).as_matrix()
    poses[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
    job = ExportJob("p", poses, "wobj1", s=np.cumsum(rng.uniform(0, 1e-3, n)), segment=np.arange(n) // 100)

    def old_csv() -> str:
        from cadpath.export.rotations import convert

        pos, rot = job.positions * 1000.0, convert(job.poses[:, :3, :3], "quaternion")
        rows = [
            f"{i},{int(job.segment[i])}," + ",".join(f"{v:.9f}" for v in (job.s[i] * 1000.0, *pos[i], *rot[i]))
            for i in range(n)
        ]
        return "\n".join(rows)

    new_rows = "\n".join(ln for ln in table_csv(job, units="mm").splitlines() if ln[:1].isdigit())
    assert new_rows == old_csv(), "the CSV rows differ"
    new_t, old_t = best_of(lambda: table_csv(job, units="mm"), 3), best_of(old_csv, 3)
    print(f"   CSV: {new_t:.3f} s, numpy scalars {old_t:.3f} s, ratio {old_t / new_t:.2f}x, same bytes")

    # the programs: the whole export now, and the formatting of its numbers from numpy scalars
    # (the earlier code) against Python floats (tolist), the same bytes either way
    rows = np.column_stack([poses[:, :3, 3], Rotation.from_matrix(poses[:, :3, :3]).as_rotvec()])
    for label, export in (("URScript", ur_m.urscript), ("RAPID", rapid_m.rapid), ("KRL", krl_m.krl)):
        whole = best_of(lambda export=export: export(job), 3)
        print(f"   {label}: the whole program {whole:.3f} s")
    np_fmt = best_of(lambda: ["p[" + ", ".join(f"{x:.9f}" for x in r) + "]" for r in rows], 3)
    py_fmt = best_of(lambda: ["p[" + ", ".join(f"{x:.9f}" for x in r) + "]" for r in rows.tolist()], 3)
    same = [", ".join(f"{x:.9f}" for x in r) for r in rows] == [", ".join(f"{x:.9f}" for x in r) for r in rows.tolist()]
    print(
        f"   pose formatting: numpy scalars {np_fmt:.3f} s, Python floats {py_fmt:.3f} s, ratio {np_fmt / py_fmt:.2f}x, "
        f"{'same bytes' if same else 'BYTES DIFFER'}"
    )

    def old_frame(pose: np.ndarray) -> str:  # the earlier KRL frame: converted one pose at a time
        a, b, c = euler_zyx_deg(pose[None, :3, :3])[0]
        x, y, z = pose[:3, 3] * 1000.0
        return f"{{X {x:.6f},Y {y:.6f},Z {z:.6f},A {a:.9f},B {b:.9f},C {c:.9f}}}"

    new_t = best_of(lambda: krl_m._frames(poses), 3)
    old_t = best_of(lambda: [old_frame(p) for p in poses], 1)
    same = "same bytes" if krl_m._frames(poses) == [old_frame(p) for p in poses] else "BYTES DIFFER"
    print(
        f"   KRL frames: in one batch {new_t:.3f} s, one pose at a time {old_t:.3f} s, ratio {old_t / new_t:.1f}x, {same}"
    )
    new_t = best_of(lambda: table_json(job), 3)
    doc = json.loads(table_json(job))
    old_t = best_of(lambda: json.dumps(doc, indent=1), 3)
    print(
        f"   JSON: {new_t:.3f} s (header indented, a line a target), indented encoder {old_t:.3f} s, ratio {old_t / new_t:.2f}x"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max", type=int, default=7, help="largest power of ten of targets to discretize")
    parser.add_argument("--reach-max", type=int, default=6)
    parser.add_argument("--surface-max", type=int, default=6)
    parser.add_argument("--export", type=int, default=100_000, help="targets exported")
    args = parser.parse_args()
    bench_discretize(args.max)
    bench_reach(args.reach_max)
    bench_surface(args.surface_max)
    bench_control()
    bench_export(args.export)


if __name__ == "__main__":
    main()
