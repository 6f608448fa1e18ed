"""A variant of a project: a part moved (with the paths and frames on it), the robot's base moved,
another tool length or robot model, as one row of a study's variants table says."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from cadpath.batch.study import StudyError
from cadpath.checks import FloatArray


def _float(row: dict[str, str], key: str, name: str) -> float:
    raw = row.get(key, "")
    if raw == "":
        return 0.0
    try:
        value = float(raw)
    except ValueError:
        raise StudyError(f"variant {name!r}: {key} must be a number, got {raw!r}") from None
    if not np.isfinite(value) or abs(value) > 1e5:
        raise StudyError(f"variant {name!r}: {key} must be a finite number within +-100000, got {raw!r}")
    return value


def _motion(row: dict[str, str], prefix: str, name: str, about: FloatArray) -> FloatArray | None:
    """The rigid motion of a ``<prefix>_d?_mm`` / ``<prefix>_rz_deg`` column set, rotating about
    the world z axis through ``about``; None when the row moves nothing."""
    d = np.array([_float(row, f"{prefix}_d{a}_mm", name) for a in "xyz"]) / 1e3
    rz = np.radians(_float(row, f"{prefix}_rz_deg", name))
    if not d.any() and rz == 0:
        return None
    c, s = np.cos(rz), np.sin(rz)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:3, 3] = about - out[:3, :3] @ about + d
    return out


def _moved_points(points: list[list[float]], m: FloatArray) -> list[list[float]]:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return (p @ m[:3, :3].T + m[:3, 3]).tolist()


#: How near the part a path's key points or a frame's points must lie to move with it [m].
ON_PART = 0.01


def _near(project: Any, part: str, points: Any) -> bool:
    """Whether most of ``points`` (world) lie on ``part`` (its surface nearest, within ON_PART)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return False
    closest, _, names = project.cell().closest(pts)
    on = (np.linalg.norm(closest - pts, axis=1) <= ON_PART) & (np.asarray(names) == part)
    return bool(on.mean() > 0.5)


def _on(project: Any, part: str, path: Any) -> bool:
    """Whether a path is work on ``part``: its edges are the part's, or its key points lie on it."""
    if any(seg.part is not None for seg in path.segments):
        return any(seg.part == part for seg in path.segments)
    pts = [p for seg in path.segments for p in seg.points]
    return _near(project, part, pts)


def apply_variant(project: Any, row: dict[str, str]) -> Any:
    """``project`` (a :class:`cadpath.project.Project`) with the variant ``row`` applied: a new
    project over a copy of its document in the same folder.

    Raises:
        StudyError: an unknown part or robot model, a value that is not a number.
    """
    from scipy.spatial.transform import Rotation

    from cadpath.robot.models import ROBOTS

    name = row.get("name", "?")
    doc = project.doc.model_copy(deep=True)
    part = row.get("part", "")
    if part:
        cell = {p.name: p for p in doc.cell}
        if part not in cell:
            raise StudyError(f"variant {name!r}: the cell has no part {part!r}; parts: {', '.join(cell) or 'none'}")
        pose = np.asarray(cell[part].pose, dtype=np.float64)
        m = _motion(row, "part", name, pose[:3, 3])
        if m is not None:
            cell[part].pose = (m @ pose).tolist()
            rot = Rotation.from_matrix(m[:3, :3])
            for path in doc.paths:  # the work on the part moves with it
                if not _on(project, part, path):
                    continue
                for seg in path.segments:
                    if seg.points:
                        seg.points = _moved_points(seg.points, m)
                    if seg.normals is not None:
                        seg.normals = (np.asarray(seg.normals) @ m[:3, :3].T).tolist()
                    if seg.orientations is not None:
                        wxyz = np.asarray(seg.orientations, dtype=np.float64)
                        turned = (rot * Rotation.from_quat(wxyz[:, [1, 2, 3, 0]])).as_quat()
                        seg.orientations = turned[:, [3, 0, 1, 2]].tolist()
            for frame in doc.frames:
                if _near(project, part, frame.points):
                    frame.points = _moved_points(frame.points, m)
    elif any(row.get(f"part_{k}") for k in ("dx_mm", "dy_mm", "dz_mm", "rz_deg")):
        raise StudyError(f"variant {name!r}: part offsets need the part column (which part moves)")
    base = np.asarray(doc.robot.base, dtype=np.float64)
    m = _motion(row, "base", name, base[:3, 3])
    if m is not None:
        doc.robot.base = (m @ base).tolist()
    if row.get("tool_mm", ""):
        length = _float(row, "tool_mm", name) / 1e3
        if not (0.0 <= length <= 2.0):
            raise StudyError(f"variant {name!r}: tool_mm must be from 0 to 2000, got {row['tool_mm']!r}")
        tcp = np.asarray(doc.robot.tcp, dtype=np.float64)
        axis = tcp[:3, 2]
        tcp[:3, 3] = axis * length
        doc.robot.tcp = tcp.tolist()
    model = row.get("robot", "")
    if model:
        if model not in ROBOTS:
            raise StudyError(f"variant {name!r}: robot must be one of {', '.join(ROBOTS)}, got {model!r}")
        doc.robot.model = model
    from cadpath.project.schema import ProjectDoc

    try:
        checked = ProjectDoc.model_validate(doc.model_dump())
    except ValueError as err:
        raise StudyError(f"variant {name!r}: the varied project is not valid: {err}") from None
    return project.derive(checked)


def save_beside(project: Any, target: Path) -> None:
    """Save ``project`` at ``target`` with its meshes beside it (hard links where the file system
    allows, else copies; a project keeps its meshes inside its folder), at the same relative paths."""
    import shutil

    target.parent.mkdir(parents=True, exist_ok=True)
    for part in project.doc.cell:
        src = (Path(project.folder) / part.mesh).resolve()
        dst = target.parent / part.mesh
        if dst.exists():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)
    project.derive(project.doc).save(target)


__all__ = ["apply_variant", "save_beside"]
