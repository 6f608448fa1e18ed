"""One study item, run: its project with its variant applied, then the study's steps, each the
library call the single command makes (``cadpath reach``, ``optimize``, ``time``, ``export``).
:func:`run_item` is a plain function of plain data, so it runs the same in this process and as a
Dask task; its result is plain data (JSON) too, and never an exception: a broken item reports
what broke.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections import Counter
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from cadpath.checks import FloatArray

#: Bumped when an item's results would change for the same inputs (old cache entries then miss).
RESULTS_VERSION = 2


def item_key(item: dict[str, Any], settings: dict[str, Any]) -> str:
    """The content key of an item: its project file's text, the meshes it loads (their bytes), its
    variant and the study's settings. A rerun finds a finished item by it; any change misses."""
    project = Path(item["project"])
    digest = hashlib.sha256()
    digest.update(json.dumps([RESULTS_VERSION, item["variant"], settings], sort_keys=True, default=str).encode())
    digest.update(project.read_bytes())
    for mesh in _meshes(str(project.resolve()), project.stat().st_mtime_ns):
        digest.update(_file_digest(str(mesh), mesh.stat().st_mtime_ns if mesh.exists() else 0))
    return digest.hexdigest()[:24]


@lru_cache(maxsize=64)
def _meshes(project_file: str, mtime_ns: int) -> tuple[Path, ...]:
    """The mesh files a project loads (read once per file version: a study's variants share it)."""
    from cadpath.project.document import read_project

    here = Path(project_file).parent
    return tuple((here / part.mesh).resolve() for part in read_project(project_file).cell)


@lru_cache(maxsize=256)
def _file_digest(path: str, mtime_ns: int) -> bytes:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).digest() if p.exists() else b"missing " + path.encode()


@lru_cache(maxsize=8)
def _varied(project_file: str, row_json: str) -> Any:
    """The varied project (kept per worker process: a chunk of a search reuses it)."""
    from cadpath.batch.variants import apply_variant
    from cadpath.project import Project

    row = json.loads(row_json)
    project = Project.open(project_file)
    return apply_variant(project, row) if row else project


def _paths(project: Any, only: str | None) -> list[str]:
    names = [p.name for p in project.doc.paths if p.segments]
    if only is not None:
        if only not in names:
            raise ValueError(f"the project has no path {only!r} with segments; paths: {', '.join(names) or 'none'}")
        return [only]
    return names


def placement_chunk(project_file: str, row_json: str, only: str | None, z: float, where: list) -> list:
    """Scores of a chunk of base placements (one task of a distributed base search)."""
    from cadpath.optimize.placement import placement_scores

    project = _varied(project_file, row_json)
    paths = [project.targets(n) for n in _paths(project, only)]
    return placement_scores(project.robot(), paths, z, [tuple(w) for w in where])


