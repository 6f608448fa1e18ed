"""Loading cell meshes with trimesh: formats, units, and clear errors naming the file."""

from __future__ import annotations

import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from cadpath import options
from cadpath.budget import MAX_CELL_FACES
from cadpath.errors import CellError

#: Length units a mesh file may be in, and their size in metres.
UNITS: dict[str, float] = dict(zip(options.UNITS, (1.0, 1e-3, 1e-2, 0.0254), strict=True))
"""Metres per unit, for each of :data:`cadpath.options.UNITS`."""

#: File endings trimesh loads directly.
MESH_FORMATS = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
#: File endings read as exact B-rep parts through OpenCascade (see :mod:`cadpath.cad`).
STEP_FORMATS = (".step", ".stp")


def unit_scale(units: str) -> float:
    """Metres per unit for ``units`` ("m", "mm", "cm", "in")."""
    if units not in UNITS:
        raise CellError(f"units must be one of {', '.join(UNITS)}, got {units!r}")
    return UNITS[units]


def _load_step(path: Path) -> trimesh.Trimesh:
    """A STEP part's mesh, tessellated by OpenCascade, in metres (the file's own unit is read)."""
    from cadpath.cad import CadError, read_step

    try:
        return read_step(path).mesh.copy()
    except CadError as err:
        raise CellError(f"{path.name}: {err}" if path.name not in str(err) else str(err)) from err


#: The most triangles a cell may hold (each part, and all together), checked before a file is expanded.
MAX_FACES = MAX_CELL_FACES


def _stl_faces(data: bytes) -> int:
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if 84 + 50 * n == len(data):
            return n  # binary STL: the header's count matches the file size
    return data.count(b"facet")  # ASCII STL ("facet normal" ... "endfacet"): an upper bound


def _header_faces(path: Path) -> int | None:
    """Triangles a mesh file declares, read without building the mesh (None: not known this way)."""
    suffix = path.suffix.lower()
    if suffix in (".glb", ".gltf"):
        return None
    data = path.read_bytes()
    if suffix == ".stl":
        return _stl_faces(data)
    if suffix == ".obj":
        # each "f" line is a polygon of k corners: k - 2 triangles
        total = 0
        for line in data.splitlines():
            if line.startswith(b"f "):
                total += max(1, len(line.split()) - 3)
        return total
    if suffix == ".ply":
        head = data[: data.find(b"end_header")] if b"end_header" in data else data[:4096]
        for line in head.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[0] == b"element" and parts[1] == b"face" and parts[2].isdigit():
                return int(parts[2])
        return None
    if suffix == ".off":
        lines = [ln for ln in data.splitlines()[:20] if ln.strip() and not ln.startswith(b"#")]
        counts = (
            lines[0].split()[3:]
            if lines and len(lines[0].split()) > 3
            else (lines[1].split() if len(lines) > 1 else [])
        )
        return int(counts[1]) if len(counts) > 1 and counts[1].isdigit() else None
    return None


def _scene_faces(scene: Any) -> int:
    """Triangles of a scene with every instance counted (before concatenation expands them)."""
    total = 0
    for node in scene.graph.nodes_geometry:
        _, geometry = scene.graph[node]
        mesh = scene.geometry.get(geometry)
        total += len(getattr(mesh, "faces", ()))
    return total


def _too_many(name: str, faces: int, limit: int) -> CellError:
    return CellError(
        f"{name}: {faces:,} triangles is more than the limit of {limit:,} per cell; simplify or decimate the mesh first"
    )


def _load_trimesh(path: Path, shown_as: Path | None = None, max_faces: int | None = None) -> trimesh.Trimesh:
    name = (shown_as or path).name
    max_faces = MAX_FACES if max_faces is None else max_faces
    try:
        declared = _header_faces(path)
    except (OSError, ValueError) as err:
        raise CellError(f"{name}: cannot be read ({err})") from err
    if declared is not None and declared > max_faces:
        raise _too_many(name, declared, max_faces)
    if declared is None and path.suffix.lower() == ".off":
        raise CellError(f"{name}: an OFF file's vertex and face counts must follow its OFF line (not found there)")
    try:
        if path.suffix.lower() in (".glb", ".gltf"):
            scene = trimesh.load(str(path), force="scene", process=False)
            faces = _scene_faces(scene)
            if faces > max_faces:
                raise _too_many(name, faces, max_faces)
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except CellError:
        raise
    except Exception as err:  # trimesh raises many types for broken files
        raise CellError(f"{name}: not a readable mesh ({type(err).__name__}: {err})") from err
    if not isinstance(loaded, trimesh.Trimesh):
        raise CellError(f"{name}: holds no triangle mesh (got {type(loaded).__name__})")
    return loaded


