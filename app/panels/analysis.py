"""The analysis tabs: Optimise (tool rotation and base placement, with the maps in the scene),
Timing (cycle time, plots and real-time playback) and Simulate (the force-controlled contact run
against the uncontrolled one, replayed)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import viser.uplot as uplot

from cadpath.options import CONTROLLERS, RULE_BASES

from ..state import StudioError
from .binding import Panel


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


class OptimisePanel(Panel):
    #: Where the clickable optimisation map stands in the scene: centre [m], width, height [m].
    MAP_CENTRE, MAP_SIZE = (0.35, 0.62, 0.32), (0.7, 0.35)

    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        gui.add_markdown("Turn the tool about its own axis so that the robot reaches the path.")
        self.opt_range = gui.add_number("Range (± deg)", initial_value=180.0, min=0.0, max=180.0, step=5.0)
        self.opt_step = gui.add_number("Step (deg)", initial_value=5.0, min=0.5, max=90.0, step=0.5)
        self.opt_run = gui.add_button("Run optimisation")
        self.opt_apply = gui.add_button("Apply to the path")
        self.opt_md = gui.add_markdown("Not run yet.")
        self.opt_map = gui.add_image(np.full((8, 8, 3), 255, dtype=np.uint8), format="png")
        gui.add_markdown("**Base placement**: where to put the robot (z up, at its height) for the paths weighed.")
        self.base_weigh = gui.add_dropdown(
            "Weigh", WEIGHINGS, initial_value=WEIGHINGS[0], hint="every path with segments, or the selected one"
        )
        self.base_x = gui.add_vector2("Base x from, to (mm)", initial_value=(-300.0, 300.0), step=10.0)
        self.base_y = gui.add_vector2("Base y from, to (mm)", initial_value=(-300.0, 300.0), step=10.0)
        self.base_yaw_range = gui.add_vector2("Base yaw from, to (deg)", initial_value=(-180.0, 180.0), step=5.0)
        self.base_run = gui.add_button("Run base placement")
        self.base_apply = gui.add_button("Move the robot there")
        self.base_md = gui.add_markdown("Not run yet.")
        self.job_cancel = gui.add_button("Cancel the search", color="red")
        # the searches run off the document's lock: the other tabs are answered meanwhile
        self.opt_run.on_click(studio.unlocked(self._on_optimize))
        self.opt_apply.on_click(g(self._on_apply_rotation))
        self.base_run.on_click(studio.unlocked(self._on_place_base))
        self.base_apply.on_click(g(self._on_apply_base))
        self.job_cancel.on_click(
            g(lambda event: self.studio.set_status(f"cancelling {self.state.analysis.cancel_job()}"))
        )

    def _progress(self, what: str, done: float) -> None:
        self.studio.set_status(f"{what}: {done * 100:.0f} % (Cancel the search stops it)")

    def _on_optimize(self, event: Any) -> None:
        with self.state.lock:
            name = self.studio.selected()
            before = self.state.results.reach(name)
        self.studio.set_status(f"searching the tool rotation of {name!r}")
        result = self.state.analysis.optimize_rotation(
            name,
            range_deg=float(self.opt_range.value),
            step_deg=float(self.opt_step.value),
            on_progress=self._progress,
        )
        with self.state.lock:
            self._show_rotation(name, before, result)

    def _show_rotation(self, name: str, before: Any, result: Any) -> None:
        self.opt_map.image = _optimization_map(result)
        self._draw_map_in_scene(name, result)
        verdict = "a sequence exists" if result.feasible else "blocked: " + "; ".join(result.why.values())
        self.opt_md.content = (
            f"**{name}**: reachable {before.fraction * 100:.1f} % now, {result.report.fraction * 100:.1f} % with the "
            f"optimised rotation ({verdict}).  \nMap: target (right) x angle (up); green reachable, grey not, "
            "black the chosen rotation, blue the pinned angles. *Apply* stores it in the path (undoable). "
            "Click on the map standing behind the cell to pin the tool angle at a target (the search runs again)."
        )
        self.studio.set_status(
            f"optimised {name!r}: {before.fraction * 100:.1f} % -> {result.report.fraction * 100:.1f} %"
        )

    #: Where the clickable optimisation map stands in the scene: centre [m], width, height [m].
    MAP_CENTRE, MAP_SIZE = (0.35, 0.62, 0.32), (0.7, 0.35)

    def _draw_map_in_scene(self, name: str, result: Any) -> None:
        """The optimisation map as a panel behind the cell; a click on it pins an angle."""
        img = _optimization_map(result, self.state.analysis.pins.get(name, {}))
        (cx, cy, cz), (w, h) = self.MAP_CENTRE, self.MAP_SIZE
        handle = self.studio.server.scene.add_image(
            "/opt_map",
            img,
            render_width=w,
            render_height=h,
            wxyz=(np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0),
            position=(cx, cy, cz),
        )
        handle.on_click(self.studio.unlocked(lambda event: self._on_map_click(event, name, result)))
        state = self.state
        self.studio.view.overlays.show("optimisation map", lambda: state.results.result_key([name]), [handle])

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
        with self.state.lock:
            self.state.analysis.pin_angle(name, target, angle)
        self._on_optimize(None)
        self.studio.set_status(f"pinned the tool at {angle:+.0f} deg at target {target} of {name!r}; searched again")

    def _on_place_base(self, event: Any) -> None:
        with self.state.lock:
            if self.base_weigh.value == WEIGHINGS[0]:
                names = [p.name for p in self.state.doc.paths if p.segments]
                if not names:
                    raise StudioError("no path has segments to weigh; build one first (Build tab)")
            else:
                names = [self.studio.selected()]
            reports = [self.state.results.reach(n) for n in names]
            total = sum(len(r) for r in reports)
            before = sum(int(r.ok.sum()) for r in reports) / total if total else 0.0
        x = tuple(v / 1e3 for v in self.base_x.value)
        y = tuple(v / 1e3 for v in self.base_y.value)
        what = ", ".join(repr(n) for n in names)
        self.studio.set_status(f"searching the base placement for {what}")
        result = self.state.analysis.place_base(
            names, x=x, y=y, yaw_deg=tuple(self.base_yaw_range.value), on_progress=self._progress
        )
        with self.state.lock:
            self._show_base(what, before, result)

    def _show_base(self, name: str, before: float, result: Any) -> None:
        heat = result.heat
        z = float(self.state.project.robot().base[2, 3]) + 0.002
        step = min(np.ptp(heat[:, 0]), np.ptp(heat[:, 1])) / max(1.0, np.sqrt(len(heat)) - 1.0) or 0.05
        frac = heat[:, 2]
        colors = np.stack([220 * (1 - frac) + 40 * frac, 60 * (1 - frac) + 190 * frac, 60 + 10 * frac], axis=1)
        tiles = self.studio.server.scene.add_mesh_trimesh(
            "/base_heat", _floor_tiles(heat[:, :2], float(step) * 0.92, z, colors)
        )
        weighed = (
            [n.strip() for n in self.state.analysis.base_search.paths.split(",")]
            if self.state.analysis.base_search
            else []
        )
        state = self.state
        best = self.studio.server.scene.add_frame(
            "/base_best",
            position=(result.x, result.y, z),
            wxyz=_yaw_wxyz(result.yaw_deg),
            axes_length=0.12,
            axes_radius=0.004,
        )
        # the map belongs to the paths it weighed (not to where the robot stands: moving it there keeps it)
        self.studio.view.overlays.show(
            "base placement", lambda: state.results.result_key(weighed, base=False), [tiles, best]
        )
        self.base_md.content = (
            f"**{name}**: reachable {before * 100:.1f} % from here, **{result.fraction * 100:.1f} %** "
            f"from x {result.x * 1e3:.0f} mm, y {result.y * 1e3:.0f} mm, yaw {result.yaw_deg:.1f} deg "
            f"({result.evaluated} placements checked).  \nFloor map: the best reachable share over the yaws at each "
            "point, red 0 % to green 100 %; the axes mark the best placement. *Move the robot there* applies it (undoable)."
        )
        self.studio.set_status(f"base placement for {name}: {before * 100:.1f} % -> {result.fraction * 100:.1f} %")

    def _on_apply_base(self, event: Any) -> None:
        self.state.analysis.apply_base()
        base = np.asarray(self.state.doc.robot.base)
        self.studio.set_status(
            f"robot moved to x {base[0, 3] * 1e3:.0f} mm, y {base[1, 3] * 1e3:.0f} mm (undo to go back)"
        )

    def _on_apply_rotation(self, event: Any) -> None:
        self.state.analysis.apply_rotation()
        self.studio.set_status("applied the optimised tool rotation")


#: What the base placement weighs.
WEIGHINGS = ("all paths", "the selected path")
#: Frames of a playback kept as (server clock [s], program time [s]) for checking its rate.
PLAYBACK_LOG = 10_000
#: Slow stretches listed in the Timing summary (the CLI lists them all).
MAX_SLOWDOWNS = 20


class TimingPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        self.playback_log: list[tuple[float, float]] = []
        """The last playback's frames: (the server's clock [s], the program time it showed [s])."""
        gui, g = studio.server.gui, studio.guard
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
                *(uplot.Series(label=f"joint {j + 1} (%)", stroke=c, width=1.5) for j, c in enumerate(joint_colors)),
                uplot.Series(label="limit (100 %)", stroke="#000000", width=1, dash=(6.0, 4.0)),
            ),
            title="Joint speed as a share of its limit",
            aspect=1.8,
            scales={"x": {"time": False}},
        )
        self.play_rate = gui.add_dropdown("Playback", ("0.25x", "0.5x", "1x", "2x", "4x"), initial_value="1x")
        self.play_timing = gui.add_button("Play / pause program")
        self.timeline = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        self.time_run.on_click(g(self._on_time))
        self.program_md = gui.add_markdown("")
        self.play_timing.on_click(g(self._on_play_timing))
        self.timeline.on_update(g(lambda e: self._show_time(float(self.timeline.value))))

    def _on_time(self, event: Any) -> None:
        name = self.studio.selected()
        speed, accel = float(self.time_speed.value) / 1e3, float(self.time_accel.value) / 1e3
        cycle = self.state.analysis.time_path(name, speed=speed, accel=accel)
        path = cycle.path
        from cadpath.timing import trapezoid_estimate

        estimate = trapezoid_estimate(float(path.s[-1]), speed, accel)
        lines = [
            f"**{name}**: cycle time **{cycle.total:.2f} s** (a trapezoid estimate of the path: {estimate:.2f} s)",
            "",
        ]
        lines += [f"- {part}: {t:.3f} s" for part, t in cycle.parts]
        slowdowns = path.slowdowns()
        lines.append("")
        lines.append(f"Slower than {speed * 1e3:g} mm/s (red on the path), every stretch:")
        lines += [f"- {d.describe(speed)}" for d in slowdowns[:MAX_SLOWDOWNS]]
        if len(slowdowns) > MAX_SLOWDOWNS:
            lines.append(f"- and {len(slowdowns) - MAX_SLOWDOWNS} more (`cadpath time` lists them all)")
        if not [d for d in slowdowns if d.where == "path"]:
            lines.append(f"\nThe robot holds {speed * 1e3:g} mm/s wherever it is not starting or stopping.")
        self.time_md.content = "\n".join(lines)
        t = path.t
        self.time_plot.data = (t, path.tcp_speed * 1e3, np.full(len(t), speed * 1e3))
        share = np.abs(path.qd) / path.joint_velocity_limits * 100.0
        self.joint_plot.data = (t, *(share[:, j] for j in range(6)), np.full(len(t), 100.0))
        self.timeline.max = max(0.01, round(path.duration, 2))
        self.timeline.value = 0.0
        slow = np.zeros(len(t), dtype=bool)
        for d in slowdowns:
            if d.where == "path":
                slow[d.first : d.last + 1] = True
        targets = self.state.project.targets(name)
        pts = targets.positions[slow] if slow.any() else np.zeros((0, 3))
        slow_nodes = self.studio.server.scene.add_point_cloud(
            "/timing/slow", pts.astype(np.float32), (230, 40, 40), point_size=0.006, point_shape="circle"
        )
        state = self.state
        self.studio.view.overlays.show("timing", lambda: state.results.result_key([name]), [slow_nodes])
        self.studio.set_status(f"timed {name!r}: cycle time {cycle.total:.2f} s, path {path.duration:.2f} s")

    def _show_time(self, at: float) -> None:
        if self.state.analysis.timing is None:
            return
        q, k = self.state.analysis.timed_joints(at)
        self.studio.view.draw_robot(q)
        path = self.state.analysis.timing.cycle.path
        self.studio.set_status(
            f"program time {at:.2f} s of {path.duration:.2f} s: target {k}, {path.tcp_speed[k] * 1e3:.1f} mm/s"
        )

    def refresh(self) -> None:
        planned = self.state.program.planned
        if planned is None:
            self.program_md.content = "The whole station's program: plan it in the Program tab."
            return
        plan = planned.plan
        stale = " (of an earlier document: plan it again)" if self.state.program.stale() else ""
        lines = [f"**The whole program{stale}: {plan.total:.2f} s**, part by part:", ""]
        self.program_md.content = "\n".join(lines + [f"- {what}: {t:.3f} s" for what, t in plan.parts_times])

    def _on_play_timing(self, event: Any) -> None:
        if self.state.analysis.timing is None:
            raise StudioError("time the program first ('Time the program')")
        duration = self.state.analysis.timing.cycle.path.duration
        start = 0.0 if float(self.timeline.value) >= duration - 1e-6 else float(self.timeline.value)
        clock = [time.perf_counter(), start]  # wall time and program time at the last frame
        self.playback_log = [(clock[0], start)]

        def advance() -> bool:
            rate = float(self.play_rate.value.rstrip("x"))
            now = time.perf_counter()
            at = min(duration, clock[1] + (now - clock[0]) * rate)  # real time, scaled
            clock[:] = [now, at]
            if len(self.playback_log) < PLAYBACK_LOG:
                self.playback_log.append((now, at))
            self.timeline.value = round(at, 2)
            self._show_time(at)
            return at < duration

        self.studio.toggle_playback(advance, 20.0, "cadpath-playback")


class SimulatePanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        self.sim_force = gui.add_number("Set-point (N)", initial_value=10.0, min=0.1, max=500.0, step=0.5)
        self.sim_tol = gui.add_number("Tolerance (N)", initial_value=3.0, min=0.0, max=100.0, step=0.5)
        self.sim_stiff = gui.add_number("Stiffness (N/mm)", initial_value=50.0, min=0.1, max=10000.0, step=1.0)
        self.sim_rough = gui.add_number("Irregularity (mm)", initial_value=0.4, min=0.0, max=5.0, step=0.05)
        self.sim_noise = gui.add_number("Sensor noise (N)", initial_value=0.3, min=0.0, max=20.0, step=0.1)
        self.sim_speed = gui.add_number("Path speed (mm/s)", initial_value=10.0, min=0.1, max=500.0, step=1.0)
        self.sim_ctrl = gui.add_dropdown("Controller", CONTROLLERS[:0:-1], initial_value="fuzzy-pi")
        self.sim_rules = gui.add_dropdown("Rule base", RULE_BASES, initial_value="paper")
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
        self.sim_run.on_click(g(self._on_simulate))
        self.replay_play.on_click(g(self._on_play))
        self.replay_slider.on_update(g(lambda e: self._show_sample(int(self.replay_slider.value))))
        self.replay_which.on_update(g(lambda e: self._show_sample(int(self.replay_slider.value))))
        self.sim_rules.on_update(
            g(lambda e: setattr(self.surface_image, "image", _surface_image(self.sim_rules.value)))
        )

    def _on_simulate(self, event: Any) -> None:
        from cadpath.control.contact import ContactSettings, Gains, metrics_table

        name = self.studio.selected()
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
        if self.state.results.reach(name) is None:
            raise StudioError(f"path {name!r} has no targets")
        runs = self.state.analysis.simulate(name, settings, gains, self.sim_ctrl.value)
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
        self.studio.set_status(f"simulated {name!r}: uncontrolled and {self.sim_ctrl.value}")

    def _replay_run(self) -> Any:
        if self.state.analysis.simulation is None:
            raise StudioError("run a simulation first")
        runs = self.state.analysis.simulation.runs
        return (
            runs["none"]
            if self.replay_which.value == "uncontrolled"
            else next(r for c, r in runs.items() if c != "none")
        )

    def _show_sample(self, k: int) -> None:
        if self.state.analysis.simulation is None:
            return
        name = self.state.analysis.simulation.path
        run = self._replay_run()
        k = int(np.clip(k, 0, len(run.time) - 1))
        pos, z, q = self.state.analysis.replay_state(name, run, k)
        f = float(run.force_true[k])
        band = run.settings.tolerance
        color = (150, 150, 150) if f <= 0 else ((40, 190, 70) if abs(f - run.setpoint) <= band else (230, 60, 30))
        length = 0.002 + 0.0015 * min(f, 200.0)  # 1.5 mm per newton
        arrow = self.studio.server.scene.add_arrows(
            "/sim/force",
            np.array([[pos - z * length, pos]]),
            np.array([color]),
            shaft_radius=0.0012,
            head_radius=0.003,
            head_length=0.006,
        )
        if "simulation" not in self.studio.view.overlays.shown:
            doc_state = self.state
            self.studio.view.overlays.show(
                "simulation", lambda: doc_state.results.result_key([name], base=False), [arrow]
            )
        else:
            self.studio.view.overlays.add("simulation", arrow)
        lost = (~run.contact) & (~run.stopped)
        if lost.any():
            idx = np.flatnonzero(lost)[:: max(1, int(lost.sum()) // 400)]
            pts = np.array([self.state.analysis.replay_state(name, run, int(i))[0] for i in idx])
            lost_nodes = self.studio.server.scene.add_point_cloud(
                "/sim/lost", pts.astype(np.float32), (230, 40, 40), point_size=0.004, point_shape="circle"
            )
            self.studio.view.overlays.add("simulation", lost_nodes)
        if q is not None:
            self.studio.view.draw_robot(q)
        state = "safety stop" if run.stopped[k] else ("no contact" if f <= 0 else f"{f:.1f} N")
        self.studio.set_status(f"{run.controller} run, discrete time {run.discrete_time[k]:.1f}: {state}")

    def _on_play(self, event: Any) -> None:
        if self.state.analysis.simulation is None:
            raise StudioError("run a simulation first")
        fps = 15.0

        def advance() -> bool:
            run = self._replay_run()
            speed = float(self.replay_speed.value.rstrip("x"))
            k = int(self.replay_slider.value) + max(1, int(speed / (fps * run.settings.period)))
            if k >= len(run.time):
                return False
            self.replay_slider.value = k
            self._show_sample(k)
            return True

        self.studio.toggle_playback(advance, fps, "cadpath-replay")
