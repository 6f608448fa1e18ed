"""A batch study: which projects (or one project and a table of its variants), which steps, which
settings. A study file is JSON (or YAML when PyYAML is installed); see ``examples/study``.

Example::

    {
      "name": "demo variants",
      "project": "../../assets/demo/project.json",
      "variants": "variants.csv",
      "steps": ["reach", "timing", "export"],
      "speed_mm_s": 50,
      "formats": ["urscript"]
    }

The variants table (CSV, one row per variant, every column but ``name`` optional):
``name``; ``part`` (the cell part moved, with every path and frame on it) and ``part_dx_mm``,
``part_dy_mm``, ``part_dz_mm``, ``part_rz_deg`` (about the world z axis through the part's origin);
``base_dx_mm``, ``base_dy_mm``, ``base_dz_mm``, ``base_rz_deg`` (the robot's base, likewise);
``tool_mm`` (the TCP's distance along the flange's z axis); ``robot`` (a model of ``cadpath
robots``); ``speed_mm_s``.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cadpath.errors import CadpathError

#: The steps a study can run, in the order they run.
STEPS = ("reach", "optimize_rotation", "optimize_base", "timing", "export")

#: The variant table's columns (besides ``name``) and what each holds.
COLUMNS = {
    "part": "the cell part moved, with the paths and frames on it",
    "part_dx_mm": "part offset x [mm]",
    "part_dy_mm": "part offset y [mm]",
    "part_dz_mm": "part offset z [mm]",
    "part_rz_deg": "part rotation about z [deg]",
    "base_dx_mm": "robot base offset x [mm]",
    "base_dy_mm": "robot base offset y [mm]",
    "base_dz_mm": "robot base offset z [mm]",
    "base_rz_deg": "robot base rotation about z [deg]",
    "tool_mm": "TCP distance along the flange z axis [mm]",
    "robot": "robot model",
    "speed_mm_s": "process speed [mm/s]",
}


class StudyError(CadpathError):
    """A study file or a variant table that cannot be run as written."""


@dataclass(frozen=True)
class Item:
    """One piece of work: a project file and the variant applied to it."""

    name: str
    project: str
    """The project file (absolute)."""
    variant: dict[str, str] = field(default_factory=dict)
    """The variant's table row (strings, as read; empty: the project as it is)."""


@dataclass(frozen=True)
class Study:
    """A study as read from its file (paths absolute)."""

    name: str
    items: tuple[Item, ...]
    steps: tuple[str, ...]
    speed: float = 0.05
    """Process speed [m/s] (a variant's ``speed_mm_s`` wins)."""
    accel: float = 0.5
    formats: tuple[str, ...] = ("urscript",)
    blend: float = 0.002
    path: str | None = None
    """Only this path; None: every path with segments."""
    base_region: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] = (
        (-0.3, 0.3),
        (-0.3, 0.3),
        (-180.0, 180.0),
    )
    """optimize_base: x and y offsets [m] around the variant's base, and the yaw range [deg]."""
    base_grid: int = 7
    base_yaw_steps: int = 12
    rotation: tuple[float, float] = (180.0, 5.0)
    """optimize_rotation: range and step [deg]."""

    def settings(self) -> dict[str, Any]:
        """What every item's result depends on besides its project and variant (for the cache key)."""
        return {
            "steps": self.steps,
            "speed": self.speed,
            "accel": self.accel,
            "formats": self.formats,
            "blend": self.blend,
            "path": self.path,
            "base_region": self.base_region,
            "base_grid": self.base_grid,
            "base_yaw_steps": self.base_yaw_steps,
            "rotation": self.rotation,
        }


def _number(raw: Any, what: str, low: float, high: float) -> float:
    try:
        value = float(raw)
    except (TypeError, ValueError):
        raise StudyError(f"{what} must be a number, got {raw!r}") from None
    if not (low <= value <= high):
        raise StudyError(f"{what} must be from {low:g} to {high:g}, got {raw!r}")
    return value


def _read_mapping(path: Path) -> dict[str, Any]:
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            import yaml
        except ImportError:
            raise StudyError(
                f"{path.name}: reading YAML needs PyYAML (pip install pyyaml), or write the study as JSON"
            ) from None
        data = yaml.safe_load(text)
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise StudyError(f"{path.name} line {err.lineno}, column {err.colno}: {err.msg}") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path.name}: a study is a mapping of settings, got {type(data).__name__}")
    return data


