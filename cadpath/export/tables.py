"""Target tables: CSV and JSON, in the work frame, with stated units and conventions."""

from __future__ import annotations

import io
import json

import numpy as np

from cadpath.export.format import Format
from cadpath.export.job import ExportError, ExportJob
from cadpath.export.rotations import ROTATIONS, convert
from cadpath.path.targets import Targets

ROTATION_COLUMNS = {
    "quaternion": ("qw", "qx", "qy", "qz"),
    "euler_zyx": ("a_deg", "b_deg", "c_deg"),
    "euler_xyz": ("w_deg", "p_deg", "r_deg"),
    "rotvec": ("rx_rad", "ry_rad", "rz_rad"),
}
ROTATION_TEXT = {
    "quaternion": "unit quaternion w, x, y, z",
    "euler_zyx": "Z-Y-X Euler angles A, B, C in degrees (KUKA), R = Rz(A) Ry(B) Rx(C)",
    "euler_xyz": "X-Y-Z fixed-axis angles W, P, R in degrees, R = Rz(R) Ry(P) Rx(W)",
    "rotvec": "rotation vector (axis times angle) in radians (UR)",
}
UNIT_SCALE = {"m": 1.0, "mm": 1000.0}


def _check(units: str, rotation: str) -> None:
    if units not in UNIT_SCALE:
        raise ExportError(f"units must be 'm' or 'mm', got {units!r}")
    if rotation not in ROTATIONS:
        raise ExportError(f"rotation must be one of {', '.join(ROTATIONS)}, got {rotation!r}")


def _columns(job: ExportJob, units: str, rotation: str) -> tuple[np.ndarray, np.ndarray]:
    _check(units, rotation)
    return job.positions * UNIT_SCALE[units], convert(job.poses[:, :3, :3], rotation)


def table_csv(job: ExportJob, *, units: str = "m", rotation: str = "quaternion") -> str:
    """CSV: ``#`` header lines (path, frame, units, conventions), then one row per target."""
    pos, rot = _columns(job, units, rotation)
    out = io.StringIO()
    out.write(f"# cadpath targets of {job.name!r} in frame {job.frame_name!r}; tool z is the approach direction\n")
    out.write(f"# positions in {units}; orientation as {ROTATION_TEXT[rotation]}\n")
    for line in job.warning_lines():
        out.write(f"# {line}\n")
    cols = ["index", "segment", f"s_{units}", f"x_{units}", f"y_{units}", f"z_{units}", *ROTATION_COLUMNS[rotation]]
    out.write(",".join(cols) + "\n")
    s = job.s if job.s is not None else np.zeros(len(pos))
    seg = job.segment if job.segment is not None else np.zeros(len(pos), dtype=np.int64)
    # formatted from Python floats (tolist), the same bytes as from numpy scalars at half the cost
    rows = np.column_stack([np.asarray(s, dtype=np.float64) * UNIT_SCALE[units], pos, rot]).tolist()
    segments = np.asarray(seg).astype(np.int64).tolist()
    for i, (k, row) in enumerate(zip(segments, rows, strict=True)):
        out.write(f"{i},{k}," + ",".join(f"{v:.9f}" for v in row) + "\n")
    return out.getvalue()


def table_json(job: ExportJob, *, units: str = "m", rotation: str = "quaternion") -> str:
    """JSON: ``{"path", "frame", "units", "rotation", "targets": [{"position", "orientation"}...]}``."""
    pos, rot = _columns(job, units, rotation)
    doc = {
        "format": "cadpath-targets",
        "path": job.name,
        "frame": job.frame_name,
        "frame_in_base": job.frame.tolist(),
        "base": "the controller's Base frame (URDF link 'base'); frame_in_base is T_base_frame, metres",
        "units": units,
        "rotation": rotation,
        "rotation_convention": ROTATION_TEXT[rotation],
        "warnings": job.warning_lines(),
        "targets": [],
    }
    # the header indented, one target a line: the indenting encoder is slow on large tables
    head = json.dumps(doc, indent=1)
    # each row as json.dumps writes it (floats by their repr; all finite), without its per-call cost
    rows = [
        f'{{"index": {i}, "position": [{", ".join(map(repr, p))}], "orientation": [{", ".join(map(repr, r))}]}}'
        for i, (p, r) in enumerate(zip(pos.tolist(), rot.tolist(), strict=True))
    ]
    body = "[\n  " + ",\n  ".join(rows) + "\n ]" if rows else "[]"
    return head[: head.rindex('"targets": []')] + '"targets": ' + body + "\n}\n"


def targets_csv(targets: Targets, *, frame_name: str = "world", path_name: str = "path", header: bool = True) -> str:
    """A metres / quaternion CSV of :class:`Targets` already expressed in ``frame_name``."""
    job = ExportJob(path_name, targets.poses, frame_name, s=targets.s, segment=targets.segment)
    text = table_csv(job)
    return text if header else "".join(line + "\n" for line in text.splitlines() if line[:1].isdigit())


def read_table_csv(text: str) -> dict[str, np.ndarray]:
    """Parse :func:`table_csv` output into columns by name."""
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]]).reshape(-1, len(names))
    return {n: data[:, k] for k, n in enumerate(names)}


def read_targets_csv(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(segment (N,), positions (N, 3) [m], quaternions (N, 4))`` of a metres / quaternion CSV."""
    cols = read_table_csv(text)
    pos = np.column_stack([cols["x_m"], cols["y_m"], cols["z_m"]])
    quat = np.column_stack([cols["qw"], cols["qx"], cols["qy"], cols["qz"]])
    return cols["segment"].astype(np.int64), pos, quat


CSV = Format(
    "csv",
    "target table, CSV (units m/mm; quaternion, Euler or rotation vector)",
    table_csv,
    (".csv",),
    options=("units", "rotation"),
)
JSON = Format("json", "target table, JSON", table_json, (".json",), options=("units", "rotation"))
FORMATS = (CSV, JSON)
