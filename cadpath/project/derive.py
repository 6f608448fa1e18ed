"""From a project document to library objects: cell, robot, frames, paths and targets."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from cadpath.cell import Cell, Part, load_mesh, meshes
from cadpath.checks import FloatArray
from cadpath.errors import CadpathError
from cadpath.path.edge import EdgeSegment
from cadpath.path.frames import frame_from_points, invert_pose
from cadpath.path.kinds import SEGMENT_KINDS
from cadpath.path.orientation import rotations_from_approach
from cadpath.path.segments import Segment
from cadpath.path.targets import Path, Piece, Targets, join_pieces, piece_of, with_process_angles
from cadpath.project.document import ProjectError, read_project, resolve_mesh, save_project
from cadpath.project.schema import PathDoc, ProjectDoc, SegmentDoc, content_keys, segments_digest


def segment_from_doc(seg: SegmentDoc) -> Segment:
    """The library segment of a segment document (:meth:`Segment.from_doc` of its kind); an edge
    segment needs its part, so it is built through :meth:`Project.build_path`."""
    made = SEGMENT_KINDS[seg.kind].from_doc(seg)
    if not isinstance(made, Segment):
        raise ProjectError("an edge segment needs its part: build it through Project.build_path")
    return made


@dataclass(eq=False)
class Project:
    """A project document with the folder it lives in (mesh paths are relative to it)."""

    doc: ProjectDoc
    folder: FilePath
    path: FilePath | None = None
    _cell: Cell | None = field(default=None, repr=False)
    _targets: dict[str, Targets] = field(default_factory=dict, repr=False)
    """World targets keyed on the path document's JSON (valid while the cell is the same)."""
    _breps: dict[str, Any] = field(default_factory=dict, repr=False)
    """B-rep parts of the cell's STEP files, by part name."""
    _paths: dict[str, tuple[Path, list[int]]] = field(default_factory=dict, repr=False)
    """Library paths (and each segment's document segment) keyed on the path document's JSON."""
    _checked: tuple[str, Any, Any] | None = field(default=None, repr=False)
    """(robot document JSON, the placed robot, its collision checker for this cell)."""
    _pieces: dict[str, list[list[Any]]] = field(default_factory=dict, repr=False)
    """Per segment document's JSON: its library segments and their oriented pieces (None until
    needed), ``[[segment, piece], ...]``; an edit of one segment of a long path builds only it."""

    def derive(self, doc: ProjectDoc) -> Project:
        """A project for an edited document in the same folder, reusing the loaded cell and the
        targets of unchanged paths when the cell is unchanged."""
        same_cell = doc.cell == self.doc.cell
        return Project(
            doc,
            self.folder,
            self.path,
            self._cell if same_cell else None,
            dict(self._targets) if same_cell else {},
            dict(self._breps) if same_cell else {},
            dict(self._paths) if same_cell else {},
            self._checked if same_cell else None,
            self._pieces if same_cell else {},  # shared: keyed on content, valid in the same cell
        )

    @classmethod
    def open(cls, path: str | FilePath) -> Project:
        """Read and validate a project file."""
        p = FilePath(path)
        return cls(read_project(p), p.resolve().parent, p.resolve())

    def save(self, path: str | FilePath | None = None) -> None:
        """Save atomically, to ``path`` or where the project was opened from."""
        target = FilePath(path) if path is not None else self.path
        if target is None:
            raise ProjectError("this project has no file yet; give a path to save it to")
        save_project(self.doc, target)
        self.path = target.resolve()

    # -- cell and robot ------------------------------------------------------------------------

    def cell(self) -> Cell:
        """The cell's parts loaded in metres and placed (loaded once, then cached)."""
        if self._cell is None:
            parts = []
            for i, part in enumerate(self.doc.cell):
                try:
                    mesh = load_mesh(resolve_mesh(self.folder, part.mesh), part.units)
                except CadpathError as err:
                    raise ProjectError(f"cell[{i}] ({part.name!r}): {err}") from err
                parts.append(Part(part.name, mesh, np.asarray(part.pose, dtype=np.float64)))
                total = sum(len(p.mesh.faces) for p in parts)
                if total > meshes.MAX_FACES:
                    raise ProjectError(
                        f"cell[{i}] ({part.name!r}): the cell would hold {total:,} triangles, more than the limit "
                        f"of {meshes.MAX_FACES:,}; simplify the meshes"
                    )
            self._cell = Cell(parts)
        return self._cell

    def brep(self, name: str) -> Any:
        """The exact B-rep (:class:`cadpath.cad.BRepPart`) of a cell part read from a STEP file."""
        if name in self._breps:
            return self._breps[name]
        from cadpath.cad import CadError, read_step

        parts = {c.name: c for c in self.doc.cell}
        if name not in parts:
            raise ProjectError(f"no cell part named {name!r}; parts: {', '.join(parts) or 'none'}")
        file = resolve_mesh(self.folder, parts[name].mesh)
        steps = self.step_parts()
        if name not in steps:
            raise ProjectError(
                f"cell part {name!r} is a mesh ({file.name}), not a STEP part; its edges are not exact. "
                f"STEP parts: {', '.join(steps) or 'none'}"
            )
        try:
            self._breps[name] = read_step(file, name=name)
        except CadError as err:
            raise ProjectError(f"cell part {name!r}: {err}") from err
        return self._breps[name]

    def step_parts(self) -> list[str]:
        """Names of the cell parts read from STEP files (those with exact edges)."""
        from cadpath.cell.meshes import STEP_FORMATS

        return [c.name for c in self.doc.cell if FilePath(c.mesh).suffix.lower() in STEP_FORMATS]

    def part_pose(self, name: str) -> FloatArray:
        """``T_world_part`` of a named cell part."""
        for c in self.doc.cell:
            if c.name == name:
                return np.asarray(c.pose, dtype=np.float64)
        raise ProjectError(f"no cell part named {name!r}")

    def robot(self) -> Any:
        """The placed robot (:class:`cadpath.robot.Robot`)."""
        from cadpath.robot import load_robot

        r = self.doc.robot
        return load_robot(r.model, base=np.asarray(r.base), tcp=np.asarray(r.tcp))

    def checker(self) -> tuple[Any, Any]:
        """The placed robot and its :class:`~cadpath.reach.CollisionChecker` for the cell, built
        once per robot and cell (kept by :meth:`derive` while the cell is the same)."""
        from cadpath.reach import CollisionChecker

        key = self.doc.robot.model_dump_json()
        if self._checked is None or self._checked[0] != key:
            robot = self.robot()
            self._checked = (key, robot, CollisionChecker(robot, self.cell().world_meshes()))
        return self._checked[1], self._checked[2]

    def frame_pose(self, name: str | None) -> FloatArray:
        """``T_world_frame`` of a named work frame (eq. 1); the world frame for None."""
        if name is None:
            return np.eye(4)
        for f in self.doc.frames:
            if f.name == name:
                return frame_from_points(*f.points)
        raise ProjectError(f"no frame named {name!r}; frames: {', '.join(f.name for f in self.doc.frames) or 'none'}")

    # -- paths and targets ---------------------------------------------------------------------

    def path_doc(self, name: str) -> PathDoc:
        """The path document of a named path."""
        for p in self.doc.paths:
            if p.name == name:
                return p
        raise ProjectError(f"no path named {name!r}; paths: {', '.join(p.name for p in self.doc.paths) or 'none'}")

    def build_path(self, name: str) -> Path:
        """The library :class:`~cadpath.path.targets.Path` of a named path (an edge segment of the
        document becomes the several library segments that follow its edge)."""
        return self._build(name)[0]

    def segment_owner(self, name: str) -> list[int]:
        """For each library segment of :meth:`build_path`, the index of its document segment."""
        return self._build(name)[1]

    def _segment_keys(self, doc: PathDoc) -> list[str]:
        return content_keys(doc.segments)

    def _build(self, name: str, keys: list[str] | None = None, digest: str | None = None) -> tuple[Path, list[int]]:
        doc = self.path_doc(name)
        key = doc.name + "\n" + (segments_digest(doc.segments) if digest is None else digest)
        if key not in self._paths:
            if len(self._paths) > 64:
                self._paths.clear()
            self._paths[key] = self._build_doc(doc, self._segment_keys(doc) if keys is None else keys)
        return self._paths[key]

    #: Segment documents whose library segments and pieces are kept (beyond it all are forgotten).
    MAX_PIECES = 50_000

    def _made(self, seg: SegmentDoc, key: str) -> list[list[Any]]:
        """The library segments of a segment document with their pieces, built once per content."""
        found = self._pieces.get(key)
        if found is None:
            if len(self._pieces) >= self.MAX_PIECES:
                self._pieces.clear()
            found = [[made, None] for made in SEGMENT_KINDS[seg.kind].from_doc(seg).expand(self)]
            self._pieces[key] = found
        return found

    def _build_doc(self, doc: PathDoc, keys: list[str] | None = None) -> tuple[Path, list[int]]:
        name = doc.name
        keys = self._segment_keys(doc) if keys is None else keys
        segments: list[Segment] = []
        owner: list[int] = []
        for i, (s, key) in enumerate(zip(doc.segments, keys, strict=True)):
            try:
                made = [m for m, _ in self._made(s, key)]
            except CadpathError as err:
                raise ProjectError(f"path {name!r}: segment {i}: {err}") from err
            segments.extend(made)
            owner.extend([i] * len(made))
        try:
            return Path(segments, name=doc.name), owner
        except CadpathError as err:
            raise ProjectError(f"path {name!r}: {err}") from err

    def edge_pieces(self, edge: EdgeSegment) -> list[Segment]:
        """The library segments following an edge segment's B-rep edge, placed in the cell
        (:class:`cadpath.path.edge.EdgeSource`)."""
        from cadpath.cad import edge_segments

        return edge_segments(
            self.brep(edge.part),
            edge.edge,
            step=edge.step,
            tolerance=edge.tolerance,
            face=edge.face,
            reverse=edge.reverse,
            spacing=edge.spacing,
            u_range=edge.u_range,
            pose=self.part_pose(edge.part),
        )

    def targets(self, name: str) -> Targets:
        """World targets of a named path, with ``"orientation": "surface"`` segments applied."""
        doc = self.path_doc(name)
        digest = segments_digest(doc.segments)
        key = doc.model_dump_json(exclude={"segments"}) + digest
        if key in self._targets:
            return self._targets[key]
        seg_keys = self._segment_keys(doc)
        path, owner = self._build(name, seg_keys, digest)
        try:
            targets = join_pieces(self._path_pieces(doc, seg_keys), name)
            surface = [k for k, i in enumerate(owner) if doc.segments[i].orientation == "surface"]
            if surface:
                targets = surface_oriented(targets, surface, self.cell())
            for mode in ("axis", "closest"):
                chosen = [k for k, i in enumerate(owner) if doc.segments[i].projection == mode]
                if chosen:
                    targets = projected(targets, chosen, self.cell(), mode, owner)
            targets = with_process_angles(targets, path)
            if doc.tool_rotation:
                from cadpath.path.poses import rotate_about_tool_z

                keys = np.asarray(doc.tool_rotation, dtype=np.float64)
                angles = np.radians(np.interp(targets.s, keys[:, 0], keys[:, 1]))
                rotated = rotate_about_tool_z(np.asarray(targets.poses), angles)
                rotated.flags.writeable = False
                targets = Targets(rotated, targets.s, targets.segment, targets.chord)
        except CadpathError as err:
            raise ProjectError(f"path {name!r}: {err}") from err
        if len(self._targets) > 64:
            self._targets.clear()
        self._targets[key] = targets
        return targets

    def _path_pieces(self, doc: PathDoc, keys: list[str]) -> list[Piece]:
        """Every library segment's piece, oriented once per segment content."""
        out: list[Piece] = []
        for s, key in zip(doc.segments, keys, strict=True):
            for entry in self._made(s, key):
                if entry[1] is None:
                    entry[1] = piece_of(entry[0])
                out.append(entry[1])
        return out

    def targets_in_frame(self, name: str) -> tuple[Targets, FloatArray]:
        """Targets of a path expressed in its work frame (eqs 2-3), and ``T_world_frame``."""
        world = self.targets(name)
        frame = self.frame_pose(self.path_doc(name).frame)
        poses = invert_pose(frame) @ world.poses
        return Targets(poses, world.s, world.segment, world.chord), frame


