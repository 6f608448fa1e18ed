"""The cadpath studio: a viser server on one project, with picking, panels and live results.

The server's scene and GUI are shared by every connected browser tab, so an edit in one tab shows
in all. Callbacks only read GUI values, call the state (``app.state``) and set handles; any error
becomes a notification and leaves the document as it was.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from app.access import limit_uploads, policy_for, serve_guarded
from app.scene import SceneView
from app.state import COLOR_MODES, MODE_LABELS, MODES, StudioError, StudioState
from app.state.studio import EDGE_PICKS, FRAME_RULES, MAX_UPLOAD, PROJECTIONS
from cadpath.errors import CadpathError
from cadpath.export import ExportOptions
from cadpath.export.calibration import parse_joints, parse_taught
from cadpath.path.tables import table1_sections, table2_sections

log = logging.getLogger("cadpath.studio")

REASON_HELP = (
    "**ok** green · **unreachable** red · **joint limit** orange · **singular** yellow · "
    "**collision** magenta · **jump** blue · not checked grey"
)


def _tables_markdown() -> str:
    rows = ["| section | steps | max error / r (computed) | chord error |", "|---|---|---|---|"]
    for label, sections in (("arc", table1_sections()), ("parabola", table2_sections())):
        for s in sections:
            rows.append(
                f"| {label} {s.name} ({s.angle_deg:.0f}°) | {len(s.points) - 1} | {s.profile.max_abs_percent:.4f} % "
                f"| {s.chord_max * 1e3:.4f} mm |"
            )
    rows.append("")
    rows.append(
        "Computed from eqs 11-20; the printed Tables 1-2 (-6.8 %, 2.5 %, -12.5 %, 3.5 %) cannot be reproduced (see README)."
    )
    return "\n".join(rows)


def _map_columns(n: int) -> np.ndarray:
    """The targets shown as the optimisation map's columns (at most 400, sampled)."""
    return np.unique(np.linspace(0, n - 1, min(n, 400)).round().astype(int))


def _optimization_map(result: Any, pins: dict[int, float] | None = None) -> np.ndarray:
    """The optimisation map: target index (x) x angle (y, up), reachable green, not grey, the
    chosen rotation black, pinned angles blue; 2 pixels a cell, at most 400 targets wide."""
    ok = np.asarray(result.state_ok)  # (N, K)
    n, k = ok.shape
    cols = _map_columns(n)
    img = np.where(ok[cols].T[::-1, :, None], np.array([60, 190, 90], np.uint8), np.array([200, 200, 200], np.uint8))
    grid = np.asarray(result.grid_deg)
    rows = k - 1 - np.argmin(np.abs(grid[None, :] - np.asarray(result.angles_deg)[cols, None]), axis=1)
    img[rows, np.arange(len(cols))] = 0
    for target, angle in (pins or {}).items():
        col = int(np.argmin(np.abs(cols - target)))
        img[k - 1 - int(np.argmin(np.abs(grid - angle))), max(0, col - 1) : col + 2] = (30, 60, 230)
    return np.repeat(np.repeat(img, 3, axis=0), 2, axis=1)


def _floor_tiles(xy: np.ndarray, size: float, z: float, colors: np.ndarray) -> Any:
    """Flat square tiles (a trimesh with face colours) centred on ``xy`` (M, 2) at height ``z``."""
    import trimesh

    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * size / 2
    verts = (xy[:, None, :] + corners[None]).reshape(-1, 2)
    verts = np.column_stack([verts, np.full(len(verts), z)])
    base = 4 * np.arange(len(xy))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    face_colors = np.concatenate([colors, colors]).astype(np.uint8)
    rgba = np.column_stack([face_colors, np.full(len(face_colors), 230, np.uint8)])
    return trimesh.Trimesh(verts, faces, face_colors=rgba, process=False)


def _yaw_wxyz(yaw_deg: float) -> tuple[float, float, float, float]:
    half = np.radians(yaw_deg) / 2.0
    return (float(np.cos(half)), 0.0, 0.0, float(np.sin(half)))


def _surface_image(rules: str) -> np.ndarray:
    """The Fuzzy-PI control surface as an RGB image (e to the right, de up): blue -1, white 0, red +1."""
    from cadpath.control.fuzzy import control_surface

    _, _, du = control_surface(rules, 121)
    du = du[::-1]  # de up
    red = np.clip(1.0 + np.minimum(du, 0.0), 0.0, 1.0)
    blue = np.clip(1.0 - np.maximum(du, 0.0), 0.0, 1.0)
    green = np.minimum(red, blue)
    img = (np.stack([red * 0 + np.where(du >= 0, 1.0, red), green, np.where(du <= 0, 1.0, blue)], axis=2) * 255).astype(
        np.uint8
    )
    return np.repeat(np.repeat(img, 2, axis=0), 2, axis=1)