def read_variants(path: Path) -> list[dict[str, str]]:
    """The rows of a variant table, checked: every row named (names unique), only known columns."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as err:
        raise StudyError(f"cannot read the variants table {path}: {err.strerror or err}") from None
    if not rows:
        raise StudyError(f"{path.name}: the variants table has no rows")
    unknown = [c for c in rows[0] if c != "name" and c not in COLUMNS]
    if "name" not in rows[0] or unknown:
        raise StudyError(
            f"{path.name}: columns must be name and any of {', '.join(COLUMNS)}; "
            + (f"unknown: {', '.join(unknown)}" if unknown else "no name column")
        )
    seen: set[str] = set()
    out = []
    for k, row in enumerate(rows, start=2):
        name = (row.get("name") or "").strip()
        if not name or name in seen:
            raise StudyError(f"{path.name} line {k}: every variant needs a name of its own, got {name!r}")
        seen.add(name)
        out.append({key: (v or "").strip() for key, v in row.items() if key and (v or "").strip()})
    return out


def read_study(path: str | Path) -> Study:
    """Read and check a study file (see the module docstring).

    Raises:
        StudyError: naming the setting, its value and what is valid.
    """
    file = Path(path).resolve()
    if not file.is_file():
        raise StudyError(f"no study file at {file}")
    data = _read_mapping(file)
    known = {
        "name", "project", "projects", "variants", "steps", "speed_mm_s", "accel_mm_s2", "formats", "blend_mm",
        "path", "base_region", "base_grid", "base_yaw_steps", "rotation",
    }  # fmt: skip
    unknown = sorted(set(data) - known)
    if unknown:
        raise StudyError(f"{file.name}: unknown settings {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    here = file.parent
    if ("project" in data) == ("projects" in data):
        raise StudyError(f"{file.name}: give either project (with variants) or projects (a list), not both or neither")
    steps = tuple(data.get("steps", ["reach", "timing", "export"]))
    bad = [s for s in steps if s not in STEPS]
    if bad or not steps:
        raise StudyError(f"{file.name}: steps must be some of {', '.join(STEPS)}, got {list(steps)!r}")
    steps = tuple(s for s in STEPS if s in steps)
    items: list[Item] = []
    if "project" in data:
        project = (here / str(data["project"])).resolve()
        if not project.is_file():
            raise StudyError(f"{file.name}: no project file at {project}")
        if "variants" in data:
            for row in read_variants((here / str(data["variants"])).resolve()):
                items.append(Item(row["name"], str(project), row))
        else:
            items.append(Item(project.stem, str(project)))
    else:
        listed = data["projects"]
        if not isinstance(listed, list) or not listed:
            raise StudyError(f"{file.name}: projects must be a list of project files, got {listed!r}")
        for entry in listed:
            project = (here / str(entry)).resolve()
            if not project.is_file():
                raise StudyError(f"{file.name}: no project file at {project}")
            items.append(Item(project.stem, str(project)))
        if len({i.name for i in items}) != len(items):
            raise StudyError(f"{file.name}: two projects share a file name; give them distinct names")
    from cadpath.export.registry import FORMATS

    formats = tuple(data.get("formats", ["urscript"]))
    if any(f not in FORMATS for f in formats):
        raise StudyError(f"{file.name}: formats must be some of {', '.join(FORMATS)}, got {list(formats)!r}")
    region = data.get("base_region", [[-0.3, 0.3], [-0.3, 0.3], [-180, 180]])
    try:
        (x0, x1), (y0, y1), (w0, w1) = ((float(a), float(b)) for a, b in region)
    except (TypeError, ValueError):
        raise StudyError(
            f"{file.name}: base_region must be [[x0, x1], [y0, y1], [yaw0, yaw1]] (m, m, deg), got {region!r}"
        ) from None
    rotation = data.get("rotation", [180, 5])
    return Study(
        name=str(data.get("name", file.stem)),
        items=tuple(items),
        steps=steps,
        speed=_number(data.get("speed_mm_s", 50), "speed_mm_s", 0.001, 5000) / 1e3,
        accel=_number(data.get("accel_mm_s2", 500), "accel_mm_s2", 1, 100000) / 1e3,
        formats=formats,
        blend=_number(data.get("blend_mm", 2), "blend_mm", 0, 200) / 1e3,
        path=data.get("path"),
        base_region=((x0, x1), (y0, y1), (w0, w1)),
        base_grid=int(_number(data.get("base_grid", 7), "base_grid", 1, 40)),
        base_yaw_steps=int(_number(data.get("base_yaw_steps", 12), "base_yaw_steps", 1, 72)),
        rotation=(_number(rotation[0], "rotation range", 0, 180), _number(rotation[1], "rotation step", 0.5, 90)),
    )


__all__ = ["COLUMNS", "STEPS", "Item", "Study", "StudyError", "read_study", "read_variants"]