def surface_oriented(targets: Targets, segments: list[int], cell: Cell) -> Targets:
    """Replace the orientation of the given segments' targets: tool z along the inward surface normal.

    The tool x axis stays as the key orientations give it (Slerp), projected onto the plane normal
    to the new tool z, so the tool does not spin about its axis at the segment's ends.
    """
    idx = np.flatnonzero(np.isin(targets.segment, segments))
    if idx.size == 0:
        return targets
    # the surface along each target's tool axis (one batch of rays), the closest point where it misses
    _, normals = cell.surface_along(targets.positions[idx], targets.poses[idx, :3, 2])
    poses = targets.poses.copy()
    poses[idx, :3, :3] = rotations_from_approach(-normals, targets.poses[idx, :3, 0])
    poses.flags.writeable = False
    return Targets(poses, targets.s, targets.segment, targets.chord)


#: Farthest a target is moved onto the surface by a projection [m].
MAX_PROJECTION = 0.05


def projected(targets: Targets, segments: list[int], cell: Cell, mode: str, owner: list[int] | None = None) -> Targets:
    """Targets of the given segments moved onto the cell's surface, the tool axis along the
    inward surface normal there and tool x kept as near as it was.

    ``mode`` "axis": along the tool axis (the nearer hit ahead of or behind the target);
    "closest": to the closest surface point. Like a curve-follow projection "along the normal
    with the normals recalculated".

    Raises:
        CadpathError: a target whose tool axis misses the cell within :data:`MAX_PROJECTION`
            (its index and segment named).
    """
    idx = np.flatnonzero(np.isin(targets.segment, segments))
    if idx.size == 0:
        return targets
    pts = targets.positions[idx]
    if mode == "closest":
        hits, normals, _ = cell.closest(pts)
    else:
        # the nearer hit ahead of or behind the target along its tool axis, one batch of rays
        hits, normals, found = cell.along_axis(pts, targets.poses[idx, :3, 2], MAX_PROJECTION)
        far = np.flatnonzero(~found)
        if far.size:
            k = int(idx[far[0]])
            seg = int(targets.segment[k]) if owner is None else owner[int(targets.segment[k])]
            raise CadpathError(
                f"target {k} (segment {seg}): the tool axis meets no part of the cell within "
                f"{MAX_PROJECTION * 1e3:.0f} mm ({far.size} such target{'s' if far.size != 1 else ''}); "
                "use projection 'closest' or 'none'"
            )
    poses = targets.poses.copy()
    poses[idx, :3, 3] = hits
    poses[idx, :3, :3] = rotations_from_approach(-normals, targets.poses[idx, :3, 0])
    poses.flags.writeable = False
    return Targets(poses, targets.s, targets.segment, targets.chord)
