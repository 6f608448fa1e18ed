"""Loading cell meshes with trimesh: formats, units, and clear errors naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from cadpath.errors import CadpathError

#: Length units a mesh file may be in, and their size in metres.
UNITS: dict[str, float] = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254}

#: File endings trimesh loads directly.
MESH_FORMATS = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
#: File endings loaded through cascadio (OpenCASCADE), when it is installed.
STEP_FORMATS = (".step", ".stp")


class CellError(CadpathError, ValueError):
    """A mesh file that cannot be used: missing, broken, empty, of an unknown type, or bad units."""


def unit_scale(units: str) -> float:
    """Metres per unit for ``units`` ("m", "mm", "cm", "in")."""
    if units not in UNITS:
        raise CellError(f"units must be one of {', '.join(UNITS)}, got {units!r}")
    return UNITS[units]


def _load_step(path: Path) -> trimesh.Trimesh:
    try:
        import cascadio  # type: ignore[import-not-found]
    except ImportError as err:
        raise CellError(
            f"{path.name}: STEP files need the optional package cascadio (pip install cascadio); "
            "or export the part as STL, OBJ or GLB"
        ) from err
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        glb = Path(tmp) / "part.glb"
        cascadio.step_to_glb(str(path), str(glb))
        return _load_trimesh(glb, shown_as=path)


def _load_trimesh(path: Path, shown_as: Path | None = None) -> trimesh.Trimesh:
    name = (shown_as or path).name
    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception as err:  # trimesh raises many types for broken files
        raise CellError(f"{name}: not a readable mesh ({type(err).__name__}: {err})") from err
    if not isinstance(loaded, trimesh.Trimesh):
        raise CellError(f"{name}: holds no triangle mesh (got {type(loaded).__name__})")
    return loaded


def load_mesh(path: str | Path, units: str = "m") -> trimesh.Trimesh:
    """Load one mesh file as a triangle mesh in metres.

    Args:
        path: an STL, OBJ, PLY, GLB/GLTF or OFF file (STEP with cascadio installed).
        units: the file's length unit: "m", "mm", "cm" or "in".

    Returns:
        The mesh, vertices in metres in the file's own frame.

    Raises:
        CellError: missing, unreadable or empty file, unknown type or units (the message names the file).
    """
    scale = unit_scale(units)
    p = Path(path)
    if not p.is_file():
        raise CellError(f"{p}: no such mesh file")
    suffix = p.suffix.lower()
    if suffix in STEP_FORMATS:
        mesh = _load_step(p)
    elif suffix in MESH_FORMATS:
        mesh = _load_trimesh(p)
    else:
        raise CellError(f"{p.name}: unknown mesh type {suffix!r}; use one of {', '.join(MESH_FORMATS + STEP_FORMATS)}")
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise CellError(f"{p.name}: the mesh is empty (no triangles)")
    if not np.all(np.isfinite(mesh.vertices)):
        raise CellError(f"{p.name}: the mesh has non-finite vertex coordinates")
    if scale != 1.0:
        mesh.apply_scale(scale)
    return mesh
