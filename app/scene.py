"""Drawing the studio's document in the viser scene: cell, frames, paths, targets, robot."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.path.poses import approach_pose
from cadpath.project.schema import segments_digest

from .layers import Layer
from .overlays import Overlays
from .state import StudioState, colors_for
from .state.colors import REASON_COLORS
from .viewstate import ViewState

#: Most orientation triads drawn per path; more targets are subsampled evenly.
MAX_TRIADS = 250
#: Colours of the picks in progress, one per browser tab picking (none is a triad axis's red).
TAB_COLORS = [(255, 120, 0), (0, 160, 160), (150, 60, 200), (120, 90, 40)]
PART_COLORS = [(160, 160, 165), (90, 100, 120), (196, 150, 96), (120, 160, 200), (180, 120, 120)]


def _wxyz_pos(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return quaternions_from_matrices(pose[None, :3, :3])[0], pose[:3, 3]


class SceneView:
    """Owns the scene handles and redraws them from the state."""

    def __init__(self, server: viser.ViserServer, state: StudioState, on_click: Any) -> None:
        self.server, self.state, self.on_click = server, state, on_click
        self.settings = ViewState()
        """The view settings the tabs share (colouring, chosen item, names, robot)."""
        self.layers = {name: Layer(name) for name in ("cell", "frames", "keys", "edges", "highlight", "names")}
        """The scene's drawings, each with the key of what it shows (see :mod:`.layers`); the paths
        have a layer each (:attr:`path_layers`), the robot its own state, the results :attr:`overlays`."""
        self.path_layers: dict[str, Layer] = {}
        self.robot_key: str | None = None
        self.urdf: Any = None
        self.robot_frame: Any = None
        self.gizmo: Any = None
        self.ghosts: dict[str, Any] = {}
        """A see-through robot per failure reason, in the reason's colour (loaded when first needed)."""
        self.ghost_frames: dict[str, Any] = {}
        self.failure_nodes: dict[str, Any] = {}
        self.selected_key: tuple[str, int, int] | None = None
        self.on_key_moved: Any = None
        self.on_part_moved: Any = None
        self.part_nodes: dict[str, Any] = {}
        self.overlays = Overlays()
        """Nodes that show an analysis result, removed when the document no longer matches it."""
        self.tool_nodes: list[Any] = []
        scene = server.scene
        scene.configure_environment_map(None)
        scene.configure_default_lights(enabled=True, cast_shadow=False)  # shadows double the render cost
        scene.set_up_direction("+z")
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.3, 0.0, -0.041))
        scene.add_frame("/world", axes_length=0.1, axes_radius=0.003)

    # -- cell --------------------------------------------------------------------------------

    def draw_cell(self) -> None:
        doc = self.state.doc
        key = str([c.model_dump_json() for c in doc.cell])
        layer = self.layers["cell"]
        if layer.current(key):
            self._show_parts()
            return
        nodes = layer.start(key)
        self.part_nodes = {}
        meshes = self.state.project.cell().world_meshes()
        for i, part_doc in enumerate(doc.cell):
            mesh = meshes[part_doc.name]
            rgb = part_doc.color or PART_COLORS[i % len(PART_COLORS)]
            color = (int(rgb[0]), int(rgb[1]), int(rgb[2]))
            handle = self.server.scene.add_mesh_simple(
                f"/cell/{part_doc.name}",
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=color,
            )
            handle.on_click(self.on_click)
            nodes.append(handle)
            self.part_nodes[part_doc.name] = handle
        for name in self.state.project.step_parts():  # exact B-rep edges, picked in the Edge mode
            brep, pose = self.state.project.brep(name), self.state.project.part_pose(name)
            pieces = [np.stack([line[:-1], line[1:]], axis=1) for line in brep.polylines(5e-4) if len(line) > 1]
            if not pieces:
                continue
            pts = np.concatenate(pieces) @ pose[:3, :3].T + pose[:3, 3]
            nodes.append(
                self.server.scene.add_line_segments(
                    f"/cell/{name}_edges",
                    pts.astype(np.float32),
                    colors=(30, 40, 60),
                    thickness=2.0,
                    thickness_units="screen",
                )
            )
        self.layers["edges"].clear()  # the picked edges are drawn again on the new cell
        self._show_parts()

    def _show_parts(self) -> None:
        for name, handle in self.part_nodes.items():
            visible = name not in self.state.station.hidden
            if handle.visible != visible:
                handle.visible = visible

    # -- frames ------------------------------------------------------------------------------

    def draw_frames(self) -> None:
        """The work frames and the numbered picks in progress (drawn again only when they change)."""
        shown = sorted((owner, [p.point.tolist() for p in ps]) for owner, ps in self.state.picking.picks.items())
        key = (str([f.model_dump_json() for f in self.state.doc.frames]), str(shown))
        layer = self.layers["frames"]
        if layer.current(key):
            return
        nodes = layer.start(key)
        for f in self.state.doc.frames:
            pose = self.state.project.frame_pose(f.name)
            wxyz, pos = _wxyz_pos(pose)
            nodes.append(
                self.server.scene.add_frame(
                    f"/frames/{f.name}", wxyz=wxyz, position=pos, axes_length=0.06, axes_radius=0.002
                )
            )
            # the label is a child of the frame node and goes when the frame is removed
            self.server.scene.add_label(f"/frames/{f.name}/label", f.name, position=(0.0, 0.0, 0.02))
        for t, (owner, picks) in enumerate(sorted(self.state.picking.picks.items())):
            tab = self.state.document.session(owner).label
            rgb = TAB_COLORS[(ord(tab[-1]) - ord("A")) % len(TAB_COLORS) if tab else 0]
            for i, p in enumerate(picks):  # "A1", "A2" in tab A; they go when the action is done or refused
                node = self.server.scene.add_icosphere(f"/pending/{t}_{i}", radius=0.004, color=rgb, position=p.point)
                self.server.scene.add_label(f"/pending/{t}_{i}/label", f"{tab}{i + 1}", position=(0.0, 0.0, 0.012))
                nodes.append(node)

    # -- paths -------------------------------------------------------------------------------

    def draw_paths(self) -> None:
        """Draw the paths whose drawing changed (content, colouring, check, approach); remove the
        drawings of paths that are gone."""
        names = set(self.state.station.path_names())
        for name in list(self.path_layers):
            if name not in names:
                self.path_layers.pop(name).clear()
        for p in self.state.doc.paths:
            report = self.state.results.reach(p.name, compute=False) if p.segments else None
            # what the drawing shows: content, colouring, check, approach
            key = (
                self.state.results.content_key(p),
                self.settings.color_mode,
                id(report),
                self.state.analysis.approach,
                id(self.state.analysis.executed) if self.settings.color_mode == "executed motion" else None,
            )
            layer = self.path_layers.setdefault(p.name, Layer(f"path {p.name}"))
            if not layer.current(key):
                self._draw_path(p.name, layer.start(key))
        self._draw_keys()

    def _draw_path(self, name: str, nodes: list[Any]) -> None:
        d = self.state.results.derived(name)
        if d is None:
            return
        t = d.targets
        report = self.state.results.reach(name, compute=False)
        reasons = report.reason if report is not None else None
        measure = d.chord if self.settings.color_mode == "chord error" else d.deviation
        if self.settings.color_mode == "executed motion":  # the Export tab's last check of this path
            run = self.state.analysis.executed
            fits = run is not None and run.path == name and len(run.per_target) == len(t)
            measure = run.per_target if fits and run is not None else np.zeros(len(t))
        full = max(1e-4, float(np.max(np.abs(measure))))
        colors = colors_for(self.settings.color_mode, d.kinds, t.segment, measure, reasons, full)
        pos = t.positions.astype(np.float32)
        base = f"/paths/{name}"
        if len(pos) > 1:
            seg_pts = np.stack([pos[:-1], pos[1:]], axis=1)
            seg_col = np.stack([colors[:-1], colors[1:]], axis=1)
            # world-unit widths: screen-space line widths cost seconds per frame under software WebGL
            line = self.server.scene.add_line_segments(
                f"{base}/line", seg_pts, seg_col, thickness=0.0008, thickness_units="world"
            )
            nodes.append(line)
        nodes.append(
            self.server.scene.add_point_cloud(f"{base}/targets", pos, colors, point_size=0.003, point_shape="circle")
        )
        d_app = float(self.state.analysis.approach)
        if d_app > 0:
            # approach onto the first target and retract from the last, along the tool axis
            first, last = t.poses[0], t.poses[-1]
            start, end = approach_pose(first, d_app)[:3, 3], approach_pose(last, d_app)[:3, 3]
            pts = np.array([[start, first[:3, 3]], [last[:3, 3], end]])
            nodes.append(
                self.server.scene.add_line_segments(
                    f"{base}/approach", pts.astype(np.float32), (0, 200, 230), thickness=0.0012, thickness_units="world"
                )
            )
        pick = np.unique(np.linspace(0, len(t) - 1, min(len(t), MAX_TRIADS)).round().astype(int))
        nodes.append(
            self.server.scene.add_batched_axes(
                f"{base}/triads", t.quaternions[pick], t.positions[pick], axes_length=0.012, axes_radius=0.0007
            )
        )

    def _draw_keys(self) -> None:
        """The selected path's key points, as one batch of spheres; a click on one selects it."""
        name = self.state.document.selected_path
        segments = self.state.document.path(name).segments if name is not None else []
        key = (name, segments_digest(segments))  # the segments' content: their key points among it
        layer = self.layers["keys"]
        if layer.current(key):
            return
        nodes = layer.start(key)
        keys: list[tuple[int, int]] = []
        points: list[list[float]] = []
        for si, seg in enumerate(segments):
            for ki, point in enumerate(seg.points):
                if si > 0 and ki == 0:
                    continue  # a junction is drawn once, as the end of the previous segment
                keys.append((si, ki))
                points.append(point)
        if not points:
            return
        sphere = _sphere(len(points))
        handle = self.server.scene.add_batched_meshes_simple(
            "/keys",
            sphere.vertices.astype(np.float32),
            sphere.faces.astype(np.uint32),
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(points), 1)),
            batched_positions=np.asarray(points, dtype=np.float32),
            batched_colors=(255, 255, 255),
            lod="off",
            cast_shadow=False,
        )

        @handle.on_click
        def _(event: Any) -> None:
            i = getattr(event, "instance_index", None)
            if i is not None and 0 <= i < len(keys) and name is not None:
                self._select_key(name, keys[i][0], keys[i][1], event)

        nodes.append(handle)

    def _select_key(self, name: str, segment: int, index: int, event: Any) -> None:
        self.selected_key = (name, segment, index)
        point = self.state.document.path(name).segments[segment].points[index]
        if self.gizmo is not None:
            self.gizmo.remove()
        self.gizmo = self.server.scene.add_transform_controls(
            "/gizmo", scale=0.08, disable_rotations=True, position=np.asarray(point)
        )

        @self.gizmo.on_update
        def _(event: Any) -> None:
            if event.phase != "end":  # the move is committed once, where the drag ends
                return
            if self.on_key_moved is not None and self.selected_key is not None:
                self.on_key_moved(self.selected_key, np.asarray(self.gizmo.position))

    # -- robot -------------------------------------------------------------------------------

    def draw_robot(self, q: np.ndarray | None = None, failure: tuple[str, str, np.ndarray] | None = None) -> None:
        """The robot at joints ``q``; with ``failure`` = (reason, text, target position) it is shown
        ghosted in the reason's colour, with the reason as a label at the target."""
        r = self.state.doc.robot
        key = r.model
        wxyz, pos = _wxyz_pos(np.asarray(r.base))
        if key != self.robot_key:
            # removing the root frames removes every robot node below them, once (the URDF
            # handles are dropped with them, never touched again)
            if self.urdf is not None:
                self.robot_frame.remove()
            for frame in self.ghost_frames.values():
                frame.remove()
            self.ghosts, self.ghost_frames = {}, {}
            self.robot_frame = self.server.scene.add_frame(
                "/robot", wxyz=wxyz, position=pos, show_axes=False, visible=self.settings.show_robot
            )
            self.urdf = _load_urdf(self.server, r.model)
            self.robot_key = key
        self.robot_frame.wxyz, self.robot_frame.position = wxyz, pos
        if "/failure" in self.failure_nodes:
            self.failure_nodes.pop("/failure").remove()
        shown = failure[0] if failure is not None else None
        self.urdf.show_visual = shown is None
        for reason, ghost in self.ghosts.items():
            ghost.show_visual = reason == shown
        if q is None:
            return
        qq = np.asarray(q, dtype=np.float64)
        if failure is None:
            self.urdf.update_cfg(qq)
        else:
            reason, text, target = failure
            if reason not in self.ghosts:
                rgb = REASON_COLORS.get(reason, (200, 0, 0))
                self.ghost_frames[reason] = self.server.scene.add_frame(
                    f"/ghost_{reason}", wxyz=wxyz, position=pos, show_axes=False, visible=self.settings.show_robot
                )
                self.ghosts[reason] = _load_urdf(
                    self.server, r.model, f"/ghost_{reason}", (rgb[0] / 255, rgb[1] / 255, rgb[2] / 255, 0.45)
                )
                self.ghosts[reason].show_visual = True
            self.ghost_frames[reason].wxyz, self.ghost_frames[reason].position = wxyz, pos
            self.ghosts[reason].update_cfg(qq)
            rgb = REASON_COLORS.get(reason, (200, 0, 0))
            node = self.server.scene.add_icosphere("/failure", radius=0.006, color=rgb, position=np.asarray(target))
            self.server.scene.add_label("/failure/label", text, position=(0.0, 0.0, 0.02))
            self.failure_nodes["/failure"] = node
        self._draw_tool(qq)

    def _draw_tool(self, q: np.ndarray) -> None:
        """A cylinder from the flange to the TCP, and the TCP's triad."""
        robot, _ = self.state.results.robot()
        flange = robot.base @ robot.flange_in_base(q)[0]
        tcp = flange @ robot.tcp
        offset = tcp[:3, 3] - flange[:3, 3]
        length = float(np.linalg.norm(offset))
        if length > 1e-3:
            rot = rotations_from_approach(offset[None] / length, np.array([[1.0, 0.0, 0.0]]))  # a cylinder: any x
            wxyz = quaternions_from_matrices(rot)[0]
            tool = self.server.scene.add_cylinder(
                "/tool",
                radius=0.008,
                height=length,
                color=(200, 60, 60),
                wxyz=wxyz,
                position=flange[:3, 3] + offset / 2,
                visible=self.settings.show_robot,
            )
        twxyz, tpos = _wxyz_pos(tcp)
        tcp_node = self.server.scene.add_frame(
            "/tcp", wxyz=twxyz, position=tpos, axes_length=0.025, axes_radius=0.0015, visible=self.settings.show_robot
        )
        self.tool_nodes = [tcp_node] + ([tool] if length > 1e-3 else [])

    # -- the station tree's selection ------------------------------------------------------------

    def item_bounds(self, item: tuple[str, str] | None) -> tuple[np.ndarray, np.ndarray] | None:
        """The world box of a station item (part, frame or path), or None."""
        if item is None:
            return None
        kind, name = item
        if kind == "part" and name in self.state.project.cell().parts:
            b = self.state.project.cell().world_meshes()[name].bounds
            return np.asarray(b[0]), np.asarray(b[1])
        if kind == "frame" and name in {f.name for f in self.state.doc.frames}:
            o = self.state.project.frame_pose(name)[:3, 3]
            return o - 0.08, o + 0.08
        if kind == "path" and name in self.state.station.path_names():
            d = self.state.results.derived(name)
            if d is not None:
                return d.targets.positions.min(axis=0), d.targets.positions.max(axis=0)
        return None

    def highlight(self, item: tuple[str, str] | None) -> None:
        """An orange box round the chosen part or path, big axes on the chosen frame."""
        box = self.item_bounds(item)
        key = (item, None if box is None else (tuple(np.round(box[0], 6)), tuple(np.round(box[1], 6))))
        layer = self.layers["highlight"]
        if layer.current(key):
            return
        nodes = layer.start(key)
        if item is None or box is None:
            return
        if item[0] == "frame":
            wxyz, pos = _wxyz_pos(self.state.project.frame_pose(item[1]))
            nodes.append(
                self.server.scene.add_frame("/highlight", wxyz=wxyz, position=pos, axes_length=0.12, axes_radius=0.004)
            )
            return
        pad = 0.003
        nodes.append(
            self.server.scene.add_line_segments(
                "/highlight",
                _box_lines(box[0] - pad, box[1] + pad),
                colors=(255, 140, 0),
                thickness=0.0015,
                thickness_units="world",
            )
        )

    def part_gizmo(self, name: str) -> None:
        """Transform controls on a part; letting go places it (one undoable edit)."""
        pose = self.state.project.part_pose(name)
        if self.gizmo is not None:
            self.gizmo.remove()
        wxyz, pos = _wxyz_pos(pose)
        self.gizmo = self.server.scene.add_transform_controls("/gizmo", scale=0.2, wxyz=wxyz, position=pos)
        gizmo = self.gizmo

        @gizmo.on_update
        def _(event: Any) -> None:
            if event.phase != "end":  # the part is placed once, where the drag ends
                return
            from cadpath.path.orientation import matrices_from_quaternions

            moved = np.eye(4)
            moved[:3, :3] = matrices_from_quaternions(np.asarray(gizmo.wxyz)[None])[0]
            moved[:3, 3] = np.asarray(gizmo.position)
            if self.on_part_moved is not None:
                self.on_part_moved(name, moved)

    def clear(self) -> None:
        """Remove every drawing (they are drawn again by the next :meth:`redraw`)."""
        for layer in [*self.layers.values(), *self.path_layers.values()]:
            layer.clear()
        self.path_layers = {}
        self.overlays.clear()

    def redraw(self) -> None:
        self.overlays.prune()
        self.draw_cell()
        self.draw_frames()
        self.draw_paths()
        self.draw_picked_edges()
        self.draw_names()

    # -- view settings -----------------------------------------------------------------------

    def draw_names(self) -> None:
        """The parts' names over their tops and each path's name at its first target, when
        :attr:`show_names` (redrawn only when what they show changes)."""
        labels: list[tuple[str, str, np.ndarray]] = []
        if self.settings.show_names:
            meshes = self.state.project.cell().world_meshes()
            for part in self.state.doc.cell:
                if part.name in self.state.station.hidden or part.name not in meshes:
                    continue
                lo, hi = np.asarray(meshes[part.name].bounds)
                labels.append(("part", part.name, np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 0.01])))
            for path in self.state.doc.paths:
                d = self.state.results.derived(path.name) if path.segments else None
                if d is not None:
                    labels.append(("path", path.name, d.targets.positions[0] + np.array([0.0, 0.0, 0.02])))
        key = [(k, n, tuple(np.round(p, 5))) for k, n, p in labels]
        layer = self.layers["names"]
        if layer.current(key):
            return
        layer.start(key).extend(
            self.server.scene.add_label(f"/names/{kind}/{name}", name if kind == "part" else f"path {name}", position=p)
            for kind, name, p in labels
        )

    @property
    def color_mode(self) -> str:
        return self.settings.color_mode

    @color_mode.setter
    def color_mode(self, mode: str) -> None:
        self.settings.color_mode = mode

    def set_robot_visible(self, visible: bool) -> None:
        """Show or hide the robot with its tool, TCP triad and failure ghosts."""
        self.settings.show_robot = visible
        for node in [self.robot_frame, *self.ghost_frames.values(), *self.tool_nodes]:
            if node is not None and node.visible != visible:
                node.visible = visible

    def draw_picked_edges(self) -> None:
        """The B-rep edges the selected path follows, highlighted."""
        name = self.state.document.selected_path
        names = self.state.station.path_names()
        refs = []
        if name in names:
            refs = [(s.part, s.edge) for s in self.state.document.path(name).segments if s.kind == "edge"]
        key = str(refs)
        layer = self.layers["edges"]
        if layer.current(key):
            return
        nodes = layer.start(key)
        pieces = []
        for part, edge in refs:
            if part is None or edge is None:
                continue
            brep, pose = self.state.project.brep(part), self.state.project.part_pose(part)
            line = brep.edge(edge).dense(2e-4) @ pose[:3, :3].T + pose[:3, 3]
            if len(line) > 1:
                pieces.append(np.stack([line[:-1], line[1:]], axis=1))
        if pieces:
            nodes.append(
                self.server.scene.add_line_segments(
                    "/picked_edges",
                    np.concatenate(pieces).astype(np.float32),
                    colors=(255, 140, 0),
                    thickness=0.002,
                    thickness_units="world",
                )
            )