class Studio:
    """The running studio: server, scene view and panels around one :class:`StudioState`."""

    def __init__(
        self, state: StudioState, *, host: str = "127.0.0.1", port: int = 8080, allow_origins: tuple[str, ...] = ()
    ) -> None:
        self.state = state
        self.access = policy_for(host, allow_origins)
        with serve_guarded(self.access):
            self.server = viser.ViserServer(host=host, port=port, label="cadpath studio")
        limit_uploads(self.server, MAX_UPLOAD, self._refuse_upload)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.server.initial_camera.position = (1.05, -0.75, 0.75)
        self.server.initial_camera.look_at = (0.42, 0.0, 0.1)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.status_text = "Ready."
        self.q_path: np.ndarray | None = None
        self._playing: threading.Thread | None = None
        self._base_from_fields: np.ndarray | None = None
        """The base the Robot tab's fields last committed (a change they made is not synced back)."""
        self._syncing = False
        self._stop_play = threading.Event()
        self.view = SceneView(self.server, state, self._guard(self._on_mesh_click))
        self.view.on_key_moved = self._on_key_moved
        self._build_gui()
        state.listeners.append(self.refresh)
        with state.lock:
            self.refresh()
        self.server.on_client_connect(self._offer_recovery)

    def _refuse_upload(self, client_id: Any, message: str) -> None:
        client = self.server.get_clients().get(client_id)
        self._set_status(f"Refused: {message}")
        self._notify(client, "Refused", message, "red")

    def url(self) -> str:
        """The address to open, with the access token when one is needed."""
        token = f"/?token={self.access.token}" if self.access.token else ""
        host = self.server.get_host()
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{self.server.get_port()}{token}"

    def _offer_recovery(self, client: Any) -> None:
        """Ask a new tab whether to restore unsaved work found at start (nothing is overwritten first)."""
        if self.state.offered_recovery is None:
            return
        with client.gui.add_modal("Unsaved work found") as modal:
            client.gui.add_markdown(
                f"Restore unsaved work from **{self.state.recovery_time()}**? It was autosaved to "
                f"`{self.state.offered_recovery.name}` after the project was last saved."
            )
            restore = client.gui.add_button("Restore unsaved work")
            discard = client.gui.add_button("Discard it")

        def choose(keep: bool) -> Callable[[Any], None]:
            def _(event: Any) -> None:
                if self.state.offered_recovery is not None:
                    self.state.resolve_recovery(keep)
                    self._set_status("restored the unsaved work" if keep else "discarded the unsaved work")
                modal.close()

            return _

        restore.on_click(self._guard(choose(True)))
        discard.on_click(self._guard(choose(False)))

    # -- errors become notifications -----------------------------------------------------------

    def _notify(self, client: Any, title: str, body: str, color: Any) -> None:
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            c.add_notification(title, body, color=color, auto_close_seconds=8.0)

    def _guard(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        @wraps(fn)
        def wrapper(event: Any = None, *args: Any) -> Any:
            client = getattr(event, "client", None)
            try:
                # one callback at a time owns the document, its derived results and the scene:
                # viser runs callbacks on a thread pool, and the cell's spatial index is not
                # thread-safe; value callbacks read the widget's latest value, so rapid edits
                # coalesce (the last value wins) and repeated ones are no-ops
                with self.state.lock:
                    return fn(event, *args)
            except CadpathError as err:
                self._set_status(f"Refused: {err}")
                self._notify(client, "Refused", str(err), "red")
            except Exception as err:  # keep the studio alive; the document is untouched
                log.error("studio callback failed: %s", traceback.format_exc())
                self._set_status(f"Internal error: {type(err).__name__}: {err} (the document is unchanged)")
                self._notify(client, "Internal error", f"{type(err).__name__}: {err}", "red")
            return None

        return wrapper

    def _set_status(self, text: str) -> None:
        self.status_text = text
        self.status.content = f"**Status:** {text}"

    # -- GUI ---------------------------------------------------------------------------------

    def _build_gui(self) -> None:
        gui = self.server.gui
        self.status = gui.add_markdown("**Status:** Ready.")
        tabs = gui.add_tab_group()
        g = self._guard

        with tabs.add_tab("Build"):
            self.mode = gui.add_dropdown("Mode", tuple(MODE_LABELS[m] for m in MODES), initial_value=MODE_LABELS["off"])
            self.mode_help = gui.add_markdown("")
            self.step_mm = gui.add_number(
                "Step k (mm)", initial_value=self.state.step * 1e3, min=0.01, max=1000.0, step=0.1
            )
            self.tolerance_mm = gui.add_number(
                "Chord tolerance (mm)", initial_value=0.0, min=0.0, max=1000.0, step=0.001, hint="0: the step k alone"
            )
            self.spacing = gui.add_dropdown("Spacing", ("paper", "uniform"), initial_value=self.state.spacing)
            self.orientation = gui.add_dropdown(
                "Orientation", ("slerp", "surface"), initial_value=self.state.orientation
            )
            self.projection = gui.add_dropdown("Projection", PROJECTIONS, initial_value=self.state.projection)
            self.edge_pick = gui.add_dropdown("Edge pick", EDGE_PICKS, initial_value=self.state.edge_pick)
            self.tool_x = gui.add_dropdown("Tool x", ("keys", "tangent"), initial_value="keys")
            self.lead = gui.add_number("Lead (deg)", initial_value=0.0, min=-90.0, max=90.0, step=1.0)
            self.tilt = gui.add_number("Tilt (deg)", initial_value=0.0, min=-90.0, max=90.0, step=1.0)
            self.spin = gui.add_number("Spin (deg)", initial_value=0.0, min=-180.0, max=180.0, step=1.0)
            self.undo = gui.add_button("Undo")
            self.redo = gui.add_button("Redo")
            self.cancel = gui.add_button("Cancel picks")
            self.delete_segment = gui.add_button("Delete last segment")
        with tabs.add_tab("Paths"):
            self.path_select = gui.add_dropdown("Path", tuple(self.state.path_names()) or ("(none)",))
            self.new_path = gui.add_button("New path")
            self.rename_text = gui.add_text("New name", initial_value="")
            self.rename = gui.add_button("Rename path")
            self.delete_path = gui.add_button("Delete path")
            self.segments_md = gui.add_markdown("")
        with tabs.add_tab("Targets"):
            self.color_mode = gui.add_dropdown("Colour by", COLOR_MODES, initial_value="segment kind")
            self.legend = gui.add_markdown("")
            self.stats_md = gui.add_markdown("")
            self.failing = gui.add_dropdown("Failing targets", ("(none)",), hint="choose one to move the robot there")
            self.plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    uplot.Series(label="path length (mm)"),
                    uplot.Series(label="chord error (mm)", stroke="#c03090", width=2),
                    uplot.Series(label="target distance (mm)", stroke="#2080c0", width=1.5),
                ),
                title="Error: robot's straight moves (chord) and targets, from the intended curve",
                aspect=1.6,
                scales={"x": {"time": False}},
            )
            gui.add_markdown("**Nagata accuracy (Tables 1-2 setup)**\n\n" + _tables_markdown())
        with tabs.add_tab("Robot"):
            self.robot_model = gui.add_dropdown(
                "Model", ("ur3", "ur5", "ur10"), initial_value=self.state.doc.robot.model
            )
            base = np.asarray(self.state.doc.robot.base)
            self.base_xyz = gui.add_vector3("Base x y z (mm)", initial_value=tuple(base[:3, 3] * 1e3), step=1.0)
            self.base_yaw = gui.add_number(
                "Base yaw (deg)", initial_value=float(np.degrees(np.arctan2(base[1, 0], base[0, 0]))), step=1.0
            )
            self.tcp_z = gui.add_number(
                "TCP length (mm)", initial_value=float(np.asarray(self.state.doc.robot.tcp)[2, 3] * 1e3), step=1.0
            )
            self.pin_shoulder = gui.add_dropdown("Shoulder", ("free", "+", "-"), initial_value="free")
            self.pin_elbow = gui.add_dropdown("Elbow", ("free", "+", "-"), initial_value="free")
            self.pin_wrist = gui.add_dropdown("Wrist", ("free", "+", "-"), initial_value="free")
            self.check = gui.add_button("Check reachability")
            self.auto_check = gui.add_checkbox("Check on every edit", initial_value=True)
            self.scrub = gui.add_slider("Target", min=0, max=1, step=1, initial_value=0)
            self.reach_md = gui.add_markdown("Not checked yet.")
        with tabs.add_tab("Optimise"):
            gui.add_markdown("Turn the tool about its own axis so that the robot reaches the path.")
            self.opt_range = gui.add_number("Range (± deg)", initial_value=180.0, min=0.0, max=180.0, step=5.0)
            self.opt_step = gui.add_number("Step (deg)", initial_value=5.0, min=0.5, max=90.0, step=0.5)
            self.opt_run = gui.add_button("Run optimisation")
            self.opt_apply = gui.add_button("Apply to the path")
            self.opt_md = gui.add_markdown("Not run yet.")
            self.opt_map = gui.add_image(np.full((8, 8, 3), 255, dtype=np.uint8), format="png")
            gui.add_markdown("**Base placement**: where to put the robot (z up, at its height) for this path.")
            self.base_x = gui.add_vector2("Base x from, to (mm)", initial_value=(-300.0, 300.0), step=10.0)
            self.base_y = gui.add_vector2("Base y from, to (mm)", initial_value=(-300.0, 300.0), step=10.0)
            self.base_yaw_range = gui.add_vector2("Base yaw from, to (deg)", initial_value=(-180.0, 180.0), step=5.0)
            self.base_run = gui.add_button("Run base placement")
            self.base_apply = gui.add_button("Move the robot there")
            self.base_md = gui.add_markdown("Not run yet.")
        with tabs.add_tab("Timing"):
            self.time_speed = gui.add_number("TCP speed (mm/s)", initial_value=50.0, min=0.1, max=5000.0, step=1.0)
            self.time_accel = gui.add_number("TCP accel (mm/s²)", initial_value=500.0, min=1.0, max=1e5, step=10.0)
            self.time_run = gui.add_button("Time the program")
            self.time_md = gui.add_markdown("Not timed yet.")
            self.time_plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    uplot.Series(label="time (s)"),
                    uplot.Series(label="TCP speed (mm/s)", stroke="#2060d0", width=2),
                    uplot.Series(label="asked (mm/s)", stroke="#30a030", width=1, dash=(6.0, 4.0)),
                ),
                title="TCP speed against time",
                aspect=1.8,
                scales={"x": {"time": False}},
            )
            joint_colors = ("#d04040", "#e08020", "#c0b000", "#30a030", "#2080c0", "#8040c0")
            self.joint_plot = gui.add_uplot(
                data=tuple(np.zeros(2) for _ in range(8)),
                series=(
                    uplot.Series(label="time (s)"),
                    *(
                        uplot.Series(label=f"joint {j + 1} (%)", stroke=c, width=1.5)
                        for j, c in enumerate(joint_colors)
                    ),
                    uplot.Series(label="limit (100 %)", stroke="#000000", width=1, dash=(6.0, 4.0)),
                ),
                title="Joint speed as a share of its limit",
                aspect=1.8,
                scales={"x": {"time": False}},
            )
            self.play_rate = gui.add_dropdown("Playback", ("0.25x", "0.5x", "1x", "2x", "4x"), initial_value="1x")
            self.play_timing = gui.add_button("Play / pause program")
            self.timeline = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        with tabs.add_tab("Simulate"):
            self.sim_force = gui.add_number("Set-point (N)", initial_value=10.0, min=0.1, max=500.0, step=0.5)
            self.sim_tol = gui.add_number("Tolerance (N)", initial_value=3.0, min=0.0, max=100.0, step=0.5)
            self.sim_stiff = gui.add_number("Stiffness (N/mm)", initial_value=50.0, min=0.1, max=10000.0, step=1.0)
            self.sim_rough = gui.add_number("Irregularity (mm)", initial_value=0.4, min=0.0, max=5.0, step=0.05)
            self.sim_noise = gui.add_number("Sensor noise (N)", initial_value=0.3, min=0.0, max=20.0, step=0.1)
            self.sim_speed = gui.add_number("Path speed (mm/s)", initial_value=10.0, min=0.1, max=500.0, step=1.0)
            self.sim_ctrl = gui.add_dropdown("Controller", ("fuzzy-pi", "pi"), initial_value="fuzzy-pi")
            self.sim_rules = gui.add_dropdown("Rule base", ("paper", "macvicar-whelan"), initial_value="paper")
            self.sim_kp = gui.add_number("K_P (1/N)", initial_value=0.10, min=1e-6, max=100.0, step=0.01)
            self.sim_ki = gui.add_number("K_I (1/N)", initial_value=0.028, min=1e-6, max=100.0, step=0.001)
            self.sim_kx = gui.add_number("K_X (mm)", initial_value=0.26, min=1e-6, max=10.0, step=0.01)
            self.sim_seed = gui.add_number("Seed", initial_value=0, min=0, max=10**6, step=1)
            self.sim_run = gui.add_button("Run")
            self.sim_plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    uplot.Series(label="discrete time"),
                    uplot.Series(label="uncontrolled (N)", stroke="#d04040", width=1.5),
                    uplot.Series(label="controlled (N)", stroke="#2060d0", width=1.5),
                    uplot.Series(label="set-point (N)", stroke="#30a030", width=1),
                ),
                title="Contact force against discrete time",
                aspect=1.4,
                scales={"x": {"time": False}},
            )
            self.sim_md = gui.add_markdown("Run to compare the uncontrolled and the controlled run.")
            gui.add_markdown("**Control surface** du(e, de) of the rule base (e right, de up; blue -1, red +1)")
            self.surface_image = gui.add_image(_surface_image("paper"), format="png")
            self.replay_which = gui.add_dropdown("Replay", ("controlled", "uncontrolled"), initial_value="controlled")
            self.replay_play = gui.add_button("Play / pause")
            self.replay_speed = gui.add_dropdown("Replay speed", ("1x", "2x", "5x", "10x"), initial_value="5x")
            self.replay_slider = gui.add_slider("Sample", min=0, max=1, step=1, initial_value=0)
        with tabs.add_tab("Export"):
            from cadpath.export import formats

            self.export_format = gui.add_dropdown("Format", tuple(formats()), initial_value="urscript")
            self.export_frame = gui.add_dropdown(
                "Frame", ("(path's frame)", *[f.name for f in self.state.doc.frames], "world")
            )
            self.export_speed = gui.add_number("Speed (mm/s)", initial_value=50.0, min=0.1, max=5000.0, step=1.0)
            self.export_blend = gui.add_number("Blend radius (mm)", initial_value=2.0, min=0.0, max=100.0, step=0.1)
            self.export_units = gui.add_dropdown("Table units", ("mm", "m"), initial_value="mm")
            self.export_rotation = gui.add_dropdown(
                "Table rotation", ("quaternion", "euler_zyx", "euler_xyz", "rotvec")
            )
            self.export_approach = gui.add_number(
                "Approach / retract (mm)", initial_value=20.0, min=0.0, max=1000.0, step=1.0
            )
            self.export_arcs = gui.add_dropdown("Arcs", ("circular", "linear"), initial_value="circular")
            self.export_home = gui.add_text("Home joints (deg)", initial_value="", hint="j1,...,j6; empty: no home")
            self.export_payload = gui.add_number("Tool mass (kg)", initial_value=1.0, min=0.0, max=100.0, step=0.1)
            self.export_force = gui.add_checkbox("Export unreachable targets too", initial_value=False)
            self.export_timed = gui.add_checkbox(
                "Timed speeds",
                initial_value=False,
                hint="each move at the speed the robot holds under its joint limits",
            )
            self.export_taught = gui.add_text(
                "Taught frame points (mm)",
                initial_value="",
                hint="x,y,z; x,y,z; x,y,z in the robot base frame; empty: the CAD frame",
            )
            self.export_button = gui.add_button("Download program")
            self.export_md = gui.add_markdown("Targets are written in the chosen work frame.")
        with tabs.add_tab("File"):
            self.save = gui.add_button("Save")
            self.save_as_text = gui.add_text("Save as (file name)", initial_value="")
            self.save_as = gui.add_button("Save as")
            self.download = gui.add_button("Download project")
            self.upload_project = gui.add_upload_button("Open project (JSON)", mime_type="application/json")
            self.mesh_units = gui.add_dropdown("Mesh units", ("m", "mm", "cm", "in"), initial_value="mm")
            self.upload_mesh = gui.add_upload_button("Add mesh to cell", mime_type="*/*")
            self.file_md = gui.add_markdown("")

        self.mode.on_update(g(self._on_mode))
        self.step_mm.on_update(g(lambda e: self.state.set_segment_options(step=float(self.step_mm.value) / 1e3)))
        self.spacing.on_update(g(lambda e: self.state.set_segment_options(spacing=self.spacing.value)))
        self.tool_x.on_update(g(lambda e: self.state.set_segment_options(process={"tool_x": self.tool_x.value})))
        for key, handle in (("lead_deg", self.lead), ("tilt_deg", self.tilt), ("spin_deg", self.spin)):
            handle.on_update(
                g(lambda e, key=key, handle=handle: self.state.set_segment_options(process={key: float(handle.value)}))
            )
        self.tolerance_mm.on_update(
            g(lambda e: self.state.set_segment_options(tolerance=float(self.tolerance_mm.value) / 1e3))
        )
        self.orientation.on_update(g(lambda e: self.state.set_segment_options(orientation=self.orientation.value)))
        self.projection.on_update(g(lambda e: self.state.set_segment_options(projection=self.projection.value)))
        self.edge_pick.on_update(g(lambda e: self.state.set_edge_pick(self.edge_pick.value)))
        self.undo.on_click(g(lambda e: self.state.undo()))
        self.redo.on_click(g(lambda e: self.state.redo()))
        self.cancel.on_click(g(lambda e: self.state.set_mode(self.state.mode)))
        self.delete_segment.on_click(g(lambda e: self.state.delete_last_segment(self._selected())))
        self.path_select.on_update(g(self._on_select_path))
        self.new_path.on_click(g(lambda e: self.state.new_path()))
        self.rename.on_click(g(lambda e: self.state.rename_path(self._selected(), self.rename_text.value)))
        self.delete_path.on_click(g(lambda e: self.state.delete_path(self._selected())))
        self.color_mode.on_update(g(self._on_color_mode))
        self.robot_model.on_update(g(lambda e: self.state.set_robot(model=self.robot_model.value)))
        self.base_xyz.on_update(g(self._on_base))
        self.base_yaw.on_update(g(self._on_base))
        self.tcp_z.on_update(g(self._on_tcp))
        self.check.on_click(g(self._on_check))
        for pin_handle in (self.pin_shoulder, self.pin_elbow, self.pin_wrist):
            pin_handle.on_update(g(self._on_pin))
        self.scrub.on_update(g(self._on_scrub))
        self.failing.on_update(g(self._on_failing))
        self.export_button.on_click(g(self._on_export))
        self.opt_run.on_click(g(self._on_optimize))
        self.opt_apply.on_click(g(self._on_apply_rotation))
        self.export_approach.on_update(g(self._on_approach))
        self.sim_run.on_click(g(self._on_simulate))
        self.replay_play.on_click(g(self._on_play))
        self.time_run.on_click(g(self._on_time))
        self.base_run.on_click(g(self._on_place_base))
        self.base_apply.on_click(g(self._on_apply_base))
        self.play_timing.on_click(g(self._on_play_timing))
        self.timeline.on_update(g(lambda e: self._show_time(float(self.timeline.value))))
        self.replay_slider.on_update(g(lambda e: self._show_sample(int(self.replay_slider.value))))
        self.replay_which.on_update(g(lambda e: self._show_sample(int(self.replay_slider.value))))
        self.sim_rules.on_update(
            g(lambda e: setattr(self.surface_image, "image", _surface_image(self.sim_rules.value)))
        )
        self.save.on_click(g(lambda e: self._saved(self.state.save())))
        self.save_as.on_click(g(lambda e: self._saved(self.state.save(self.save_as_text.value.strip() or None))))
        self.download.on_click(g(self._on_download))
        self.upload_project.on_upload(g(self._on_upload_project))
        self.upload_mesh.on_upload(g(self._on_upload_mesh))

    def _selected(self) -> str:
        if self.state.selected_path is None:
            raise StudioError("no path selected; create one with 'New path'")
        return self.state.selected_path

    # -- callbacks ---------------------------------------------------------------------------

    def _on_mesh_click(self, event: Any) -> None:
        message = self.state.pick_ray(np.asarray(event.ray_origin), np.asarray(event.ray_direction))
        self._set_status(message)
        self.view.draw_frames()

    def _on_mode(self, event: Any) -> None:
        label = self.mode.value
        mode = next(m for m in MODES if MODE_LABELS[m] == label)
        self.state.set_mode(mode)

    def _on_select_path(self, event: Any) -> None:
        if self.path_select.value in self.state.path_names():
            self.state.select(self.path_select.value)

    def _on_color_mode(self, event: Any) -> None:
        self.view.color_mode = self.color_mode.value
        if self.color_mode.value == "reachability" and self.state.selected_path:
            self.state.reach(self.state.selected_path)
        self.refresh()

    def _sync_robot_fields(self) -> None:
        """The Robot tab's base fields show the document's base after a change that did not come
        from them (undo, redo, an applied placement, a loaded project); their update callbacks then
        find nothing to change. A change the fields made is left alone: a newer value typed
        meanwhile must not be overwritten."""
        base = np.asarray(self.state.doc.robot.base, dtype=np.float64)
        if self._base_from_fields is not None and np.allclose(base, self._base_from_fields, atol=1e-8):
            return
        bx, by, bz = (round(float(v), 6) for v in base[:3, 3] * 1e3)
        xyz = (bx, by, bz)
        yaw = round(float(np.degrees(np.arctan2(base[1, 0], base[0, 0]))), 6)
        self._base_from_fields = None  # the fields show a change from elsewhere now
        self._syncing = True  # the setters may run the fields' callbacks at once: not an edit
        try:
            if tuple(round(float(v), 6) for v in self.base_xyz.value) != xyz:
                self.base_xyz.value = xyz  # type: ignore[misc]  # viser's setter is untyped
            if round(float(self.base_yaw.value), 6) != yaw:
                self.base_yaw.value = yaw  # type: ignore[misc]
        finally:
            self._syncing = False

    def _on_base(self, event: Any) -> None:
        if self._syncing:
            return
        yaw = np.radians(float(self.base_yaw.value))
        base = np.eye(4)
        base[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        base[:3, 3] = np.asarray(self.base_xyz.value, dtype=np.float64) / 1e3
        self._base_from_fields = base
        self.state.set_robot(base=base)

    def _on_tcp(self, event: Any) -> None:
        tcp = np.asarray(self.state.doc.robot.tcp, dtype=np.float64).copy()
        tcp[2, 3] = float(self.tcp_z.value) / 1e3
        self.state.set_robot(tcp=tcp)

    def _on_check(self, event: Any) -> None:
        name = self._selected()
        report = self.state.reach(name)
        if report is None:
            raise StudioError(f"path {name!r} has no targets to check")
        self.color_mode.value = "reachability"  # type: ignore[misc]  # viser's dropdown setter is untyped
        self.view.color_mode = "reachability"
        self.refresh()
        self._set_status(f"reachability of {name!r}: {report.fraction * 100:.1f} % of {len(report)} targets")

    def _on_pin(self, event: Any) -> None:
        sign = {"free": 0, "+": 1, "-": -1}
        self.state.set_config(sign[self.pin_shoulder.value], sign[self.pin_wrist.value], sign[self.pin_elbow.value])

    def _on_scrub(self, event: Any) -> None:
        if self.q_path is not None and len(self.q_path):
            self._show_target(int(np.clip(self.scrub.value, 0, len(self.q_path) - 1)))

    def _show_target(self, i: int) -> None:
        """The robot at target i: solid where the target is ok, ghosted in the reason's colour where not."""
        name = self.state.selected_path
        if name is None:
            return
        report = self.state.reach(name, compute=False)
        if report is None or i >= len(report):
            return
        failure = None
        if not report.ok[i]:
            d = self.state.derived(name)
            target = d.targets.positions[i] if d is not None else np.zeros(3)
            failure = (str(report.reason[i]), f"target {i}: {report.reason[i]}", target)
            self._set_status(f"target {i}: {report.reason[i]}: {report.detail[i]}")
        self.view.draw_robot(report.q[i], failure)

    def _on_failing(self, event: Any) -> None:
        choice = str(self.failing.value)
        if not choice.startswith("target "):
            return
        i = int(choice.split()[1].rstrip(":"))
        self.scrub.value = i  # type: ignore[misc]  # viser's slider setter is untyped
        self._show_target(i)

    def _on_key_moved(self, key: tuple[str, int, int], position: np.ndarray) -> None:
        try:
            with self.state.lock:
                self.state.move_key_point(*key, position)
            self._set_status(f"moved key point {key[2]} of segment {key[1]}")
        except CadpathError as err:
            self._set_status(f"Refused: {err}")
            self._notify(None, "Refused", str(err), "red")
            self.refresh()

    def _saved(self, path: Path) -> None:
        self._set_status(f"saved {path.name}")
        self.file_md.content = f"Saved to `{path}`"

    # -- simulation and replay -----------------------------------------------------------------

    def _on_simulate(self, event: Any) -> None:
        from cadpath.control.contact import ContactSettings, Gains, metrics_table

        name = self._selected()
        settings = ContactSettings(
            force_setpoint=float(self.sim_force.value),
            tolerance=float(self.sim_tol.value),
            stiffness=float(self.sim_stiff.value) * 1000.0,
            roughness=float(self.sim_rough.value) / 1000.0,
            noise=float(self.sim_noise.value),
            speed=float(self.sim_speed.value) / 1000.0,
            seed=int(self.sim_seed.value),
        )
        gains = Gains(
            float(self.sim_kp.value), float(self.sim_ki.value), float(self.sim_kx.value) / 1000.0, self.sim_rules.value
        )
        if self.state.reach(name) is None:
            raise StudioError(f"path {name!r} has no targets")
        runs = self.state.simulate(name, settings, gains, self.sim_ctrl.value)
        none, ctrl = runs["none"], runs[self.sim_ctrl.value]
        every = max(1, len(none.time) // 2000)  # the plot needs no more than ~2000 points
        self.sim_plot.data = (
            none.discrete_time[::every],
            none.force[::every],
            ctrl.force[::every],
            np.full(len(none.time[::every]), settings.force_setpoint),
        )
        self.sim_md.content = "```\n" + metrics_table(runs) + "\n```"
        self.replay_slider.max = len(none.time) - 1
        self._show_sample(0)
        self._set_status(f"simulated {name!r}: uncontrolled and {self.sim_ctrl.value}")

    def _replay_run(self) -> Any:
        if self.state.simulation is None:
            raise StudioError("run a simulation first")
        runs = self.state.simulation[1]
        return (
            runs["none"]
            if self.replay_which.value == "uncontrolled"
            else next(r for c, r in runs.items() if c != "none")
        )

    def _show_sample(self, k: int) -> None:
        if self.state.simulation is None:
            return
        name = self.state.simulation[0]
        run = self._replay_run()
        k = int(np.clip(k, 0, len(run.time) - 1))
        pos, z, q = self.state.replay_state(name, run, k)
        f = float(run.force_true[k])
        band = run.settings.tolerance
        color = (150, 150, 150) if f <= 0 else ((40, 190, 70) if abs(f - run.setpoint) <= band else (230, 60, 30))
        length = 0.002 + 0.0015 * min(f, 200.0)  # 1.5 mm per newton
        self.server.scene.add_arrows(
            "/sim/force",
            np.array([[pos - z * length, pos]]),
            np.array([color]),
            shaft_radius=0.0012,
            head_radius=0.003,
            head_length=0.006,
        )
        lost = (~run.contact) & (~run.stopped)
        if lost.any():
            idx = np.flatnonzero(lost)[:: max(1, int(lost.sum()) // 400)]
            pts = np.array([self.state.replay_state(name, run, int(i))[0] for i in idx])
            self.server.scene.add_point_cloud(
                "/sim/lost", pts.astype(np.float32), (230, 40, 40), point_size=0.004, point_shape="circle"
            )
        if q is not None:
            self.view.draw_robot(q)
        state = "safety stop" if run.stopped[k] else ("no contact" if f <= 0 else f"{f:.1f} N")
        self._set_status(f"{run.controller} run, discrete time {run.discrete_time[k]:.1f}: {state}")

    def _on_play(self, event: Any) -> None:
        if self.state.simulation is None:
            raise StudioError("run a simulation first")
        fps = 15.0

        def advance() -> bool:
            run = self._replay_run()
            speed = float(self.replay_speed.value.rstrip("x"))
            k = int(self.replay_slider.value) + max(1, int(speed / (fps * run.settings.period)))
            if k >= len(run.time):
                return False
            self.replay_slider.value = k  # type: ignore[misc]  # viser's slider setter is untyped
            self._show_sample(k)
            return True

        self._toggle_playback(advance, fps, "cadpath-replay")

    def _toggle_playback(self, advance: Callable[[], bool], fps: float, name: str) -> None:
        """Play: call ``advance`` (under the state's lock) ``fps`` times a second until it returns
        False; called again while playing, pause."""
        if self._playing is not None and self._playing.is_alive():
            self._stop_play.set()
            return
        self._stop_play = threading.Event()

        def loop() -> None:
            while not self._stop_play.is_set():
                with self.state.lock:
                    if not advance():
                        break
                time.sleep(1.0 / fps)

        self._playing = threading.Thread(target=loop, daemon=True, name=name)
        self._playing.start()

    # -- timing and playback -----------------------------------------------------------------

    def _on_time(self, event: Any) -> None:
        name = self._selected()
        speed, accel = float(self.time_speed.value) / 1e3, float(self.time_accel.value) / 1e3
        cycle = self.state.time_path(name, speed=speed, accel=accel)
        path = cycle.path
        from cadpath.timing import trapezoid_estimate

        estimate = trapezoid_estimate(float(path.s[-1]), speed, accel)
        lines = [
            f"**{name}**: cycle time **{cycle.total:.2f} s** (a trapezoid estimate of the path: {estimate:.2f} s)",
            "",
        ]
        lines += [f"- {part}: {t:.3f} s" for part, t in cycle.parts]
        stretches = path.slow_stretches()
        if stretches:
            lines.append("")
            lines.append("Slower than asked (red on the path):")
            for a, b, what in stretches[:8]:
                low = float(np.min(path.tcp_speed[a : b + 1])) * 1e3
                lines.append(f"- targets {a}-{b}: down to {low:.1f} mm/s, held back by {what}")
        else:
            lines.append(f"\nThe robot holds {speed * 1e3:g} mm/s wherever it is not starting or stopping.")
        self.time_md.content = "\n".join(lines)
        t = path.t
        self.time_plot.data = (t, path.tcp_speed * 1e3, np.full(len(t), speed * 1e3))
        share = np.abs(path.qd) / path.joint_velocity_limits * 100.0
        self.joint_plot.data = (t, *(share[:, j] for j in range(6)), np.full(len(t), 100.0))
        self.timeline.max = max(0.01, round(path.duration, 2))
        self.timeline.value = 0.0  # type: ignore[misc]  # viser's slider setter is untyped
        slow = np.zeros(len(t), dtype=bool)
        for a, b, _ in stretches:
            slow[a : b + 1] = True
        targets = self.state.project.targets(name)
        pts = targets.positions[slow] if slow.any() else np.zeros((0, 3))
        self.server.scene.add_point_cloud(
            "/timing/slow", pts.astype(np.float32), (230, 40, 40), point_size=0.006, point_shape="circle"
        )
        self._set_status(f"timed {name!r}: cycle time {cycle.total:.2f} s, path {path.duration:.2f} s")

    def _show_time(self, at: float) -> None:
        if self.state.timing is None:
            return
        q, k = self.state.timed_joints(at)
        self.view.draw_robot(q)
        path = self.state.timing[1].path
        self._set_status(
            f"program time {at:.2f} s of {path.duration:.2f} s: target {k}, {path.tcp_speed[k] * 1e3:.1f} mm/s"
        )

    def _on_play_timing(self, event: Any) -> None:
        if self.state.timing is None:
            raise StudioError("time the program first ('Time the program')")
        duration = self.state.timing[1].path.duration
        start = 0.0 if float(self.timeline.value) >= duration - 1e-6 else float(self.timeline.value)
        clock = [time.perf_counter(), start]  # wall time and program time at the last frame

        def advance() -> bool:
            rate = float(self.play_rate.value.rstrip("x"))
            now = time.perf_counter()
            at = min(duration, clock[1] + (now - clock[0]) * rate)  # real time, scaled
            clock[:] = [now, at]
            self.timeline.value = round(at, 2)  # type: ignore[misc]  # viser's slider setter is untyped
            self._show_time(at)
            return at < duration

        self._toggle_playback(advance, 20.0, "cadpath-playback")

    def _on_optimize(self, event: Any) -> None:
        name = self._selected()
        before = self.state.reach(name)
        result = self.state.optimize_rotation(
            name, range_deg=float(self.opt_range.value), step_deg=float(self.opt_step.value)
        )
        self.opt_map.image = _optimization_map(result)
        self._draw_map_in_scene(name, result)
        verdict = "a sequence exists" if result.feasible else "blocked: " + "; ".join(result.why.values())
        self.opt_md.content = (
            f"**{name}**: reachable {before.fraction * 100:.1f} % now, {result.report.fraction * 100:.1f} % with the "
            f"optimised rotation ({verdict}).  \nMap: target (right) x angle (up); green reachable, grey not, "
            "black the chosen rotation, blue the pinned angles. *Apply* stores it in the path (undoable). "
            "Click on the map standing behind the cell to pin the tool angle at a target (the search runs again)."
        )
        self._set_status(f"optimised {name!r}: {before.fraction * 100:.1f} % -> {result.report.fraction * 100:.1f} %")

    #: Where the clickable optimisation map stands in the scene: centre [m], width, height [m].
    MAP_CENTRE, MAP_SIZE = (0.35, 0.62, 0.32), (0.7, 0.35)

    def _draw_map_in_scene(self, name: str, result: Any) -> None:
        """The optimisation map as a panel behind the cell; a click on it pins an angle."""
        img = _optimization_map(result, self.state.pins.get(name, {}))
        (cx, cy, cz), (w, h) = self.MAP_CENTRE, self.MAP_SIZE
        handle = self.server.scene.add_image(
            "/opt_map",
            img,
            render_width=w,
            render_height=h,
            wxyz=(np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0),
            position=(cx, cy, cz),
        )
        handle.on_click(self._guard(lambda event: self._on_map_click(event, name, result)))

    def _on_map_click(self, event: Any, name: str, result: Any) -> None:
        (cx, cy, cz), (w, h) = self.MAP_CENTRE, self.MAP_SIZE
        o, d = np.asarray(event.ray_origin, dtype=np.float64), np.asarray(event.ray_direction, dtype=np.float64)
        if abs(d[1]) < 1e-9:
            return
        p = o + (cy - o[1]) / d[1] * d
        u, v = (p[0] - (cx - w / 2)) / w, (p[2] - (cz - h / 2)) / h
        if not (0.0 <= u <= 1.0 and 0.0 <= v <= 1.0):
            return
        cols = _map_columns(len(result.angles_deg))
        target = int(cols[min(len(cols) - 1, int(u * len(cols)))])
        grid = np.asarray(result.grid_deg)
        angle = float(grid[min(len(grid) - 1, int(v * len(grid)))])
        self.state.pin_angle(name, target, angle)
        self._on_optimize(None)
        self._set_status(f"pinned the tool at {angle:+.0f} deg at target {target} of {name!r}; searched again")

    def _on_place_base(self, event: Any) -> None:
        name = self._selected()
        before = self.state.reach(name)
        x = tuple(v / 1e3 for v in self.base_x.value)
        y = tuple(v / 1e3 for v in self.base_y.value)
        result = self.state.place_base(name, x=x, y=y, yaw_deg=tuple(self.base_yaw_range.value))
        heat = result.heat
        z = float(self.state.project.robot().base[2, 3]) + 0.002
        step = min(np.ptp(heat[:, 0]), np.ptp(heat[:, 1])) / max(1.0, np.sqrt(len(heat)) - 1.0) or 0.05
        frac = heat[:, 2]
        colors = np.stack([220 * (1 - frac) + 40 * frac, 60 * (1 - frac) + 190 * frac, 60 + 10 * frac], axis=1)
        self.server.scene.add_mesh_trimesh("/base_heat", _floor_tiles(heat[:, :2], float(step) * 0.92, z, colors))
        self.server.scene.add_frame(
            "/base_best",
            position=(result.x, result.y, z),
            wxyz=_yaw_wxyz(result.yaw_deg),
            axes_length=0.12,
            axes_radius=0.004,
        )
        self.base_md.content = (
            f"**{name}**: reachable {before.fraction * 100:.1f} % from here, **{result.report.fraction * 100:.1f} %** "
            f"from x {result.x * 1e3:.0f} mm, y {result.y * 1e3:.0f} mm, yaw {result.yaw_deg:.1f} deg "
            f"({result.evaluated} placements checked).  \nFloor map: the best reachable share over the yaws at each "
            "point, red 0 % to green 100 %; the axes mark the best placement. *Move the robot there* applies it (undoable)."
        )
        self._set_status(
            f"base placement for {name!r}: {before.fraction * 100:.1f} % -> {result.report.fraction * 100:.1f} %"
        )

    def _on_apply_base(self, event: Any) -> None:
        self.state.apply_base()
        base = np.asarray(self.state.doc.robot.base)
        self._set_status(f"robot moved to x {base[0, 3] * 1e3:.0f} mm, y {base[1, 3] * 1e3:.0f} mm (undo to go back)")

    def _on_apply_rotation(self, event: Any) -> None:
        self.state.apply_rotation()
        self._set_status("applied the optimised tool rotation")

    def _on_approach(self, event: Any) -> None:
        value = float(self.export_approach.value)
        if not 0.0 <= value <= 1000.0:
            raise StudioError(f"approach distance must be between 0 and 1000 mm, got {value:g}")
        self.state.approach = value / 1000.0
        self.view.draw_paths()

    def _on_export(self, event: Any) -> None:
        choice = self.export_frame.value
        frame = None if choice == "(path's frame)" else choice
        name = self._selected()
        home = self.export_home.value.strip()
        options = ExportOptions(
            fmt=self.export_format.value,
            path=name,
            frame=frame,
            speed=float(self.export_speed.value) / 1000.0,
            blend=float(self.export_blend.value) / 1000.0,
            approach=float(self.export_approach.value) / 1000.0,
            arcs=self.export_arcs.value,
            home_deg=parse_joints(home) if home else None,
            payload=float(self.export_payload.value),
            force=bool(self.export_force.value),
            timed_speeds=bool(self.export_timed.value),
            units=self.export_units.value,
            rotation=self.export_rotation.value,
            taught_mm=parse_taught(self.export_taught.value) if self.export_taught.value.strip() else None,
        )
        files = self.state.export_files(options)
        for filename, text in files:
            event.client.send_file_download(filename, text.encode("utf-8"), save_immediately=True)
        self.export_md.content = (
            "Wrote "
            + ", ".join(f"`{f}`" for f, _ in files)
            + (f"  \n{self.state.calibration_report}" if self.state.calibration_report else "")
        )
        self._set_status(f"exported {name!r} as {self.export_format.value}")

    def _on_download(self, event: Any) -> None:
        name = self.state.project.path.name if self.state.project.path else "project.json"
        event.client.send_file_download(name, self.state.project_json().encode("utf-8"), save_immediately=True)

    def _on_upload_project(self, event: Any) -> None:
        up = self.upload_project.value
        self.state.load_json(up.content.decode("utf-8", errors="replace"), up.name)
        self._set_status(f"opened {up.name}")

    def _on_upload_mesh(self, event: Any) -> None:
        up = self.upload_mesh.value
        part, warning = self.state.add_mesh(up.name, up.content, self.mesh_units.value)
        self._set_status(f"added {up.name} to the cell as {part!r}" + (f"; warning: {warning}" if warning else ""))

    # -- refresh -----------------------------------------------------------------------------

    def refresh(self) -> None:
        """Redraw the scene and update the panels from the state."""
        state = self.state
        names = state.path_names()
        self.path_select.options = tuple(names) or ("(none)",)
        self.export_frame.options = ("(path's frame)", *[f.name for f in state.doc.frames], "world")
        if state.selected_path in names and self.path_select.value != state.selected_path:
            self.path_select.value = state.selected_path  # type: ignore[misc]  # viser's dropdown setter is untyped
        need = state.picks_needed()
        help_text = f"**{MODE_LABELS[state.mode]}**"
        if state.mode == "frame":
            help_text += "\n\n" + FRAME_RULES
        if state.mode == "edge":
            parts = ", ".join(state.project.step_parts()) or "none in this cell"
            if state.edge_pick == "one edge":
                help_text += (
                    f"\n\nClick on a STEP part ({parts}) near one of its edges (the dark lines): the segment "
                    "follows that exact edge, the tool on the face you clicked."
                )
            else:
                help_text += (
                    f"\n\nClick on a face of a STEP part ({parts}): a new path {state.edge_pick.split(' of')[0]}."
                )
        elif state.mode != "off":
            help_text += f"\n\nClick on a part: {need} more point{'s' if need != 1 else ''}."
            if state.mode != "frame" and state._continues():
                help_text += " The segment starts at the end of the selected path."
        self.mode_help.content = help_text
        self._sync_robot_fields()
        name = state.selected_path
        if name is not None and self.auto_check.value and state.derived(name) is not None:
            state.reach(name)
        self.view.redraw()
        self._refresh_panels(name)

    def _refresh_panels(self, name: str | None) -> None:
        state = self.state
        if name is None:
            self.segments_md.content = "No path. Choose a mode and click on the cell, or 'New path'."
            self.stats_md.content = ""
            return
        path = state._path(state.doc, name)
        lines = [f"**{name}** (frame {path.frame or 'world'})", ""]
        for i, s in enumerate(path.segments):
            extra = " from surface normals" if s.normals is not None else ""
            if s.kind == "edge":
                extra = f" {s.edge} of {s.part}{' (reversed)' if s.reverse else ''}, face {s.face if s.face is not None else 'planar'}"
            lines.append(f"{i}. {s.kind}{extra}, k = {s.step * 1e3:.2f} mm, {s.spacing}, {s.orientation}")
        self.segments_md.content = "\n".join(lines) if path.segments else f"**{name}**: no segments yet."
        d = state.derived(name)
        if d is None:
            self.stats_md.content = "No targets."
            return
        st = state.stats(name)
        self.stats_md.content = (
            f"**{int(st['targets'])} targets** over {st['length'] * 1e3:.1f} mm  \n"
            f"step min / mean / max: {st['step_min'] * 1e3:.3f} / {st['step_mean'] * 1e3:.3f} / {st['step_max'] * 1e3:.3f} mm  \n"
            f"max chord error: **{float(np.max(d.chord)) * 1e3:.4f} mm** (the robot's straight moves "
            "from the intended curve)  \n"
            f"max target distance: {st['deviation_max'] * 1e3:.4f} mm ({st['deviation_percent_max']:.4f} % of r; "
            "to the surface for curves from surface normals)"
        )
        self.plot.data = (d.targets.s * 1e3, d.chord * 1e3, np.abs(d.deviation) * 1e3)
        if self.view.color_mode == "chord error":
            self.legend.content = f"chord error: green 0 → yellow → red {float(np.max(d.chord)) * 1e3:.4f} mm"
        elif self.view.color_mode == "target distance":
            self.legend.content = f"target distance: green 0 → yellow → red {np.max(np.abs(d.deviation)) * 1e3:.4f} mm"
        elif self.view.color_mode == "reachability":
            self.legend.content = REASON_HELP
        else:
            self.legend.content = "linear blue · arc orange · Nagata (3 points) purple · Nagata (normals) teal"
        report = state.reach(name, compute=False)
        if report is None:
            self.reach_md.content = "Not checked yet."
            self.q_path = None
            self.view.draw_robot(None)
            return
        self.q_path = report.q
        self.scrub.max = max(1, len(report) - 1)
        i = int(np.clip(self.scrub.value, 0, len(report) - 1))
        self._show_target(i)
        bad = report.failing[:200]
        options = tuple(f"target {k}: {report.reason[k]}" for k in bad) or ("(none)",)
        if tuple(self.failing.options) != options:
            self.failing.options = options
        text = report.summary(max_rows=15).replace("\n", "  \n")
        self.reach_md.content = text


def run_studio(
    project: str | Path,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    block: bool = True,
    allow_origins: tuple[str, ...] = (),
) -> Studio:
    """Start the studio on a project file; blocks until interrupted when ``block``."""
    if host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("binding the studio to %s makes it reachable from other machines", host)
        print(f"warning: the studio is bound to {host}, reachable from other machines; it asks for a token", flush=True)
    state = StudioState.open(project)
    if state.offered_recovery is not None:
        print(
            f"unsaved work from {state.recovery_time()} found in {state.offered_recovery}; "
            "the studio asks whether to restore it",
            flush=True,
        )
    studio = Studio(state, host=host, port=port, allow_origins=allow_origins)
    print(f"cadpath studio on {studio.url()} ({project})", flush=True)
    if block:
        stop = threading.Event()
        try:
            while not stop.is_set():
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            studio.server.stop()
    return studio
