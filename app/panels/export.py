"""The Export tab: the program's format, frame, speeds, approach, home, tool and calibration."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser.uplot as uplot

from cadpath.export import ExportOptions
from cadpath.export.calibration import parse_joints, parse_taught
from cadpath.limits import APPROACH
from cadpath.options import ARCS, ROTATIONS, TABLE_UNITS

from ..state import StudioError
from .binding import Panel


class ExportPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        from cadpath.export import formats

        self.what = gui.add_markdown("")
        """Which path, frame and file the download writes (kept current)."""
        self.export_format = gui.add_dropdown("Format", tuple(formats()), initial_value=self.offered_formats()[0])
        self.export_frame = gui.add_dropdown(
            "Frame", ("(path's frame)", *[f.name for f in self.state.doc.frames], "world")
        )
        self.export_speed = gui.add_number("Speed (mm/s)", initial_value=50.0, min=0.1, max=5000.0, step=1.0)
        self.export_blend = gui.add_number("Blend radius (mm)", initial_value=2.0, min=0.0, max=100.0, step=0.1)
        self.export_units = gui.add_dropdown("Table units", TABLE_UNITS, initial_value="mm")
        self.export_rotation = gui.add_dropdown("Table rotation", ROTATIONS)
        self.export_approach = self.bind(
            gui.add_number("Approach / retract (mm)", initial_value=20.0, step=1.0),
            lambda: round(self.state.analysis.approach * 1e3, 6),
            self._set_approach,
        )
        self.export_arcs = gui.add_dropdown("Arcs", ARCS, initial_value="circular")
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
        self.export_button.on_click(g(self._on_export))
        self.executed_button = gui.add_button("Check the executed motion")
        """The program as the controller runs it, blends included, against the CAD."""
        self.executed_md = gui.add_markdown("")
        self.executed_plot = gui.add_uplot(
            data=(np.zeros(2), np.zeros(2)),
            series=(
                uplot.Series(label="along the motion (mm)"),
                uplot.Series(label="distance from the CAD (mm)", stroke="#d06000", width=2),
            ),
            title="Executed motion: the TCP's distance from the intended curve, blends included",
            aspect=1.6,
            scales={"x": {"time": False}},
        )
        self.executed_button.on_click(g(self._on_executed))
        for handle in (self.export_format, self.export_frame):
            handle.on_update(g(lambda e: self.refresh()))

    def _on_executed(self, event: Any) -> None:
        run = self.state.analysis.check_executed(self._options())
        res = run.result
        pts = res.trajectory.points
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]) * 1e3
        self.executed_plot.data = (along, res.distance * 1e3)
        top = max(float(res.largest) * 1e3 * 1.1, 0.001)
        self.executed_plot.scales = {"x": {"time": False}, "y": {"auto": False, "range": (0.0, top)}}
        worst = int(np.argmax(res.per_move)) if len(res.per_move) else 0
        self.executed_md.content = (
            f"**Executed motion** of **{run.path}** as {run.fmt} (blends as the controller runs them): "
            f"largest distance from the CAD **{res.largest * 1e3:.4f} mm** (move {worst}), against the "
            f"targets' chord error {run.chord * 1e3:.4f} mm. The motion is drawn in orange.\n\n"
            + (
                f"**Cycle time as the controller runs it: {run.time.total:.3f} s** "
                f"({run.time.stops} exact stops; blended runs timed along this motion under the arm's limits, "
                "joint moves as the program commands them):\n\n"
                + "\n".join(f"- {what}: {t:.3f} s" for what, t in run.time.parts)
                + "".join(f"\n- note: {n}" for n in run.time.notes)
                if run.time is not None
                else f"The program could not be timed: {run.time_problem}"
            )
        )
        line = self.studio.server.scene.add_line_segments(
            "/overlays/executed",
            np.stack([run.world[:-1], run.world[1:]], axis=1).astype(np.float32),
            (255, 120, 0),
            thickness=0.0015,
            thickness_units="world",
        )
        state = self.state
        self.studio.view.overlays.show("executed motion", lambda: state.results.result_key([run.path]), [line])
        self.studio.set_status(f"executed motion of {run.path!r}: largest distance {res.largest * 1e3:.4f} mm")

    def _options(self) -> ExportOptions:
        choice = self.export_frame.value
        frame = None if choice == "(path's frame)" else choice
        name = self.studio.selected()
        home = self.export_home.value.strip()
        return ExportOptions(
            fmt=self.export_format.value,
            path=name,
            frame=frame,
            speed=float(self.export_speed.value) / 1000.0,
            blend=float(self.export_blend.value) / 1000.0,
            approach=self.state.analysis.approach,
            arcs=self.export_arcs.value,
            home_deg=parse_joints(home) if home else None,
            payload=float(self.export_payload.value),
            force=bool(self.export_force.value),
            timed_speeds=bool(self.export_timed.value),
            units=self.export_units.value,
            rotation=self.export_rotation.value,
            taught_mm=parse_taught(self.export_taught.value) if self.export_taught.value.strip() else None,
        )

    def _on_export(self, event: Any) -> None:
        options = self._options()
        name = options.path
        files = self.state.analysis.export_files(options)
        for filename, text in files:
            event.client.send_file_download(filename, text.encode("utf-8"), save_immediately=True)
        self.export_md.content = (
            "Wrote "
            + ", ".join(f"`{f}`" for f, _ in files)
            + (f"  \n{self.state.analysis.calibration_report}" if self.state.analysis.calibration_report else "")
        )
        self.studio.set_status(f"exported {name!r} as {self.export_format.value}")

    def _set_approach(self, value: Any) -> str:
        mm = float(value)
        self.state.analysis.approach = APPROACH.check(mm / 1e3, StudioError)
        self.studio.view.draw_paths()
        return f"approach / retract {mm:g} mm"

    def offered_formats(self) -> tuple[str, ...]:
        """The formats that suit the project's arm: its vendor's programs, then every table."""
        from cadpath.export.registry import suited
        from cadpath.robot.models import spec

        return suited(spec(self.state.doc.robot.model).vendor)

    def refresh(self) -> None:
        frames = ("(path's frame)", *[f.name for f in self.state.doc.frames], "world")
        if tuple(self.export_frame.options) != frames:
            self.export_frame.options = frames
        offered = self.offered_formats()
        listed = tuple(sorted(offered))  # as the list always showed them
        if tuple(self.export_format.options) != listed:
            keep = self.export_format.value if self.export_format.value in offered else offered[0]
            self.export_format.options = listed
            self.export_format.value = keep
        text = self.describe()
        if self.what.content != text:
            self.what.content = text

    def _arm_label(self) -> str:
        from cadpath.robot.models import spec

        return spec(self.state.doc.robot.model).label

    def describe(self) -> str:
        """What *Download program* writes: the path (the one shown in the other tabs), its frame
        and the file name."""
        from cadpath.export import extension
        from cadpath.export.usecase import file_stem

        name = self.state.document.selected_path
        if name is None:
            return "**Writes:** nothing yet: no path (Station tab: New path)."
        path = self.state.document.path(name)
        if not path.segments:
            return f"**Writes:** nothing: path **{name}** has no segments yet (Build tab)."
        choice = str(self.export_frame.value)
        frame = (path.frame or "world") if choice == "(path's frame)" else choice
        fmt = str(self.export_format.value)
        d = self.state.results.derived(name)
        count = f", {len(d.targets)} targets" if d is not None else ""
        return (
            f"**Writes:** path **{name}**{count}, in work frame **{frame}**, as {fmt} "
            f"to `{file_stem(name, fmt)}{extension(fmt)}`"
            + (" and its `.dat`" if fmt == "krl" else "")
            + f", checked on the {self._arm_label()}"
        )