def thumbnail(project: Any, names: list[str], ok: dict[str, Any]) -> str:
    """A small top view of the paths (SVG): reachable targets green, failing ones black."""
    pts = [project.targets(n).positions[:, :2] for n in names]
    if not pts:
        return ""
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
    w, h, pad = 120, 90, 6

    def xy(p: FloatArray) -> tuple[float, float]:
        return pad + (p[0] - lo[0]) / span * (w - 2 * pad), h - pad - (p[1] - lo[1]) / span * (h - 2 * pad)

    dots = []
    for n, p in zip(names, pts, strict=True):
        good = ok.get(n)
        for k in range(0, len(p), max(1, len(p) // 200)):
            x, y = xy(p[k])
            colour = "#2e9d4a" if good is None or good[k] else "#191919"
            dots.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="1.4" fill="{colour}"/>')
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">{"".join(dots)}</svg>'
    )


def run_item(item: dict[str, Any], settings: dict[str, Any], score_many: Any = None) -> dict[str, Any]:
    """Run one item (see the module docstring). ``score_many``: how the base search scores its
    grid (a cluster's tasks); None: here, or as the cluster's tasks when this runs on a Dask
    worker."""
    started = time.perf_counter()
    out: dict[str, Any] = {"name": item["name"], "status": "ok", "error": "", "paths": {}, "programs": {}}
    try:
        _run(item, settings, out, score_many)
    except Exception as err:  # a broken item is reported; the others go on
        out["status"] = "error"
        out["error"] = f"{type(err).__name__}: {err}" if not isinstance(err, ValueError) else str(err)
    out["seconds"] = time.perf_counter() - started
    return out


def _cluster_scores(project_file: str, row_json: str, only: str | None, z: float) -> Any:
    """A score_many that splits the grid over the cluster this runs on, or None off a cluster."""
    try:
        from distributed import get_worker, worker_client

        get_worker()
    except (ImportError, ValueError):
        return None

    def score_many(where: list) -> list:
        chunks = [where[k : k + 24] for k in range(0, len(where), 24)]
        with worker_client() as client:
            futures = [client.submit(placement_chunk, project_file, row_json, only, z, c, pure=False) for c in chunks]
            parts = client.gather(futures)
        return [s for part in parts for s in part]

    return score_many


def _run(item: dict[str, Any], settings: dict[str, Any], out: dict[str, Any], score_many: Any) -> None:
    from cadpath.export import ExportOptions, export_path
    from cadpath.export.registry import get_format
    from cadpath.reach import check_reachability
    from cadpath.robot.models import spec
    from cadpath.timing import JointMoves, cycle_time

    row_json = json.dumps(item["variant"], sort_keys=True)
    project = _varied(item["project"], row_json)
    names = _paths(project, settings["path"])
    robot = project.robot()
    checker = project.checker()[1] if project.doc.cell else None
    speed = float(item["variant"].get("speed_mm_s") or settings["speed"] * 1e3) / 1e3
    steps = settings["steps"]
    reports: dict[str, Any] = {}
    ok: dict[str, Any] = {}
    for name in names:
        targets = project.targets(name)
        entry: dict[str, Any] = {"targets": len(targets)}
        out["paths"][name] = entry
        if "reach" in steps or "timing" in steps:
            report = check_reachability(robot, targets, cell=checker, collisions=checker is not None)
            reports[name] = report
            ok[name] = np.asarray(report.ok)
            entry["reachable"] = int(report.ok.sum())
            reasons = Counter(str(r) for r, good in zip(report.reason, report.ok, strict=True) if not good)
            entry["worst"] = reasons.most_common(1)[0][0] if reasons else ""
        if "optimize_rotation" in steps:
            from cadpath.optimize import optimize_tool_rotation

            rng, step = settings["rotation"]
            result = optimize_tool_rotation(robot, targets, range_deg=rng, step_deg=step, cell=checker)
            entry["rotation_reachable"] = int(result.report.ok.sum())
    if "optimize_base" in steps:
        from cadpath.optimize import optimize_base

        (x0, x1), (y0, y1), yaw = settings["base_region"]
        bx, by = float(robot.base[0, 3]), float(robot.base[1, 3])
        z = float(robot.base[2, 3])
        many = score_many or _cluster_scores(item["project"], row_json, settings["path"], z)
        placed = optimize_base(
            robot, [project.targets(n) for n in names], x=(bx + x0, bx + x1), y=(by + y0, by + y1), yaw_deg=yaw,
            cell=checker, grid=settings["base_grid"], yaw_steps=settings["base_yaw_steps"], score_many=many,
        )  # fmt: skip
        out["base"] = {
            "x": placed.x, "y": placed.y, "yaw_deg": placed.yaw_deg, "fraction": placed.fraction,
            "evaluated": placed.evaluated,
        }  # fmt: skip
    if "timing" in steps:
        moves = JointMoves("urscript", 0.5, robot.spec.max_tcp_speed)
        for name in names:
            try:
                cycle = cycle_time(
                    robot, project.targets(name), speed=speed, accel=settings["accel"], approach=0.02,
                    report=reports[name], joint_moves=moves,
                )  # fmt: skip
                out["paths"][name]["cycle_s"] = cycle.total
            except Exception as err:  # an unreachable path cannot be timed: say so, go on
                out["paths"][name]["cycle_s"] = None
                out["paths"][name]["timing_error"] = str(err)
    if "export" in steps:
        arm = spec(project.doc.robot.model)
        for fmt in settings["formats"]:
            vendor = get_format(fmt).vendor
            if vendor is not None and vendor != arm.vendor:
                out.setdefault("skipped", []).append(f"{fmt}: not a program for the {arm.label}")
                continue
            for name in names:
                options = ExportOptions(
                    fmt, path=name, speed=speed, acceleration=settings["accel"], blend=settings["blend"]
                )
                try:
                    files = export_path(project, options).files
                except Exception as err:
                    out["paths"][name].setdefault("export_errors", []).append(f"{fmt}: {err}")
                    continue
                for fname, text in files:
                    out["programs"][fname] = text
    total = sum(e["targets"] for e in out["paths"].values())
    if reports:
        out["reachable_share"] = sum(e["reachable"] for e in out["paths"].values()) / max(total, 1)
        worst = [e["worst"] for e in out["paths"].values() if e.get("worst")]
        out["worst_reason"] = Counter(worst).most_common(1)[0][0] if worst else ""
    cycles = [e.get("cycle_s") for e in out["paths"].values()]
    out["cycle_s"] = sum(cycles) if cycles and all(c is not None for c in cycles) and "timing" in steps else None
    out["thumbnail"] = thumbnail(project, names, ok)
    out["robot"] = project.doc.robot.model
    out["project"] = project.doc.model_dump(mode="json") if item["variant"] else None  # saved beside its programs


__all__ = ["RESULTS_VERSION", "item_key", "placement_chunk", "run_item", "thumbnail"]