def _urdf_model(model: str) -> Any:
    """The arm's URDF for drawing (UR arms: example-robot-data's meshes; the others: the simplified
    shapes of the URDF made from their parameters)."""
    import yourdfpy

    from cadpath.robot.models import share_dir, spec

    arm = spec(model)
    root = str(share_dir()) if arm.urdf else str(arm.urdf_file().parent)
    urdf = yourdfpy.URDF.load(
        str(arm.urdf_file()),
        filename_handler=lambda fname: fname.replace("package://", root + "/"),
        load_meshes=True,
        build_scene_graph=True,
    )
    return urdf


def _load_urdf(server: viser.ViserServer, model: str, root: str = "/robot", color: Any = None) -> Any:
    from viser.extras import ViserUrdf

    return ViserUrdf(server, _urdf_model(model), root_node_name=root, mesh_color_override=color)


#: Key points drawn as finer spheres up to these counts (320 and 80 triangles each), coarser
#: beyond: a browser without a GPU draws 10,000 spheres of 320 triangles in some 1.4 s a frame.
KEY_SPHERES_FINE, KEY_SPHERES_MEDIUM = 2_000, 20_000


def _sphere(count: int = 1) -> Any:
    """A small sphere for ``count`` key points (radius 3.5 mm), coarser for many."""
    import trimesh

    level = 2 if count <= KEY_SPHERES_FINE else 1 if count <= KEY_SPHERES_MEDIUM else 0
    return trimesh.creation.icosphere(subdivisions=level, radius=0.0035)


def _box_lines(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges of a box, shape (12, 2, 3)."""
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    return np.array([[c[i], c[j]] for i, j in pairs], dtype=np.float32)