def _check_references(path: Path) -> None:
    """The files a mesh file names (an OBJ's material libraries, a glTF's buffers and images)
    are opened only when they are regular files inside the mesh's folder."""
    suffix = path.suffix.lower()
    names: list[str] = []
    if suffix == ".obj":
        with path.open("rb") as f:
            for line in f:
                if line.startswith(b"mtllib"):
                    names += line.decode("utf-8", "replace").split()[1:]
    elif suffix == ".gltf":
        import json

        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as err:
            raise CellError(f"{path.name}: not a readable glTF file ({err})") from err
        for key in ("buffers", "images"):
            for item in data.get(key, []) if isinstance(data, dict) else []:
                uri = item.get("uri") if isinstance(item, dict) else None
                if isinstance(uri, str) and not uri.startswith("data:"):
                    names.append(uri)
    folder = path.resolve().parent
    for name in names:
        target = (path.parent / name).resolve()
        if folder not in target.parents and target.parent != folder:
            raise CellError(f"{path.name}: it names {name!r}, outside its folder; only files beside it are read")
        if target.exists() and not target.is_file():
            raise CellError(f"{path.name}: it names {name!r}, which is not a regular file (a pipe or a device)")


def _mesh_arrays(path: str, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """A mesh file's vertices and faces (in a worker process)."""
    mesh = _load_trimesh(Path(path), max_faces=max_faces)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


#: Meshes read lately, by the file's identity (path, size, modification time) and units: a cell
#: rebuilt after an edit does not read (nor isolate) its files again.
_READ_CACHE: OrderedDict[tuple[str, int, int, str], trimesh.Trimesh] = OrderedDict()
_READ_CACHE_SIZE = 32
_READ_CACHE_LOCK = threading.Lock()


def load_mesh(path: str | Path, units: str = "m") -> trimesh.Trimesh:
    """Load one mesh file as a triangle mesh in metres (a copy of a cached read when the file has
    not changed since; see :func:`_load_mesh`)."""
    p = Path(path)
    try:
        st = p.stat()
        key: tuple[str, int, int, str] | None = (str(p.resolve()), st.st_size, st.st_mtime_ns, str(units))
    except OSError:
        key = None
    if key is not None:
        with _READ_CACHE_LOCK:
            hit = _READ_CACHE.get(key)
            if hit is not None:
                _READ_CACHE.move_to_end(key)
                return hit.copy()
    mesh = _load_mesh(p, units)
    if key is not None:
        with _READ_CACHE_LOCK:
            _READ_CACHE[key] = mesh.copy()
            while len(_READ_CACHE) > _READ_CACHE_SIZE:
                _READ_CACHE.popitem(last=False)
    return mesh


def _load_mesh(path: str | Path, units: str = "m") -> trimesh.Trimesh:
    """Load one mesh file as a triangle mesh in metres.

    Args:
        path: an STL, OBJ, PLY, GLB/GLTF, OFF or STEP file.
        units: the file's length unit: "m", "mm", "cm" or "in" (a STEP file names its own unit,
            so its mesh is in metres whatever ``units`` says).

    Returns:
        The mesh, vertices in metres in the file's own frame.

    Raises:
        CellError: missing, unreadable or empty file, unknown type or units (the message names the file).
    """
    scale = unit_scale(units)
    p = Path(path)
    if not p.is_file():
        raise CellError(f"{p}: no such mesh file" if not p.exists() else f"{p.name}: not a regular file")
    suffix = p.suffix.lower()
    if suffix in STEP_FORMATS:
        mesh, scale = _load_step(p), 1.0
    elif suffix in MESH_FORMATS:
        from cadpath.isolation import run_isolated

        _check_references(p)
        # read in a worker process with a time and memory limit: a loader that hangs or crashes
        # on a hostile file is a named error (cadpath.isolation)
        vertices, faces = run_isolated(_mesh_arrays, str(p), MAX_FACES, what=p.name)
        mesh = trimesh.Trimesh(vertices, faces, process=False)
    else:
        raise CellError(f"{p.name}: unknown mesh type {suffix!r}; use one of {', '.join(MESH_FORMATS + STEP_FORMATS)}")
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise CellError(f"{p.name}: the mesh is empty (no triangles)")
    if not np.any(mesh.area_faces > 0):
        raise CellError(f"{p.name}: every triangle is degenerate (zero area); the mesh has no surface")
    if not np.all(np.isfinite(mesh.vertices)):
        raise CellError(f"{p.name}: the mesh has non-finite vertex coordinates")
    if scale != 1.0:
        mesh.apply_scale(scale)
    return mesh
