"""Reading, validating, migrating and atomically saving project documents (JSON)."""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path, PurePosixPath
from typing import Any

from pydantic import ValidationError

from cadpath.errors import ProjectError
from cadpath.project.schema import FORMAT, VERSION, ProjectDoc, reference_problems


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(document)"


def _short(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def format_validation(err: ValidationError, source: str) -> str:
    """One line per problem: ``source: field.path: message (got value)``."""
    lines = []
    for e in err.errors():
        loc = _loc(tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-after"))))
        msg = e["msg"].removeprefix("Value error, ")
        shown = e.get("input")
        got = "" if e["type"] == "missing" or isinstance(shown, dict) else f" (got {_short(shown)})"
        lines.append(f"{source}: {loc}: {msg}{got}")
    return "\n".join(lines)


def migrate(data: dict[str, Any], source: str) -> dict[str, Any]:
    """Bring an older document up to :data:`VERSION`.

    Version 0 (the drafts before the first release) named a segment's kind ``type``, called arcs
    ``circular`` and gave the step in millimetres as ``step_mm``. Version 2 added the optional
    segment fields ``tolerance`` [m], ``angle_tolerance_deg``, ``tool_x``, ``lead_deg``, ``tilt_deg``
    and ``spin_deg``. Version 3 added edge segments (``part``, ``edge``, ``face``, ``reverse``,
    ``u_range``) and ``projection``.
    """
    version = data.get("version")
    if version == 0:
        data = json.loads(json.dumps(data))
        paths = data.get("paths", [])
        for i, path in enumerate(paths if isinstance(paths, list) else []):
            segments = path.get("segments", []) if isinstance(path, dict) else []
            for j, seg in enumerate(segments if isinstance(segments, list) else []):
                if not isinstance(seg, dict):
                    continue  # validation names it
                if "type" in seg:
                    seg["kind"] = seg.pop("type")
                if seg.get("kind") == "circular":
                    seg["kind"] = "arc"
                if "step_mm" in seg:
                    step = seg.pop("step_mm")
                    if isinstance(step, bool) or not isinstance(step, (int, float)):
                        raise ProjectError(
                            f"{source}: paths[{i}].segments[{j}].step_mm: must be a number of millimetres, got {_short(step)}"
                        )
                    seg["step"] = float(step) / 1000.0
        data["version"] = 1
    if data.get("version") == 1:
        # version 2 added optional per-segment fields: a version-1 document is valid as it is
        data = dict(data, version=2)
    if data.get("version") == 2:
        # version 3 added edge segments and projection, both optional
        data = dict(data, version=3)
    return data


def parse_project(data: Any, source: str = "project") -> ProjectDoc:
    """Validate a decoded JSON document, migrating older versions.

    Raises:
        ProjectError: wrong format name, newer or unknown version, or invalid fields (each given
            by its path, e.g. ``paths[0].segments[1].step``).
    """
    if not isinstance(data, dict):
        raise ProjectError(f"{source}: a project is a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise ProjectError(f"{source}: format must be {FORMAT!r}, got {data.get('format')!r}")
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise ProjectError(f"{source}: version must be a whole number from 0 to {VERSION}, got {version!r}")
    if version > VERSION:
        raise ProjectError(
            f"{source}: project format version {version} is newer than this cadpath reads (up to {VERSION}); "
            "upgrade cadpath to open it"
        )
    try:
        doc = ProjectDoc.model_validate(migrate(data, source))
    except ValidationError as err:
        first = err.errors()[0]["loc"] if err.errors() else ()
        field = _loc(tuple(p for p in first if not (isinstance(p, str) and p.startswith("function-after"))))
        raise ProjectError(format_validation(err, source), field=field) from None
    problems = reference_problems(doc)
    if not problems:
        from cadpath.project.estimate import budget_problems

        problems = budget_problems(doc)  # the work it asks for, before any of it is done
    if problems:
        raise ProjectError("\n".join(f"{source}: {p}" for p in problems))
    return doc


#: The largest project file read [bytes]; meshes live in their own files.
MAX_PROJECT_BYTES = 64 * 1024 * 1024


def decode_json(text: str, source: str) -> Any:
    """JSON text decoded, with every way it can fail as a :class:`ProjectError` naming ``source``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise ProjectError(f"{source}: not valid JSON: {err.msg} at line {err.lineno}, column {err.colno}") from None
    except RecursionError:
        raise ProjectError(f"{source}: the JSON is nested too deeply to be a project") from None
    except ValueError as err:  # e.g. an integer of thousands of digits
        raise ProjectError(f"{source}: not a usable JSON document ({err})") from None


def read_project(path: str | Path) -> ProjectDoc:
    """Read and validate a project file (a regular file of at most 64 MB)."""
    try:
        p = Path(path)
        if not p.exists():
            raise ProjectError(f"{p}: no such project file")
        if not p.is_file():
            raise ProjectError(f"{p}: not a regular file (a folder, device or pipe); give a project .json file")
        size = p.stat().st_size
        if size > MAX_PROJECT_BYTES:
            raise ProjectError(f"{p}: {size / 1e6:.0f} MB is too large for a project file (at most 64 MB)")
        text = p.read_text(encoding="utf-8")
    except ProjectError:
        raise
    except (OSError, UnicodeDecodeError, ValueError, RuntimeError) as err:  # ValueError: a NUL in the name
        raise ProjectError(f"{path!r}: cannot be read ({err})") from err
    return parse_project(decode_json(text, p.name), p.name)


def dump_project(doc: ProjectDoc) -> str:
    """The document as stable, diff-friendly JSON text (2-space indent, trailing newline)."""
    return json.dumps(doc.model_dump(mode="json", exclude_none=True), indent=2) + "\n"


def _mode_for(target: Path) -> int:
    """The mode a written file gets: the existing file's, else what the umask gives a new file."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _check_target(target: Path, force: bool) -> None:
    if target.is_symlink() and not force:
        raise ProjectError(f"{target} is a symbolic link; refusing to replace it (force to write anyway)")
    if target.exists() and not target.is_file() and not target.is_symlink():
        raise ProjectError(f"{target} is not a regular file (a device, folder or pipe); choose another name")


def _write_temp(target: Path, text: str) -> str:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TEMP_SUFFIX, dir=target.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.chmod(tmp, _mode_for(target))
            os.fsync(f.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


#: Ending of the temporary files :func:`write_atomic` writes beside their target.
TEMP_SUFFIX = ".cadpath-tmp"


def write_atomic(path: str | Path, text: str, *, force: bool = False) -> None:
    """Write ``text`` beside ``path``, flush it to disk, then rename over ``path``.

    A crash at any point leaves either the old file or the new one, never a mix. The file keeps
    the mode it had (a new one gets the umask's); a symbolic link is refused unless ``force``,
    a device or folder always.
    """
    write_files([(path, text)], force=force)


def write_files(files: list[tuple[str | Path, str]], *, force: bool = False) -> None:
    """Write several files together (both or neither, e.g. a KRL .src and .dat), each atomically.

    Every file is written to a temporary file first; only when all are on disk are they renamed
    into place, so a failure while writing leaves every target as it was.
    """
    targets = [Path(p) for p, _ in files]
    for t in targets:
        _check_target(t, force)
    temps: list[str] = []
    try:
        for t, (_, text) in zip(targets, files, strict=True):
            temps.append(_write_temp(t, text))
        for tmp, t in zip(temps, targets, strict=True):
            os.replace(tmp, t)
    except BaseException:
        for tmp in temps:
            Path(tmp).unlink(missing_ok=True)
        raise


def clean_temporary_files(folder: str | Path, older_than: float = 60.0) -> int:
    """Remove temporary files left by killed writes in ``folder`` (older than ``older_than`` s)."""
    import time

    removed = 0
    now = time.time()
    for tmp in Path(folder).glob(f".*{TEMP_SUFFIX}"):
        try:
            if now - tmp.stat().st_mtime > older_than:
                tmp.unlink()
                removed += 1
        except OSError:
            continue
    return removed


def save_project(doc: ProjectDoc, path: str | Path) -> None:
    """Save a document atomically (see :func:`write_atomic`)."""
    write_atomic(path, dump_project(doc))


def resolve_mesh(folder: str | Path, mesh: str) -> Path:
    """The file a cell part's ``mesh`` names, relative to the project folder.

    Raises:
        ProjectError: an absolute path, or one that leaves the project folder.
    """
    rel = PurePosixPath(mesh.replace("\\", "/"))
    if rel.is_absolute() or (len(mesh) > 1 and mesh[1] == ":"):
        raise ProjectError(f"mesh path {mesh!r} is absolute; give it relative to the project file")
    try:
        root = Path(folder).resolve()
        full = (root / Path(*rel.parts)).resolve()
    except (OSError, RuntimeError, ValueError) as err:  # a symlink loop, a NUL in the name
        raise ProjectError(f"mesh path {mesh!r} cannot be resolved ({err})") from None
    if not full.is_relative_to(root):
        raise ProjectError(f"mesh path {mesh!r} leaves the project folder; keep meshes inside it")
    return full
