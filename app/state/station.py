"""The station: the cell's parts, the work frames, the paths and their settings, the robot.

Every change is one labelled, undoable commit; a value that is not valid is refused with the
reason and the valid range, and nothing changes.
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any

import numpy as np

from cadpath.cell import MESH_FORMATS, CellError, load_mesh
from cadpath.cell.meshes import STEP_FORMATS
from cadpath.errors import CadpathError
from cadpath.limits import PROCESS_ANGLES, STEP, TOLERANCE
from cadpath.options import ORIENTATIONS, PROJECTIONS, SPACINGS, TOOL_X_MODES, UNITS
from cadpath.project import ProjectDoc
from cadpath.project.schema import CellPartDoc, PathDoc
from cadpath.robot.models import ROBOTS

from .history import DocumentState, StudioError, free_name, path_in
from .results import Results

#: Largest mesh upload [bytes].
MAX_UPLOAD = 50 * 1024 * 1024
#: A part larger or smaller than this across is probably in other units [m].
PLAUSIBLE_SIZE = (0.002, 10.0)
#: Process angle limits [deg].
ANGLE_LIMITS = {key: limit.high for key, limit in PROCESS_ANGLES.items()}


def _choice(what: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise StudioError(f"{what} must be one of {', '.join(allowed)}, got {value!r}")
    return str(value)


def size_warning(extent: float, units: str) -> str:
    """A warning when a part of ``extent`` [m] across is implausible in ``units``, else ""."""
    if extent > PLAUSIBLE_SIZE[1]:
        guess = "mm" if units != "mm" else "a smaller unit"
        return (
            f"this part is {extent:.1f} m across in {units}; did you mean {guess}? (set its units in the Station tab)"
        )
    if 0 < extent < PLAUSIBLE_SIZE[0]:
        guess = "m" if units != "m" else "a larger unit"
        return (
            f"this part is {extent * 1e3:.3f} mm across in {units}; did you mean {guess}? "
            "(set its units in the Station tab)"
        )
    return ""


class Station:
    """The station's edits (parts, frames, paths, robot) and the settings new segments get, each
    a labelled commit of the document."""

    def __init__(self, document: DocumentState, results: Results) -> None:
        self.document, self.results = document, results
        self._reading: set[str] = set()
        """Parts whose uploaded files are being read (their names are taken)."""
        self.step = 0.005
        self.spacing = "paper"
        self.orientation = "slerp"
        self.tolerance: float | None = None
        """Chord tolerance [m] for new segments; None: the step alone."""
        self.projection = "axis"
        # segments built from picks follow the picked surface by default (axis projection, the
        # tool axis from the surface normal); "none" keeps the straight lines between the picks
        """Projection of new segments' targets onto the cell: one of :data:`cadpath.options.PROJECTIONS`."""
        self.process: dict[str, Any] = {}
        """Process angles for new segments (tool_x, lead_deg, tilt_deg, spin_deg)."""
        self._krl_dat: dict[str, str] = {}
        """KRL .dat texts uploaded, by stem, for the .src that follows."""
        self.hidden: set[str] = set()
        """Parts not drawn (a view setting, not part of the document)."""

    # -- paths -------------------------------------------------------------------------------

    def path_names(self) -> list[str]:
        return [p.name for p in self.document.doc.paths]

    def _check_name(self, what: str, name: str, taken: list[str]) -> str:
        name = name.strip()
        if not name:
            raise StudioError(f"a {what} name cannot be empty")
        if len(name) > 100 or any(ord(c) < 32 for c in name):
            raise StudioError(f"a {what} name has 1 to 100 printable characters, got {name!r}")
        if name in taken:
            raise StudioError(f"a {what} named {name!r} exists already; choose another name")
        return name

    def new_path(self, name: str | None = None) -> str:
        names = self.path_names()
        name = free_name(set(names), "path") if name is None else self._check_name("path", name, names)
        doc = self.document.edit()
        frame = (
            self.document.doc.paths[-1].frame
            if self.document.doc.paths
            else (doc.frames[0].name if doc.frames else None)
        )
        doc.paths.append(PathDoc(name=name, frame=frame, segments=[]))
        self.document.reset_tab(self.document.acting)
        self.document.commit(doc, f"new path {name}", select=name)
        return name

    def rename_path(self, old: str, new: str) -> None:
        self.document.path(old)
        if new.strip() == old:
            return
        new = self._check_name("path", new, self.path_names())
        doc = self.document.edit(old, segments=())
        path_in(doc, old).name = new
        if doc.program is not None:  # the station's program goes on with it
            for item in doc.program.items:
                if item.path == old:
                    item.path = new
        self.document.commit(doc, f"rename path {old} to {new}", select=new)
        for session in self.document.sessions.values():  # every tab building on it goes on with it
            if session.path == old:
                session.path = new

    def delete_path(self, name: str) -> None:
        self.document.path(name)
        doc = self.document.edit()
        doc.paths = [p for p in doc.paths if p.name != name]
        if doc.program is not None:  # and out of the station's program (undo brings both back)
            doc.program.items = [item for item in doc.program.items if item.path != name]
        self.document.commit(doc, f"delete path {name}")

    def duplicate_path(self, name: str) -> str:
        """A copy of a path under a free name, after it."""
        source = self.document.path(name)
        copy = source.model_copy(deep=True)
        copy.name = free_name(set(self.path_names()), f"{name}_copy")
        doc = self.document.edit()
        doc.paths.insert(self.path_names().index(name) + 1, copy)
        self.document.commit(doc, f"duplicate path {name}", select=copy.name)
        return copy.name

    def move_path(self, name: str, by: int) -> None:
        """Move a path ``by`` places in the order (the programs' and the list's order)."""
        names = self.path_names()
        i = names.index(self.document.path(name).name)
        j = int(np.clip(i + by, 0, len(names) - 1))
        if i == j:
            raise StudioError(f"path {name!r} is already {'first' if by < 0 else 'last'}")
        doc = self.document.edit()
        doc.paths.insert(j, doc.paths.pop(i))
        self.document.commit(doc, f"move path {name} {'up' if by < 0 else 'down'}")

    def reverse_path(self, name: str) -> None:
        """Run a path the other way: segments in reverse order, each from its end to its start
        (a tool rotation keeps its angles at the same places)."""
        path = self.document.path(name)
        if not path.segments:
            raise StudioError(f"path {name!r} has no segments to reverse")
        length = float(self.document.project.targets(name).s[-1])
        doc = self.document.edit()
        doc.paths = [p.reversed(length) if p.name == name else p for p in doc.paths]
        self.document.commit(doc, f"reverse path {name}")

    def set_path_frame(self, name: str, frame: str | None) -> None:
        """The work frame a path's targets are exported in (None: world)."""
        if frame is not None and frame not in {f.name for f in self.document.doc.frames}:
            known = ", ".join(f.name for f in self.document.doc.frames) or "none defined"
            raise StudioError(f"no frame named {frame!r} (frames: {known})")
        if self.document.path(name).frame == frame:
            return
        doc = self.document.edit(name, segments=())
        path_in(doc, name).frame = frame
        self.document.commit(doc, f"frame of {name}")

    def delete_last_segment(self, name: str) -> None:
        doc = self.document.edit(name, segments=())
        path = path_in(doc, name)
        if not path.segments:
            raise StudioError(f"path {name!r} has no segments")
        path.segments.pop()
        self.document.commit(doc, f"delete last segment of {name}")

    def select(self, name: str) -> None:
        self.document.path(name)
        self.document.selected_path = name
        self.document.reset_tab(self.document.acting)  # this tab's picks were for another path
        self.document.notify()

    # -- frames ------------------------------------------------------------------------------

    def rename_frame(self, old: str, new: str) -> None:
        frames = [f.name for f in self.document.doc.frames]
        if old not in frames:
            raise StudioError(f"no frame named {old!r}")
        if new.strip() == old:
            return
        new = self._check_name("frame", new, frames)
        doc = self.document.edit(*[p.name for p in self.document.doc.paths if p.frame == old], segments=())
        next(f for f in doc.frames if f.name == old).name = new
        for p in doc.paths:
            if p.frame == old:
                p.frame = new
        self.document.commit(doc, f"rename frame {old} to {new}")

    def delete_frame(self, name: str) -> list[str]:
        """Delete a frame; the paths in it move to the world frame (returned)."""
        if name not in {f.name for f in self.document.doc.frames}:
            raise StudioError(f"no frame named {name!r}")
        users = [p.name for p in self.document.doc.paths if p.frame == name]
        doc = self.document.edit(*users, segments=())
        doc.frames = [f for f in doc.frames if f.name != name]
        for p in doc.paths:
            if p.frame == name:
                p.frame = None
        self.document.commit(doc, f"delete frame {name}")
        return users

    # -- parts -------------------------------------------------------------------------------

    def _part(self, doc: ProjectDoc, name: str) -> CellPartDoc:
        for c in doc.cell:
            if c.name == name:
                return c
        raise StudioError(f"no part named {name!r} in the cell")

    def _edge_users(self, part: str) -> list[str]:
        return [p.name for p in self.document.doc.paths if any(s.kind == "edge" and s.part == part for s in p.segments)]

    def rename_part(self, old: str, new: str) -> None:
        self._part(self.document.doc, old)
        if new.strip() == old:
            return
        new = self._check_name("part", new, [c.name for c in self.document.doc.cell])
        doc = self.document.edit(*self._edge_users(old))
        self._part(doc, old).name = new
        for p in doc.paths:
            for s in p.segments:
                if s.kind == "edge" and s.part == old:
                    s.part = new
        self.hidden = {new if h == old else h for h in self.hidden}
        self.document.commit(doc, f"rename part {old} to {new}")

    def check_part_deletable(self, name: str) -> None:
        """Refuse, with the reason, to delete a part whose edges a path follows."""
        self._part(self.document.doc, name)
        users = self._edge_users(name)
        if users:
            raise StudioError(
                f"part {name!r} carries the edges of path{'s' if len(users) > 1 else ''} {', '.join(users)}; "
                "delete or rebuild those first"
            )

    def delete_part(self, name: str) -> None:
        """Remove a part from the cell (its mesh file stays, so undo brings it back)."""
        self.check_part_deletable(name)
        doc = self.document.edit()
        doc.cell = [c for c in doc.cell if c.name != name]
        self.document.commit(doc, f"delete part {name}")

    def set_part_pose(self, name: str, pose: Any) -> None:
        """Place a part: its pose T_world_part (4x4)."""
        m = np.asarray(pose, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise StudioError(f"a part's pose is a finite 4x4 matrix, got shape {m.shape}")
        if np.allclose(m, self._part(self.document.doc, name).pose, atol=1e-9):
            return
        doc = self.document.edit(*self._edge_users(name))
        try:
            self._part(doc, name).pose = m.tolist()
        except ValueError as err:
            raise StudioError(f"pose of {name!r} refused: {err}") from err
        self.document.commit(doc, f"place part {name}")

    def set_part_units(self, name: str, units: str) -> str:
        """The length unit of a part's mesh file; returns a size warning or ""."""
        units = _choice("units", units, UNITS)
        if self._part(self.document.doc, name).units == units:
            return ""
        doc = self.document.edit(*self._edge_users(name))
        self._part(doc, name).units = units  # type: ignore[assignment]
        self.document.commit(doc, f"units of {name}")
        return size_warning(self._extent(name), units)

    def _extent(self, name: str) -> float:
        mesh = self.document.project.cell().world_meshes()[name]
        return float(np.max(mesh.extents)) if len(mesh.vertices) else 0.0

    def set_part_visible(self, name: str, visible: bool) -> None:
        self._part(self.document.doc, name)
        (self.hidden.discard if visible else self.hidden.add)(name)
        self.document.notify()

    def add_mesh(self, filename: str, content: bytes, units: str = "m") -> tuple[str, str]:
        """Add an uploaded mesh file to the cell (saved into the project's meshes folder).

        The file is written and read (in an isolated worker, :mod:`cadpath.isolation`) without
        holding the state's lock, so other tabs are answered meanwhile; only the commit holds it.
        Returns the part's name and a warning when its size suggests other units (or "")."""
        units = _choice("units", units, UNITS)
        name = FilePath(filename).name
        suffix = FilePath(name).suffix.lower()
        if suffix not in MESH_FORMATS + STEP_FORMATS:
            raise StudioError(f"{name}: uploads must be one of {', '.join(MESH_FORMATS + STEP_FORMATS)}")
        if len(content) > MAX_UPLOAD:
            raise StudioError(
                f"{name}: {len(content) / 1e6:.1f} MB is over the upload limit of {MAX_UPLOAD / 1e6:.0f} MB"
            )
        if not content:
            raise StudioError(f"{name}: the file is empty")
        with self.document.lock:
            folder = self.document.project.folder / "meshes"
            folder.mkdir(exist_ok=True)
            stem = FilePath(name).stem.replace(" ", "_") or "part"
            part, i = stem, 2
            while (
                part in {c.name for c in self.document.doc.cell}
                or (folder / f"{part}{suffix}").exists()
                or part in self._reading
            ):
                part, i = f"{stem}_{i}", i + 1
            self._reading.add(part)
        try:
            target = folder / f"{part}{suffix}"
            tmp = folder / f".{part}{suffix}.upload"
            tmp.write_bytes(content)
            try:
                mesh = load_mesh(tmp.rename(target), units)  # the long part, off the lock
            except CellError as err:
                target.unlink(missing_ok=True)
                raise StudioError(str(err).replace(target.name, name)) from err
            extent = float(np.max(mesh.extents)) if len(mesh.vertices) else 0.0
            entry = CellPartDoc(name=part, mesh=f"meshes/{target.name}", units=units)  # type: ignore[arg-type]

            def with_part(doc: ProjectDoc) -> ProjectDoc:
                doc.cell.append(entry)
                return doc

            try:  # the new cell and its paths built off the lock; edits made meanwhile are kept
                self.document.commit_off_lock(with_part, f"add part {part}")
            except CadpathError:
                target.unlink(missing_ok=True)
                raise
        finally:
            with self.document.lock:
                self._reading.discard(part)
        return part, size_warning(extent, units)

    # -- programs ----------------------------------------------------------------------------------

    def import_program(self, filename: str, content: bytes) -> tuple[str, list[str]]:
        """Add an uploaded robot program's moves as a new path (undoable): URScript, RAPID, KRL
        (a ``.dat`` uploaded first is kept for its ``.src``), Fanuc TP. Returns the path's name
        and what was not carried over."""
        from cadpath.errors import ProgramError
        from cadpath.programs import ENDINGS, read_text
        from cadpath.programs.importer import import_program

        suffix = FilePath(filename).suffix.lower()
        text = content.decode("utf-8", errors="replace")
        if suffix == ".dat":
            self._krl_dat[FilePath(filename).stem.lower()] = text
            return "", [f"{filename} kept: upload its .src next"]
        if suffix not in ENDINGS:
            raise StudioError(f"{filename}: a program ends in {', '.join(ENDINGS)} (and a KRL .dat)")
        language = ENDINGS[suffix]
        dat = self._krl_dat.get(FilePath(filename).stem.lower(), "")
        try:
            program = read_text(text, language, dat)
            doc, notes = import_program(self.document.project, program, FilePath(filename).stem or "imported")
        except ProgramError as err:
            raise StudioError(f"{filename}: {err}") from err
        name = doc.paths[-1].name
        self.document.commit(doc, f"import {filename}", select=name)
        return name, notes

    # -- segment settings ------------------------------------------------------------------------

    def segment_defaults(self) -> dict[str, Any]:
        """The settings a new segment gets (the Build tab's fields)."""
        return {
            "step": self.step,
            "spacing": self.spacing,
            "orientation": self.orientation,
            "tolerance": self.tolerance,
            "projection": self.projection,
            **self.process,
        }

    def set_segment_options(
        self,
        *,
        step: float | None = None,
        spacing: str | None = None,
        orientation: str | None = None,
        tolerance: float | None = None,
        process: dict[str, Any] | None = None,
        projection: str | None = None,
    ) -> None:
        """Set step k [m], spacing, orientation mode, chord tolerance [m] (0: none) or process
        angles (``{"tool_x": ..., "lead_deg": ..., "tilt_deg": ..., "spin_deg": ...}``) for new
        segments and the selected path's."""
        for key, value in (process or {}).items():
            if key == "tool_x":
                _choice("tool x", value, TOOL_X_MODES)
            elif key not in PROCESS_ANGLES:
                raise StudioError(f"process setting must be one of tool_x, {', '.join(PROCESS_ANGLES)}, got {key!r}")
            else:
                PROCESS_ANGLES[key].check(value, StudioError)
        if tolerance is not None:
            TOLERANCE.check(tolerance, StudioError)
        if step is not None:
            STEP.check(step, StudioError)
        if spacing is not None:
            _choice("spacing", spacing, SPACINGS)
        if orientation is not None:
            _choice("orientation", orientation, ORIENTATIONS)
        if projection is not None:
            _choice("projection", projection, PROJECTIONS)
        if self.document.selected_path is not None and self.document.path(self.document.selected_path).segments:
            name = self.document.selected_path
            doc = self.document.edit(name)
            for seg in path_in(doc, name).segments:
                if step is not None:
                    seg.step = float(step)
                if spacing is not None:
                    seg.spacing = spacing  # type: ignore[assignment]
                if orientation is not None and seg.kind != "edge":
                    seg.orientation = orientation  # type: ignore[assignment]
                if projection is not None and seg.kind != "edge":
                    seg.projection = projection  # type: ignore[assignment]
                if tolerance is not None:
                    seg.tolerance = float(tolerance) if tolerance > 0 else None
                for key, value in (process or {}).items():
                    setattr(seg, key, value)
            given = {
                "step k": step,
                "spacing": spacing,
                "orientation": orientation,
                "chord tolerance": tolerance,
                "projection": projection,
            }
            what = [k for k, v in given.items() if v is not None] + [k.replace("_deg", "") for k in process or {}]
            if path_in(doc, name) != self.document.path(name):
                self.document.commit(doc, " and ".join(what) + f" of {name}")
        self.step = float(step) if step is not None else self.step
        self.spacing = spacing or self.spacing
        self.orientation = orientation or self.orientation
        self.projection = projection or self.projection
        if tolerance is not None:
            self.tolerance = float(tolerance) if tolerance > 0 else None
        self.process.update(process or {})

    def move_key_point(self, name: str, segment: int, index: int, position: Any) -> None:
        """Move a key point; a junction point moves in both segments that share it."""
        p = np.asarray(position, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise StudioError(f"a key point needs three finite coordinates, got {position!r}")
        doc = self.document.edit(name, segments=range(segment - 1, segment + 2))  # it and its neighbours
        segs = path_in(doc, name).segments
        if not (0 <= segment < len(segs)) or not (0 <= index < len(segs[segment].points)):
            raise StudioError(f"path {name!r} has no key point {index} in segment {segment}")

        def moved(points: list[list[float]], i: int) -> list[list[float]]:  # a new list: versions share the old
            return [p.tolist() if j == i else q for j, q in enumerate(points)]

        seg = segs[segment]
        seg.points = moved(seg.points, index)
        last = len(seg.points) - 1
        if index == last and segment + 1 < len(segs) and segs[segment + 1].points:  # not an edge's end
            segs[segment + 1].points = moved(segs[segment + 1].points, 0)
        if index == 0 and segment > 0 and segs[segment - 1].points:
            segs[segment - 1].points = moved(segs[segment - 1].points, len(segs[segment - 1].points) - 1)
        if seg.normals is not None and index in (0, last):
            normal = self.document.project.cell().surface_normals(p[None])[0]
            end = 0 if index == 0 else 1
            seg.normals = [normal.tolist() if j == end else n for j, n in enumerate(seg.normals)]
        self.document.commit(doc, f"move key point {index} of segment {segment}")

    # -- robot -------------------------------------------------------------------------------

    def set_robot(self, *, model: str | None = None, base: Any = None, tcp: Any = None, label: str = "") -> None:
        doc = self.document.edit()
        if model is not None:
            doc.robot.model = _choice("model", model, tuple(ROBOTS))
        try:
            if base is not None:
                doc.robot.base = np.asarray(base, dtype=np.float64).tolist()
            if tcp is not None:
                doc.robot.tcp = np.asarray(tcp, dtype=np.float64).tolist()
        except ValueError as err:
            raise StudioError(f"robot change refused: {err}") from err
        same = doc.robot.model == self.document.doc.robot.model and np.allclose(
            doc.robot.base, self.document.doc.robot.base, atol=1e-8
        )
        if same and np.allclose(doc.robot.tcp, self.document.doc.robot.tcp, atol=1e-8):
            return  # nothing changes (a field showing the document's value again): no undo step
        what = label or ("robot model" if model is not None else "robot base" if base is not None else "TCP")
        try:
            self.document.commit(doc, what)
        except CadpathError as err:
            raise StudioError(f"robot change refused: {err}") from err
