"""The studio's state: one project document, undo/redo, picking modes and derived results.

Every change goes through :meth:`StudioState.commit`: the new document is built and discretized
first, and only if that succeeds does it replace the old one, so the document is never left
half-changed. Derived results (targets, deviation, reachability) are cached on the document's
JSON text, so an edit recomputes only what it changed.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from cadpath.cell import MESH_FORMATS, CellError, load_mesh
from cadpath.checks import FloatArray
from cadpath.errors import CadpathError
from cadpath.path.circle import circle_from_points
from cadpath.path.deviation import segment_deviation
from cadpath.path.frames import frame_from_points
from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.path.targets import Targets
from cadpath.project import Project, ProjectDoc, dump_project, parse_project, write_atomic
from cadpath.project.schema import CellPartDoc, FrameDoc, PathDoc, SegmentDoc

MODES = ("off", "frame", "linear", "circular", "nagata3", "nagata_normals", "edge")
MODE_LABELS = {
    "off": "Off (view)",
    "frame": "Frame",
    "linear": "Linear",
    "circular": "Circular",
    "nagata3": "Nagata (3 points)",
    "nagata_normals": "Nagata (surface normals)",
    "edge": "Edge (STEP part)",
}
#: Picks each mode needs for a new path; one fewer when continuing from the path's end.
PICKS = {"frame": 3, "linear": 2, "circular": 3, "nagata3": 3, "nagata_normals": 2, "edge": 1}
#: An edge is picked when the click is this close to it [m].
EDGE_PICK = 0.01
#: What a click in the Edge mode makes: the edge nearest the click, a closed path round the
#: clicked face (trim, deburr), or the clicked face's concave edges (weld seams, tool on the bisector).
EDGE_PICKS = ("one edge", "face boundary", "concave edges of the face")
PROJECTIONS = ("none", "axis", "closest")

FRAME_RULES = (
    "Pick three points: **1** the origin, **2** a point on the +x axis (not at the origin), "
    "**3** a point in the +xOy half-plane (not on the x axis). z = x × (3 - 1), y = z × x."
)

#: Largest mesh upload [bytes].
MAX_UPLOAD = 50 * 1024 * 1024


class StudioError(CadpathError, ValueError):
    """An action the studio refuses; the message says why and what to do."""


@dataclass(frozen=True)
class Pick:
    """A picked surface point."""

    point: NDArray[np.float64]
    """World frame [m], shape (3,)."""
    normal: NDArray[np.float64]
    """Outward unit surface normal, shape (3,)."""
    part: str


@dataclass
class Derived:
    """Results derived from one path of one document version."""

    targets: Targets
    kinds: list[str]
    deviation: NDArray[np.float64]
    """Distance of each target from its intended curve [m], shape (N,)."""
    deviation_percent: NDArray[np.float64]
    """Radial deviation in % of the radius for arc and three-point Nagata targets, else 0."""
    chord: NDArray[np.float64]
    """Chord error at each target: the larger of the moves into and out of it [m], shape (N,)."""


def _free_name(names: set[str], prefix: str) -> str:
    """``prefix`` with the smallest number from 1 that makes a name not in ``names``."""
    i = 1
    while f"{prefix}{i}" in names:
        i += 1
    return f"{prefix}{i}"


@dataclass
class StudioState:
    """The studio document with history, picking and derived results."""

    project: Project
    recovery_path: FilePath | None = None
    mode: str = "off"
    selected_path: str | None = None
    step: float = 0.005
    spacing: str = "paper"
    orientation: str = "slerp"
    tolerance: float | None = None
    """Chord tolerance [m] for new segments; None: the step alone."""
    projection: str = "none"
    """Projection of new segments' targets onto the cell: "none", "axis" or "closest"."""
    edge_pick: str = "one edge"
    """What a click in the Edge mode makes: one of :data:`EDGE_PICKS`."""
    pending: list[Pick] = field(default_factory=list)
    history: list[str] = field(default_factory=list)
    future: list[str] = field(default_factory=list)
    listeners: list[Callable[[], None]] = field(default_factory=list)
    lock: threading.RLock = field(default_factory=threading.RLock)

    def __post_init__(self) -> None:
        self.process: dict[str, Any] = {}
        """Process angles for new segments (tool_x, lead_deg, tilt_deg, spin_deg)."""
        self.offered_recovery: FilePath | None = None
        """A recovery file of unsaved work waiting for the user's choice (never overwritten meanwhile)."""
        self.calibration_report = ""
        self.approach = 0.02
        """Approach / retract distance along the tool axis [m], drawn and used by the export."""
        self.last_export: Any = None
        """The last :class:`cadpath.export.ExportResult` (its executed poses are drawn)."""
        self.config: dict[str, int] = {}
        """Pinned IK configuration for the reachability check, e.g. {"elbow": 1}."""
        self.simulation: tuple[str, dict[str, Any]] | None = None
        self.optimization: tuple[str, Any] | None = None
        self.timing: tuple[str, Any] | None = None
        self.pins: dict[str, dict[int, float]] = {}
        """Tool angles [deg] pinned at targets, per path, for the rotation search."""
        self.base_search: tuple[str, Any] | None = None
        """The last base placement: (path name, :class:`cadpath.optimize.base.BaseResult`)."""
        """The last timing: (path name, :class:`cadpath.timing.CycleTime`)."""
        """The last tool-rotation search: (path, :class:`cadpath.optimize.RotationResult`)."""
        self._derived: dict[str, tuple[str, Derived]] = {}
        self._reach: dict[str, tuple[str, Any]] = {}
        self._robot: tuple[str, Any, Any] | None = None
        if self.selected_path is None and self.project.doc.paths:
            self.selected_path = self.project.doc.paths[0].name

    @classmethod
    def open(cls, path: str | FilePath, recovery_path: str | FilePath | None = None) -> StudioState:
        """Open a project; a recovery file newer than it is kept and offered (see :meth:`recovery`)."""
        from cadpath.project import clean_temporary_files

        project = Project.open(path)
        clean_temporary_files(project.folder)
        rec = FilePath(recovery_path) if recovery_path else FilePath(path).with_suffix(".recovery.json")
        state = cls(project, rec)
        state.offered_recovery = state._find_recovery()
        return state

    # -- recovery of unsaved work ----------------------------------------------------------

    def _find_recovery(self) -> FilePath | None:
        rec, proj = self.recovery_path, self.project.path
        if rec is None or not rec.is_file() or proj is None:
            return None
        try:
            newer = rec.stat().st_mtime > proj.stat().st_mtime
            differs = rec.read_text(encoding="utf-8") != dump_project(self.doc)
        except OSError:
            return None
        return rec if newer and differs else None

    def recovery_time(self) -> str:
        """When the offered recovery file was written (local time), or ""."""
        import datetime

        if self.offered_recovery is None:
            return ""
        stamp = datetime.datetime.fromtimestamp(self.offered_recovery.stat().st_mtime)
        return stamp.strftime("%Y-%m-%d %H:%M:%S")

    def resolve_recovery(self, restore: bool) -> None:
        """Restore the offered unsaved work (undoable) or discard it; edits wait for this choice."""
        with self.lock:
            rec = self.offered_recovery
            if rec is None:
                raise StudioError("there is no unsaved work to restore")
            if restore:
                from cadpath.project import read_project

                doc = read_project(rec)
                self._check_meshes(doc)
                self.offered_recovery = None
                self.commit(doc)
            else:
                self.offered_recovery = None
                rec.unlink(missing_ok=True)
        self._notify()

    def _check_meshes(self, doc: ProjectDoc) -> None:
        """Every mesh of ``doc`` resolves inside the project folder and loads (nothing changes)."""
        candidate = Project(doc, self.project.folder, self.project.path)
        try:
            candidate.cell()
        except CadpathError as err:
            raise StudioError(f"refused, the document is unchanged: {err}") from err

    @property
    def doc(self) -> ProjectDoc:
        return self.project.doc

    # -- document changes ------------------------------------------------------------------

    def _notify(self) -> None:
        for listener in list(self.listeners):
            listener()

    def commit(self, new_doc: ProjectDoc, *, select: str | None = None) -> None:
        """Replace the document after checking that every path still discretizes and autosaving it.

        All or nothing: a document that does not validate, or that cannot be autosaved, is not
        applied and the error says why.
        """
        with self.lock:
            if self.offered_recovery is not None:
                raise StudioError(
                    f"unsaved work from {self.recovery_time()} was found: restore or discard it first "
                    "(File tab), so that it is not overwritten"
                )
            checked = parse_project(new_doc.model_dump(mode="json"), "the edited project")
            # the loaded cell and the paths whose documents did not change are reused
            candidate = self.project.derive(checked)
            for p in checked.paths:
                if p.segments:
                    candidate.targets(p.name)
            self._autosave(checked)
            self.history.append(dump_project(self.doc))
            self.future.clear()
            self.project = candidate
            if select is not None:
                self.selected_path = select
            if self.selected_path not in {p.name for p in checked.paths}:
                self.selected_path = checked.paths[0].name if checked.paths else None
        self._notify()

    def _edit(self) -> ProjectDoc:
        return self.doc.model_copy(deep=True)

    def _restore(self, text: str) -> None:
        import json

        doc = parse_project(json.loads(text), "history")
        self._autosave(doc)
        self.project = self.project.derive(doc)
        if self.selected_path not in {p.name for p in doc.paths}:
            self.selected_path = doc.paths[0].name if doc.paths else None
        self.pending.clear()

    def undo(self) -> None:
        with self.lock:
            if not self.history:
                raise StudioError("nothing to undo")
            current = dump_project(self.doc)
            self._restore(self.history[-1])
            self.history.pop()
            self.future.append(current)
        self._notify()

    def redo(self) -> None:
        with self.lock:
            if not self.future:
                raise StudioError("nothing to redo")
            current = dump_project(self.doc)
            self._restore(self.future[-1])
            self.future.pop()
            self.history.append(current)
        self._notify()

    def _autosave(self, doc: ProjectDoc) -> None:
        if self.recovery_path is None:
            return
        try:
            write_atomic(self.recovery_path, dump_project(doc))
        except OSError as err:
            raise StudioError(
                f"the edit is not applied: the unsaved work cannot be kept in {self.recovery_path} ({err.strerror or err})"
            ) from err

    # -- paths -------------------------------------------------------------------------------

    def path_names(self) -> list[str]:
        return [p.name for p in self.doc.paths]

    def _path(self, doc: ProjectDoc, name: str | None) -> PathDoc:
        for p in doc.paths:
            if p.name == name:
                return p
        raise StudioError(f"no path named {name!r}; create one with 'New path'")

    def new_path(self, name: str | None = None) -> str:
        names = set(self.path_names())
        if name is None:
            name = _free_name(names, "path")
        if name in names:
            raise StudioError(f"a path named {name!r} exists already; choose another name")
        doc = self._edit()
        frame = doc.frames[0].name if doc.frames else None
        doc.paths.append(PathDoc(name=name, frame=frame, segments=[]))
        self.pending.clear()
        self.commit(doc, select=name)
        return name

    def rename_path(self, old: str, new: str) -> None:
        new = new.strip()
        if not new:
            raise StudioError("a path name cannot be empty")
        if new != old and new in self.path_names():
            raise StudioError(f"a path named {new!r} exists already")
        doc = self._edit()
        self._path(doc, old).name = new
        self.commit(doc, select=new)

    def delete_path(self, name: str) -> None:
        doc = self._edit()
        doc.paths = [p for p in doc.paths if p.name != name]
        self.commit(doc)

    def delete_last_segment(self, name: str) -> None:
        doc = self._edit()
        path = self._path(doc, name)
        if not path.segments:
            raise StudioError(f"path {name!r} has no segments")
        path.segments.pop()
        self.commit(doc)

    def select(self, name: str) -> None:
        self._path(self.doc, name)
        self.selected_path = name
        self.pending.clear()
        self._notify()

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
        limits = {"lead_deg": 90.0, "tilt_deg": 90.0, "spin_deg": 180.0}
        for key, value in (process or {}).items():
            if key == "tool_x":
                if value not in ("keys", "tangent"):
                    raise StudioError(f"tool x must be 'keys' or 'tangent', got {value!r}")
            elif key not in limits or not (np.isfinite(value) and abs(value) <= limits[key]):
                raise StudioError(f"{key} must be within +-{limits.get(key, 0):g} degrees, got {value!r}")
        if tolerance is not None and not (np.isfinite(tolerance) and 0.0 <= tolerance <= 1.0):
            raise StudioError(f"chord tolerance must be between 0 (none) and 1000 mm, got {tolerance * 1e3!r} mm")
        if step is not None and not (np.isfinite(step) and 0.0 < step <= 10.0):
            raise StudioError(f"step must be between 0 and 10 m, got {step!r}")
        if spacing is not None and spacing not in ("paper", "uniform"):
            raise StudioError(f"spacing must be 'paper' or 'uniform', got {spacing!r}")
        if orientation is not None and orientation not in ("slerp", "surface"):
            raise StudioError(f"orientation must be 'slerp' or 'surface', got {orientation!r}")
        if projection is not None and projection not in PROJECTIONS:
            raise StudioError(f"projection must be one of {', '.join(PROJECTIONS)}, got {projection!r}")
        if self.selected_path is not None:
            doc = self._edit()
            for seg in self._path(doc, self.selected_path).segments:
                if step is not None:
                    seg.step = float(step)
                if spacing is not None:
                    seg.spacing = spacing  # type: ignore[assignment]
                if orientation is not None:
                    seg.orientation = orientation  # type: ignore[assignment]
                if projection is not None:
                    seg.projection = projection  # type: ignore[assignment]
                if tolerance is not None:
                    seg.tolerance = float(tolerance) if tolerance > 0 else None
                for key, value in (process or {}).items():
                    setattr(seg, key, value)
            self.commit(doc)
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
        doc = self._edit()
        segs = self._path(doc, name).segments
        if not (0 <= segment < len(segs)) or not (0 <= index < len(segs[segment].points)):
            raise StudioError(f"path {name!r} has no key point {index} in segment {segment}")
        segs[segment].points[index] = p.tolist()
        last = len(segs[segment].points) - 1
        if index == last and segment + 1 < len(segs) and segs[segment + 1].points:  # not an edge's end
            segs[segment + 1].points[0] = p.tolist()
        if index == 0 and segment > 0 and segs[segment - 1].points:
            segs[segment - 1].points[-1] = p.tolist()
        normals = segs[segment].normals
        if normals is not None and index in (0, last):
            normals[0 if index == 0 else 1] = self.project.cell().surface_normals(p[None])[0].tolist()
        self.commit(doc)

    # -- picking -----------------------------------------------------------------------------

    def set_edge_pick(self, what: str) -> None:
        """What a click in the Edge mode makes (one of :data:`EDGE_PICKS`)."""
        if what not in EDGE_PICKS:
            raise StudioError(f"edge pick must be one of {', '.join(EDGE_PICKS)}, got {what!r}")
        self.edge_pick = what
        self._notify()

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise StudioError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode = mode
        self.pending.clear()
        self._notify()

    def picks_needed(self) -> int:
        """How many more picks the current mode needs."""
        if self.mode == "off":
            return 0
        need = PICKS[self.mode]
        if self.mode not in ("frame", "edge") and self._continues():
            need -= 1
        return need - len(self.pending)

    def _continues(self) -> bool:
        if self.selected_path is None:
            return False
        return bool(self._path(self.doc, self.selected_path).segments)

    def pick_ray(self, origin: Any, direction: Any) -> str:
        """Pick with a click ray (world frame); returns what happened, for the status line."""
        hit = self.project.cell().pick(origin, direction)
        if hit is None:
            raise StudioError("the click hit no part of the cell; click on a mesh")
        normal = self.project.cell().surface_normals(hit.point[None])[0]
        return self.pick(Pick(hit.point, normal, hit.part))

    def pick(self, pick: Pick) -> str:
        """Add a picked point in the current mode; completes the action when enough points are in."""
        with self.lock:
            if self.mode == "off":
                return f"picked {pick.part} at {np.round(pick.point * 1e3, 2).tolist()} mm (choose a mode to build)"
            if self.mode == "edge":
                return self._make_edge_segment(pick)
            self.pending.append(pick)
            if self.picks_needed() > 0:
                return f"{MODE_LABELS[self.mode]}: point {len(self.pending)} on {pick.part}; {self.picks_needed()} more"
            picks, self.pending = self.pending, []
            if self.mode == "frame":
                return self._make_frame(picks)
            return self._make_segment(picks)

    def _make_frame(self, picks: list[Pick]) -> str:
        pts = [p.point for p in picks]
        try:
            frame_from_points(*pts)
        except CadpathError as err:
            raise StudioError(f"frame refused: {err}") from err
        doc = self._edit()
        name = _free_name({f.name for f in doc.frames}, "wobj")
        doc.frames.append(FrameDoc(name=name, points=[p.tolist() for p in pts]))
        self.commit(doc)
        return f"frame {name} added"

    def _make_segment(self, picks: list[Pick]) -> str:
        if self.selected_path is None:
            self.new_path()
        doc = self._edit()
        path = self._path(doc, self.selected_path)
        points = [p.point for p in picks]
        normals = [p.normal for p in picks]
        if path.segments:
            start = self._path_end(path.name)
            points.insert(0, start)
            normals.insert(0, self.project.cell().surface_normals(start[None])[0])
        kind = {"linear": "linear", "circular": "arc", "nagata3": "nagata", "nagata_normals": "nagata"}[self.mode]
        quats = quaternions_from_matrices(
            rotations_from_approach(-np.array(normals), np.tile([1.0, 0.0, 0.0], (len(points), 1)))
        )
        seg = SegmentDoc(
            kind=kind,  # type: ignore[arg-type]
            points=[p.tolist() for p in points],
            normals=[n.tolist() for n in normals] if self.mode == "nagata_normals" else None,
            step=self.step,
            spacing=self.spacing,  # type: ignore[arg-type]
            orientations=[q.tolist() for q in quats],
            orientation=self.orientation,  # type: ignore[arg-type]
            tolerance=self.tolerance,
            projection=self.projection,  # type: ignore[arg-type]
            **self.process,
        )
        path.segments.append(seg)
        try:
            self.commit(doc)
        except CadpathError as err:
            raise StudioError(f"{MODE_LABELS[self.mode]} segment refused: {err}") from err
        return f"{MODE_LABELS[self.mode]} segment added to {path.name!r}"

    def _path_end(self, name: str) -> np.ndarray:
        """Where a path ends now (its last target), world frame [m]."""
        last = self._path(self.doc, name).segments[-1]
        if last.kind != "edge":
            return np.asarray(last.points[-1], dtype=np.float64)
        d = self.derived(name)
        assert d is not None  # the path has segments
        return np.asarray(d.targets.positions[-1])

    def _make_edge_segment(self, pick: Pick) -> str:
        """Follow the exact B-rep edge nearest the click; it continues the selected path."""
        from cadpath.cad.edges import JOIN

        steps = self.project.step_parts()
        if pick.part not in steps:
            raise StudioError(
                f"{pick.part!r} is a mesh: edges are picked on STEP parts ({', '.join(steps) or 'none in this cell'})"
            )
        brep = self.project.brep(pick.part)
        pose = self.project.part_pose(pick.part)
        local = (np.asarray(pick.point) - pose[:3, 3]) @ pose[:3, :3]
        import trimesh

        _, _, tri = trimesh.proximity.closest_point(brep.mesh, local[None])
        clicked_face = int(brep.face_of_triangle[int(tri[0])])
        if self.edge_pick != "one edge":
            return self._make_face_paths(pick.part, brep, clicked_face)
        found = brep.nearest_edge(local, within=EDGE_PICK)
        if found is None:
            raise StudioError(
                f"no edge of {pick.part!r} within {EDGE_PICK * 1e3:.0f} mm of the click; click nearer an edge"
            )
        index, _ = found
        edge = brep.edges[index]
        face = clicked_face if clicked_face in edge.faces else None
        if self.selected_path is None:
            self.new_path()
        name = self.selected_path
        assert name is not None
        reverse = False
        if self._path(self.doc, name).segments:
            end = self._path_end(name)
            ends = [np.asarray(pose[:3, :3] @ p + pose[:3, 3]) for p in (edge.start, edge.end)]
            gaps = [float(np.linalg.norm(end - p)) for p in ends]
            if min(gaps) > 1e3 * JOIN:
                raise StudioError(
                    f"edge {index} of {pick.part!r} does not start where {name!r} ends ({min(gaps) * 1e3:.1f} mm away); "
                    "pick an edge that touches the path's end, or start a new path"
                )
            reverse = gaps[1] < gaps[0]
        doc = self._edit()
        self._path(doc, name).segments.append(self._edge_doc(pick.part, index, face, reverse))
        try:
            self.commit(doc)
        except CadpathError as err:
            raise StudioError(f"edge segment refused: {err}") from err
        face_text = f"face {face}" if face is not None else "its planar face"
        return f"edge {index} ({edge.kind}, {edge.length * 1e3:.1f} mm) of {pick.part!r} added to {name!r}, tool on {face_text}"

    def _edge_doc(self, part: str, edge: int, face: int | str | None, reverse: bool) -> SegmentDoc:
        return SegmentDoc(
            kind="edge",
            part=part,
            edge=edge,
            face=face,  # type: ignore[arg-type]
            reverse=reverse,
            step=self.step,
            spacing=self.spacing,  # type: ignore[arg-type]
            tolerance=self.tolerance,
            **self.process,
        )

    def _make_face_paths(self, part: str, brep: Any, face: int) -> str:
        """New paths from the clicked face: round its boundary, or along its concave edges (one
        path per run of edges that meet)."""
        from cadpath.cad import CadError, concave_edges, face_boundary
        from cadpath.cad.edges import chain_directions

        runs: list[list[int]] = []
        choice: int | str
        if self.edge_pick == "face boundary":
            runs, choice = [face_boundary(brep, face)], face
        else:
            edges = concave_edges(brep, face)
            if not edges:
                raise StudioError(f"face {face} of {part!r} ({brep.faces[face].kind}) has no concave edges")
            choice = "bisector"
            for e in edges:  # group the edges that follow one another
                if runs:
                    try:
                        chain_directions(brep, [*runs[-1], e])
                    except CadError:
                        pass
                    else:
                        runs[-1].append(e)
                        continue
                runs.append([e])
        doc = self._edit()
        made = []
        for run in runs:
            name = _free_name({p.name for p in doc.paths}, f"face{face}_")
            segments = [
                self._edge_doc(part, e, choice, r) for e, r in zip(run, chain_directions(brep, run), strict=True)
            ]
            doc.paths.append(PathDoc(name=name, segments=segments))
            made.append(f"{name!r} ({len(run)} edge{'s' if len(run) != 1 else ''})")
        try:
            self.commit(doc, select=doc.paths[-1].name)
        except CadpathError as err:
            raise StudioError(f"paths from face {face} refused: {err}") from err
        what = "round the boundary of" if self.edge_pick == "face boundary" else "along the concave edges of"
        return f"{', '.join(made)} {what} face {face} of {part!r}"

    # -- derived results ---------------------------------------------------------------------

    def derived(self, name: str) -> Derived | None:
        """Targets and deviation of a path (None for a path without segments)."""
        doc = self._path(self.doc, name)
        if not doc.segments:
            return None
        key = doc.model_dump_json()
        cached = self._derived.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        targets = self.project.targets(name)
        path = self.project.build_path(name)
        dev = np.zeros(len(targets))
        pct = np.zeros(len(targets))
        kinds = []
        for i, seg in enumerate(path.segments):
            idx = np.flatnonzero(targets.segment == i)
            kinds.append("nagata (normals)" if seg.kind == "nagata" and len(seg.points) == 2 else seg.kind)
            d = segment_deviation(seg, targets.positions[idx])
            if d is None:  # a curve from surface normals stands for the surface: measure from it
                closest, _, _ = self.project.cell().closest(targets.positions[idx])
                d = np.linalg.norm(targets.positions[idx] - closest, axis=1)
            elif len(seg.points) == 3:
                pct[idx] = 100.0 * d / circle_from_points(*seg.points).radius
            dev[idx] = d
        chord = np.zeros(len(targets))
        if len(targets) > 1:
            err = targets.chord_error
            chord[:-1] = err
            chord[1:] = np.maximum(chord[1:], err)
        result = Derived(targets, kinds, dev, pct, chord)
        self._derived[name] = (key, result)
        return result

    def robot(self) -> tuple[Any, Any]:
        """The placed robot and its collision checker for the cell (cached on robot and cell)."""
        from cadpath.reach import CollisionChecker

        key = self.doc.robot.model_dump_json() + str([c.model_dump_json() for c in self.doc.cell])
        if self._robot is None or self._robot[0] != key:
            robot = self.project.robot()
            self._robot = (key, robot, CollisionChecker(robot, self.project.cell().world_meshes()))
        return self._robot[1], self._robot[2]

    def reach(self, name: str, *, compute: bool = True) -> Any:
        """The reachability report of a path (cached); None if not computed and ``compute`` is False."""
        from cadpath.reach import check_reachability

        d = self.derived(name)
        if d is None:
            return None
        key = (
            self._path(self.doc, name).model_dump_json()
            + self.doc.robot.model_dump_json()
            + str(sorted(self.config.items()))
        )
        cached = self._reach.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        if not compute:
            return None
        robot, checker = self.robot()
        report = check_reachability(robot, d.targets, cell=checker, config=self.config or None)
        self._reach[name] = (key, report)
        return report

    def stats(self, name: str) -> dict[str, float]:
        """Target count, min/mean/max step [m] and max deviation [m] of a path."""
        d = self.derived(name)
        if d is None:
            return {"targets": 0.0}
        steps = d.targets.steps
        return {
            "targets": float(len(d.targets)),
            "length": float(d.targets.s[-1]),
            "step_min": float(steps.min()) if len(steps) else 0.0,
            "step_mean": float(steps.mean()) if len(steps) else 0.0,
            "step_max": float(steps.max()) if len(steps) else 0.0,
            "deviation_max": float(np.max(np.abs(d.deviation))),
            "deviation_percent_max": float(np.max(np.abs(d.deviation_percent))),
        }

    # -- robot -------------------------------------------------------------------------------

    # -- timing ------------------------------------------------------------------------------

    def time_path(self, name: str, *, speed: float, accel: float) -> Any:
        """The cycle time of a path's program (approach, path, retract at the export's approach
        distance) under the robot's limits; kept in :attr:`timing`."""
        from cadpath.timing import TimingError, cycle_time

        if self.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets to time")
        robot, _ = self.robot()
        report = self.reach(name)
        try:
            result = cycle_time(
                robot, self.project.targets(name), speed=speed, accel=accel, approach=self.approach, report=report
            )
        except TimingError as err:
            raise StudioError(f"timing refused: {err}") from err
        self.timing = (name, result)
        return result

    def timed_joints(self, at: float) -> tuple[FloatArray, int]:
        """The joints of the last timing at time ``at`` [s] into the path (linear between
        targets) and the target passed last."""
        if self.timing is None:
            raise StudioError("time the path first")
        path = self.timing[1].path
        t = np.clip(float(at), 0.0, path.duration)
        k = int(np.clip(np.searchsorted(path.t, t, side="right") - 1, 0, len(path.t) - 1))
        if k + 1 >= len(path.t) or path.t[k + 1] <= path.t[k]:
            return np.asarray(path.q[k]), k
        f = (t - path.t[k]) / (path.t[k + 1] - path.t[k])
        return np.asarray(path.q[k] + f * (path.q[k + 1] - path.q[k])), k

    # -- optimisation ------------------------------------------------------------------------

    def optimize_rotation(self, name: str, *, range_deg: float = 180.0, step_deg: float = 5.0) -> Any:
        """Search the tool rotation about its own axis for a path (from its authored orientation);
        the result is kept in :attr:`optimization` until applied."""
        from cadpath.optimize import optimize_tool_rotation

        doc = self._edit()
        path = self._path(doc, name)
        path.tool_rotation = None
        authored = self.project.derive(doc).targets(name)
        robot, checker = self.robot()
        result = optimize_tool_rotation(
            robot,
            authored,
            range_deg=range_deg,
            step_deg=step_deg,
            cell=checker,
            options=None,
            pinned=self.pins.get(name) or None,
        )
        self.optimization = (name, result)
        return result

    def pin_angle(self, name: str, target: int, angle_deg: float) -> None:
        """Fix the tool angle at a target for the next rotation searches of the path."""
        n = len(self.project.targets(name))
        if not 0 <= int(target) < n:
            raise StudioError(f"path {name!r} has targets 0 to {n - 1}, got {target}")
        if not (np.isfinite(angle_deg) and abs(angle_deg) <= 180.0):
            raise StudioError(f"a pinned angle must be within +-180 deg, got {angle_deg!r}")
        self.pins.setdefault(name, {})[int(target)] = float(angle_deg)

    def place_base(self, name: str, *, x: Any, y: Any, yaw_deg: Any = (-180.0, 180.0)) -> Any:
        """Search the robot's base placement (z up, at the current height) for a path over the
        region ``x``, ``y`` [m] and ``yaw_deg``; the result is kept in :attr:`base_search` until
        applied."""
        from cadpath.errors import GeometryError
        from cadpath.optimize import optimize_base

        if self.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets")
        robot, checker = self.robot()
        try:
            result = optimize_base(robot, self.project.targets(name), x=x, y=y, yaw_deg=yaw_deg, cell=checker)
        except GeometryError as err:
            raise StudioError(f"base placement refused: {err}") from err
        self.base_search = (name, result)
        return result

    def apply_base(self) -> None:
        """Move the robot to the last base placement's result (undoable)."""
        if self.base_search is None:
            raise StudioError("run the base placement first")
        self.set_robot(base=self.base_search[1].base)

    def apply_rotation(self) -> None:
        """Store the last optimisation's angles in its path (undoable)."""
        from cadpath.optimize import rotation_keys

        if self.optimization is None:
            raise StudioError("run the optimisation first")
        name, result = self.optimization
        doc = self._edit()
        self._path(doc, name).tool_rotation = rotation_keys(result.targets.s, result.angles_deg)
        self.commit(doc)

    def set_robot(self, *, model: str | None = None, base: Any = None, tcp: Any = None) -> None:
        doc = self._edit()
        if model is not None:
            doc.robot.model = model  # type: ignore[assignment]
        if base is not None:
            doc.robot.base = np.asarray(base, dtype=np.float64).tolist()
        if tcp is not None:
            doc.robot.tcp = np.asarray(tcp, dtype=np.float64).tolist()
        same = doc.robot.model == self.doc.robot.model and np.allclose(doc.robot.base, self.doc.robot.base, atol=1e-8)
        if same and np.allclose(doc.robot.tcp, self.doc.robot.tcp, atol=1e-8):
            return  # nothing changes (a field showing the document's value again): no undo step
        try:
            self.commit(doc)
        except CadpathError as err:
            raise StudioError(f"robot change refused: {err}") from err

    # -- force-control simulation ---------------------------------------------------------------

    def simulate(
        self, name: str, settings: Any = None, gains: Any = None, controller: str = "fuzzy-pi"
    ) -> dict[str, Any]:
        """The uncontrolled run and the controlled one along a path: ``{"none": run, controller: run}``."""
        from cadpath.control.contact import simulate

        d = self.derived(name)
        if d is None:
            raise StudioError(f"path {name!r} has no targets to simulate")
        if controller not in ("pi", "fuzzy-pi"):
            raise StudioError(f"the controlled run uses 'pi' or 'fuzzy-pi', got {controller!r}")
        length = float(d.targets.s[-1])
        runs = {c: simulate(length, c, settings, gains, target_s=d.targets.s) for c in ("none", controller)}
        self.simulation = (name, runs)
        return runs

    def replay_state(
        self, name: str, run: Any, k: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
        """Where the tool is at sample k of a run: TCP position (3,), tool z (3,), joints (6,) or None.

        The tool sits on the path at the sample's target index, moved by the correction u along
        its axis; the robot's joints are interpolated between the targets' solutions.
        """
        d = self.derived(name)
        if d is None:
            raise StudioError(f"path {name!r} has no targets")
        t = d.targets
        x = float(np.clip(run.discrete_time[k], 0, len(t) - 1))
        i = min(int(x), len(t) - 2) if len(t) > 1 else 0
        f = x - i if len(t) > 1 else 0.0
        j = min(i + 1, len(t) - 1)
        pos = (1 - f) * t.positions[i] + f * t.positions[j]
        z = (1 - f) * t.poses[i, :3, 2] + f * t.poses[j, :3, 2]
        z = z / np.linalg.norm(z)
        pos = pos + z * float(run.u[k])
        report = self.reach(name, compute=False)
        q = None if report is None else (1 - f) * report.q[i] + f * report.q[j]
        return pos, z, q

    # -- export ------------------------------------------------------------------------------

    def set_config(self, shoulder: int = 0, wrist: int = 0, elbow: int = 0) -> None:
        """Pin IK configuration signs (+1 or -1; 0 leaves that choice free) and recheck."""
        for label, value in (("shoulder", shoulder), ("wrist", wrist), ("elbow", elbow)):
            if value not in (-1, 0, 1):
                raise StudioError(f"{label} must be +1, -1 or 0 (free), got {value!r}")
        self.config = {k: v for k, v in (("shoulder", shoulder), ("wrist", wrist), ("elbow", elbow)) if v}
        self._notify()

    def export_files(self, options: Any) -> list[tuple[str, str]]:
        """The files of a path exported as :class:`cadpath.export.ExportOptions` ask (two for KRL).

        The same use case as ``cadpath export``: approach, path and retract are checked as the
        program moves them (in the calibrated frame when taught points are given) with the
        studio's pinned configuration and collision checker.
        """
        from cadpath.export import export_path
        from cadpath.reach import check_reachability

        name = options.path
        if name is None or self.derived(name) is None:
            raise StudioError(f"path {name!r} has no targets to export")
        robot, checker = self.robot()

        def check(poses: Any, with_cell: bool) -> Any:
            return check_reachability(robot, poses, cell=checker if with_cell else None, config=self.config or None)

        result = export_path(self.project, options, check=check)
        self.calibration_report = "" if result.calibration is None else result.calibration.report()
        self.last_export = result
        return list(result.files)

    # -- files -------------------------------------------------------------------------------

    def save(self, path: str | FilePath | None = None) -> FilePath:
        target = FilePath(path) if path else self.project.path
        if target is None:
            raise StudioError("this project has no file yet (it came from an upload): type a file name and use Save as")
        if target.suffix != ".json":
            raise StudioError(f"a project file ends in .json, got {target.name!r}")
        target = target if target.is_absolute() else self.project.folder / target
        if target.resolve().parent != self.project.folder.resolve():
            raise StudioError("save the project beside its meshes, in the project folder")
        if self.offered_recovery is not None:
            raise StudioError("restore or discard the unsaved work found at start first (File tab)")
        self.project.save(target)
        if self.recovery_path is not None:
            self.recovery_path.unlink(missing_ok=True)
        return target

    def project_json(self) -> str:
        return dump_project(self.doc)

    def load_json(self, text: str, source: str = "uploaded project") -> None:
        """Replace the document by a project given as JSON text (undoable)."""
        from cadpath.project.document import decode_json

        doc = parse_project(decode_json(text, source), source)
        self._check_meshes(doc)
        with self.lock:
            self.commit(doc)
            # a project opened from elsewhere is saved only under a name the user confirms
            self.project.path = None

    def add_mesh(self, filename: str, content: bytes, units: str = "m") -> str:
        """Add an uploaded mesh file to the cell (saved into the project's meshes folder)."""
        name = FilePath(filename).name
        suffix = FilePath(name).suffix.lower()
        if suffix not in MESH_FORMATS:
            raise StudioError(f"{name}: uploads must be one of {', '.join(MESH_FORMATS)}")
        if len(content) > MAX_UPLOAD:
            raise StudioError(
                f"{name}: {len(content) / 1e6:.1f} MB is over the upload limit of {MAX_UPLOAD / 1e6:.0f} MB"
            )
        if not content:
            raise StudioError(f"{name}: the file is empty")
        folder = self.project.folder / "meshes"
        folder.mkdir(exist_ok=True)
        stem = FilePath(name).stem.replace(" ", "_") or "part"
        part = stem
        i = 2
        while part in {c.name for c in self.doc.cell} or (folder / f"{part}{suffix}").exists():
            part = f"{stem}_{i}"
            i += 1
        target = folder / f"{part}{suffix}"
        tmp = folder / f".{part}{suffix}.upload"
        tmp.write_bytes(content)
        try:
            mesh: trimesh.Trimesh = load_mesh(tmp.rename(target), units)
        except CellError as err:
            target.unlink(missing_ok=True)
            raise StudioError(str(err).replace(target.name, name)) from err
        doc = self._edit()
        doc.cell.append(CellPartDoc(name=part, mesh=f"meshes/{target.name}", units=units))  # type: ignore[arg-type]
        del mesh
        try:
            self.commit(doc)
        except CadpathError:
            target.unlink(missing_ok=True)
            raise
        return part
