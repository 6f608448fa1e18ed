"""The build tools: picking points on the cell to make frames and segments.

Each browser tab (an *owner*) has its own pick sequence, so one tab's click never finishes
another's segment. Each pick is checked when it is made (too close to an earlier one, on a line
where a circle or frame needs three points off it), with the reason in millimetres and degrees;
a refused pick is dropped and the earlier picks stay.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.errors import CadpathError
from cadpath.path.kinds import BY_MODE, KINDS, SEGMENT_KINDS
from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.project.schema import FrameDoc, PathDoc, SegmentDoc

from .history import DocumentState, StudioError, free_name, path_in
from .results import Results
from .station import Station

MODES = ("off", "frame", *(k.mode for k in KINDS))
MODE_LABELS = {"off": "Off (view)", "frame": "Frame", **{k.mode: k.label for k in KINDS}}
#: Picks each mode needs for a new path; one fewer when continuing from the path's end.
PICKS = {"frame": 3, **{k.mode: k.key_points for k in KINDS}}
#: An edge is picked when the click is this close to it [m].
EDGE_PICK = 0.01
#: What a click in the Edge mode makes: the edge nearest the click, a closed path round the
#: clicked face (trim, deburr), or the clicked face's concave edges (weld seams, tool on the bisector).
EDGE_PICKS = ("one edge", "face boundary", "concave edges of the face")
#: Picks closer than this to an earlier one are refused [m] (a double click, not a point).
MIN_GAP = 1e-4
#: Three points closer than this to a line make a fragile frame or arc: a warning [deg].
COLLINEAR_WARNING = 20.0
#: A pick whose surface normal turns more than this from the previous pick's (or the path end's)
#: is likely on another face (a side face): a warning [deg].
NORMAL_WARNING = 45.0
#: A first pick whose normal is further than this from straight up turns the tool towards
#: horizontal: a warning [deg].
STEEP_WARNING = 60.0

FRAME_RULES = (
    "Pick three points: **1** the origin, **2** a point on the +x axis (not at the origin), "
    "**3** a point in the +xOy half-plane (not on the x axis). z = x × (3 - 1), y = z × x."
)


@dataclass(frozen=True)
class Pick:
    """A picked surface point."""

    point: NDArray[np.float64]
    """World frame [m], shape (3,)."""
    normal: NDArray[np.float64]
    """Outward unit surface normal, shape (3,)."""
    part: str


def off_line_deg(a: Any, b: Any, c: Any) -> float:
    """How far three points are from lying on one line [deg]: the angle at ``a`` between the
    directions to ``b`` and ``c``, folded to 0-90 (0: on a line)."""
    u, v = np.asarray(b, dtype=np.float64) - a, np.asarray(c, dtype=np.float64) - a
    cos = float(np.dot(u, v) / max(np.linalg.norm(u) * np.linalg.norm(v), 1e-300))
    angle = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return min(angle, 180.0 - angle)


class Picking:
    """The build tools: each tab's picks in progress and what they make (frames, segments, paths
    from CAD edges), committed through the document."""

    edge_pick: str

    def __init__(self, document: DocumentState, results: Results, station: Station) -> None:
        self.document, self.results, self.station = document, results, station
        self.edge_pick = "one edge"
        self.picks: dict[str, list[Pick]] = {}
        """Picks in progress, per owner (a browser tab's id; "" for the library)."""
        self.pick_warning = ""
        """A warning about the last pick (e.g. a frame from nearly collinear points), or ""."""
        document.tab_resets.append(self.clear_picks)

    @property
    def mode(self) -> str:
        """The acting tab's build mode (each tab has its own, see :mod:`.tabs`)."""
        return self.document.session(self.document.acting).mode

    @property
    def reteach(self) -> str | None:
        """A frame whose three points the acting tab's next frame picks replace (Station: Re-teach)."""
        return self.document.session(self.document.acting).reteach

    @reteach.setter
    def reteach(self, name: str | None) -> None:
        self.document.session(self.document.acting).reteach = name

    @property
    def pending(self) -> list[Pick]:
        """The library owner's picks in progress."""
        return self.picks.setdefault("", [])

    def clear_picks(self, owner: str | None = None) -> None:
        """Forget the picks in progress of tab ``owner`` (None: every tab's)."""
        if owner is None:
            self.picks.clear()
        else:
            self.picks.pop(owner, None)

    def set_edge_pick(self, what: str) -> None:
        """What a click in the Edge mode makes (one of :data:`EDGE_PICKS`)."""
        if what not in EDGE_PICKS:
            raise StudioError(f"edge pick must be one of {', '.join(EDGE_PICKS)}, got {what!r}")
        self.edge_pick = what
        self.document.notify()

    def set_mode(self, mode: str, *, reteach: str | None = None) -> None:
        """Choose the build mode (one of :data:`MODES`); picks in progress are dropped."""
        if mode not in MODES:
            raise StudioError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if reteach is not None and reteach not in {f.name for f in self.document.project.doc.frames}:
            raise StudioError(f"no frame named {reteach!r} to re-teach")
        session = self.document.session(self.document.acting)
        session.mode = mode
        session.reteach = reteach if mode == "frame" else None
        self.picks.pop(self.document.acting, None)  # only this tab's picks: another tab's stay
        self.pick_warning = ""
        self.document.notify()

    def picks_needed(self, owner: str = "") -> int:
        """How many more picks the current mode needs from ``owner``."""
        if self.mode == "off":
            return 0
        need = PICKS[self.mode]
        if self.mode not in ("frame", "edge") and self.continues():
            need -= 1
        return need - len(self.picks.get(owner, []))

    def continues(self) -> bool:
        name = self.document.build_path()
        if name is None:
            return False
        return bool(self.document.path(name).segments)

    def pick_ray(self, origin: Any, direction: Any, owner: str = "") -> str:
        """Pick with a click ray (world frame); returns what happened, for the status line."""
        hit = self.document.project.cell().pick(origin, direction)
        if hit is None:
            raise StudioError("the click hit no part of the cell; click on a mesh")
        normal = self.document.project.cell().surface_normals(hit.point[None])[0]
        return self.pick(Pick(hit.point, normal, hit.part), owner)

    def pick(self, pick: Pick, owner: str = "") -> str:
        """Add a picked point in the current mode; completes the action when enough points are in."""
        self.pick_warning = ""
        if self.mode == "off":
            return f"picked {pick.part} at {np.round(pick.point * 1e3, 2).tolist()} mm (choose a mode to build)"
        if self.mode == "edge":
            return self._make_edge_segment(pick)
        mine = self.picks.setdefault(owner, [])
        self._check_pick(mine, pick)
        mine.append(pick)
        if self.picks_needed(owner) > 0:
            more = self.picks_needed(owner)
            return f"{MODE_LABELS[self.mode]}: point {len(mine)} on {pick.part}; {more} more"
        done = self.picks.pop(owner)
        if self.mode == "frame":
            return self._make_frame(done)
        return self._make_segment(done)

    def _check_pick(self, earlier: list[Pick], pick: Pick) -> None:
        """Refuse a pick that cannot make the mode's geometry with the earlier ones (mm, deg);
        warn when three points are nearly on a line."""
        cont = self.mode != "frame" and self.continues()
        points = ([self._path_end(self.document.build_path() or "")] if cont else []) + [p.point for p in earlier]
        names = (["the path's end"] if cont else []) + [f"point {i + 1}" for i in range(len(earlier))]
        self._check_normal(earlier, pick, cont)
        n = len(points) + 1
        for name, p in zip(names, points, strict=True):
            gap = float(np.linalg.norm(pick.point - p))
            if gap < MIN_GAP:
                raise StudioError(
                    f"point {len(earlier) + 1} is {gap * 1e3:.3f} mm from {name}; picks must be at least "
                    f"{MIN_GAP * 1e3:g} mm apart (click elsewhere)"
                )
        on_circle = self.mode != "frame" and SEGMENT_KINDS[BY_MODE[self.mode].kind].circle_points == n
        if not (self.mode == "frame" and n == 3) and not on_circle:
            return
        angle = off_line_deg(points[0], points[1], pick.point)
        what = "frame" if self.mode == "frame" else "circle"
        try:
            if self.mode == "frame":
                from cadpath.path.frames import frame_from_points

                frame_from_points(points[0], points[1], pick.point)
            else:
                from cadpath.path.circle import circle_from_points

                circle_from_points(points[0], points[1], pick.point)
        except CadpathError:
            raise StudioError(
                f"point 3 is {angle:.2f} deg from the line through the first two points: no {what} "
                "(click off that line)"
            ) from None
        if angle < COLLINEAR_WARNING:
            self.pick_warning = (self.pick_warning + "; " if self.pick_warning else "") + (
                f"the three points are only {angle:.1f} deg from a line (under {COLLINEAR_WARNING:.0f} deg): "
                f"the {what} turns a lot with a small pick error; pick point 3 farther from the line"
            )

    def _check_normal(self, earlier: list[Pick], pick: Pick, cont: bool) -> None:
        """Warn when a pick's surface turns away from the previous one's (another face), or when
        the first pick of a segment tilts the tool far from vertical (a side face)."""
        if self.mode == "frame":
            return
        if earlier:
            before, what = earlier[-1].normal, f"point {len(earlier)}'s"
        elif cont:
            end = self._path_end(self.document.build_path() or "")
            before, what = self.document.project.cell().surface_normals(end[None])[0], "the path end's"
        else:
            up = float(np.degrees(np.arccos(np.clip(pick.normal[2], -1.0, 1.0))))
            if up > STEEP_WARNING:
                self.pick_warning = (
                    f"point 1 is on a face of {pick.part!r} tilted {up:.0f} deg from horizontal (over "
                    f"{STEEP_WARNING:.0f} deg): the tool there is {up:.0f} deg from straight down; "
                    "click on the top face if that is the work surface"
                )
            return
        turn = float(np.degrees(np.arccos(np.clip(float(np.dot(before, pick.normal)), -1.0, 1.0))))
        if turn > NORMAL_WARNING:
            self.pick_warning = (
                f"point {len(earlier) + 1}'s surface normal on {pick.part!r} is {turn:.0f} deg from {what} "
                f"(over {NORMAL_WARNING:.0f} deg): probably another face, the tool turns with it; "
                "click on the same face, or Cancel picks"
            )

    def _make_frame(self, picks: list[Pick]) -> str:
        pts = [p.point for p in picks]
        doc = self.document.edit()
        if self.reteach is not None:
            frame = next(f for f in doc.frames if f.name == self.reteach)
            frame.points = [p.tolist() for p in pts]
            name, label = self.reteach, f"re-teach frame {self.reteach}"
        else:
            name = free_name({f.name for f in doc.frames}, "wobj")
            doc.frames.append(FrameDoc(name=name, points=[p.tolist() for p in pts]))
            label = f"add frame {name}"
        self.document.commit(doc, label)
        self.reteach = None
        return f"frame {name} {'re-taught' if 're-teach' in label else 'added'}" + (
            f" (warning: {self.pick_warning})" if self.pick_warning else ""
        )

    def _make_segment(self, picks: list[Pick]) -> str:
        if self.document.build_path() is None:
            self.station.new_path()
        name = self.document.build_path()
        assert name is not None
        doc = self.document.edit(name, segments=())  # a segment added: the others shared
        path = path_in(doc, name)
        points = [p.point for p in picks]
        normals = [p.normal for p in picks]
        if path.segments:
            start = self._path_end(path.name)
            points.insert(0, start)
            normals.insert(0, self.document.project.cell().surface_normals(start[None])[0])
        kind = BY_MODE[self.mode]
        quats = quaternions_from_matrices(
            rotations_from_approach(-np.array(normals), np.tile([1.0, 0.0, 0.0], (len(points), 1)))
        )
        seg = SegmentDoc(
            kind=kind.kind,
            points=[p.tolist() for p in points],
            normals=[n.tolist() for n in normals] if kind.normals else None,
            orientations=[q.tolist() for q in quats],
            **self.station.segment_defaults(),
        )
        path.segments.append(seg)
        try:
            self.document.commit(doc, f"add {kind.label} segment")
        except CadpathError as err:
            raise StudioError(f"{kind.label} segment refused: {err}") from err
        warning = f" (warning: {self.pick_warning})" if self.pick_warning else ""
        return f"{kind.label} segment added to {path.name!r}{warning}"

    def _path_end(self, name: str) -> np.ndarray:
        """Where a path ends now (its last target), world frame [m]."""
        last = self.document.path(name).segments[-1]
        if last.kind != "edge":
            return np.asarray(last.points[-1], dtype=np.float64)
        d = self.results.derived(name)
        assert d is not None  # the path has segments
        return np.asarray(d.targets.positions[-1])

    def _make_edge_segment(self, pick: Pick) -> str:
        """Follow the exact B-rep edge nearest the click; it continues the selected path."""
        import trimesh

        from cadpath.cad.edges import JOIN

        steps = self.document.project.step_parts()
        if pick.part not in steps:
            raise StudioError(
                f"{pick.part!r} is a mesh: edges are picked on STEP parts ({', '.join(steps) or 'none in this cell'})"
            )
        brep = self.document.project.brep(pick.part)
        pose = self.document.project.part_pose(pick.part)
        local = (np.asarray(pick.point) - pose[:3, 3]) @ pose[:3, :3]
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
        if self.document.build_path() is None:
            self.station.new_path()
        name = self.document.build_path()
        assert name is not None
        reverse = False
        if self.document.path(name).segments:
            end = self._path_end(name)
            ends = [np.asarray(pose[:3, :3] @ p + pose[:3, 3]) for p in (edge.start, edge.end)]
            gaps = [float(np.linalg.norm(end - p)) for p in ends]
            if min(gaps) > 1e3 * JOIN:
                raise StudioError(
                    f"edge {index} of {pick.part!r} does not start where {name!r} ends ({min(gaps) * 1e3:.1f} mm away); "
                    "pick an edge that touches the path's end, or start a new path"
                )
            reverse = gaps[1] < gaps[0]
        doc = self.document.edit(name, segments=())
        path_in(doc, name).segments.append(self._edge_doc(pick.part, index, face, reverse))
        try:
            self.document.commit(doc, f"add edge {index}")
        except CadpathError as err:
            raise StudioError(f"edge segment refused: {err}") from err
        face_text = f"face {face}" if face is not None else "its planar face"
        return f"edge {index} ({edge.kind}, {edge.length * 1e3:.1f} mm) of {pick.part!r} added to {name!r}, tool on {face_text}"

    def _edge_doc(self, part: str, edge: int, face: int | str | None, reverse: bool) -> SegmentDoc:
        defaults = self.station.segment_defaults()
        for key in ("orientation", "projection"):  # an edge's tool comes from its face
            defaults.pop(key, None)
        return SegmentDoc(kind="edge", part=part, edge=edge, face=face, reverse=reverse, **defaults)  # type: ignore[arg-type]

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
        doc = self.document.edit()
        made = []
        for run in runs:
            name = free_name({p.name for p in doc.paths}, f"face{face}_")
            segments = [
                self._edge_doc(part, e, choice, r) for e, r in zip(run, chain_directions(brep, run), strict=True)
            ]
            doc.paths.append(PathDoc(name=name, segments=segments))
            made.append(f"{name!r} ({len(run)} edge{'s' if len(run) != 1 else ''})")
        try:
            self.document.commit(doc, f"paths from face {face}", select=doc.paths[-1].name)
        except CadpathError as err:
            raise StudioError(f"paths from face {face} refused: {err}") from err
        what = "round the boundary of" if self.edge_pick == "face boundary" else "along the concave edges of"
        return f"{', '.join(made)} {what} face {face} of {part!r}"
