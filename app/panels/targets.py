"""The Targets tab: colouring, legend, statistics and the error plot of the selected path, its
failing targets, and the Nagata accuracy tables."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser.uplot as uplot

from cadpath.path.kinds import KINDS
from cadpath.path.tables import table1_sections, table2_sections

from ..state import COLOR_MODES
from .base import Panel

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


def kind_legend() -> str:
    return " · ".join(f"{k.label} rgb{k.color}" for k in KINDS)


class TargetsPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        self.color_mode = gui.add_dropdown("Colour by", COLOR_MODES, initial_value="segment kind")

        @self.color_mode.on_update
        @g
        def _(event: Any) -> None:
            self.studio.view.color_mode = self.color_mode.value
            if self.color_mode.value == "reachability" and self.state.selected_path:
                self.state.reach(self.state.selected_path)
            self.studio.refresh()

        self.legend = gui.add_markdown("")
        self.stats_md = gui.add_markdown("")
        self.failing = gui.add_dropdown("Failing targets", ("(none)",), hint="choose one to move the robot there")

        @self.failing.on_update
        @g
        def _(event: Any) -> None:
            choice = str(self.failing.value)
            if not self._setting and choice.startswith("target "):
                self.studio.robot.show_target(int(choice.split()[1].rstrip(":")), move_slider=True)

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
        self._plotted: Any = None
        self._setting = False

    def refresh(self) -> None:
        state, name = self.state, self.state.selected_path
        d = state.derived(name) if name is not None else None
        if d is None:
            self.stats_md.content = "No targets."
            return
        st = state.stats(name or "")
        self.stats_md.content = (
            f"**{int(st['targets'])} targets** over {st['length'] * 1e3:.1f} mm  \n"
            f"step min / mean / max: {st['step_min'] * 1e3:.3f} / {st['step_mean'] * 1e3:.3f} / {st['step_max'] * 1e3:.3f} mm  \n"
            f"max chord error: **{float(np.max(d.chord)) * 1e3:.4f} mm** (the robot's straight moves "
            "from the intended curve)  \n"
            f"max target distance: {st['deviation_max'] * 1e3:.4f} mm ({st['deviation_percent_max']:.4f} % of r; "
            "to the surface for curves from surface normals)"
        )
        if self._plotted is not d:  # the plot's data is sent only when it changes
            self.plot.data = (d.targets.s * 1e3, d.chord * 1e3, np.abs(d.deviation) * 1e3)
            self._plotted = d
        mode = self.studio.view.color_mode
        if mode == "chord error":
            self.legend.content = f"chord error: green 0 → yellow → red {float(np.max(d.chord)) * 1e3:.4f} mm"
        elif mode == "target distance":
            self.legend.content = f"target distance: green 0 → yellow → red {np.max(np.abs(d.deviation)) * 1e3:.4f} mm"
        elif mode == "reachability":
            self.legend.content = REASON_HELP
        else:
            self.legend.content = kind_legend()
        report = state.reach(name or "", compute=False)
        bad = report.failing[:200] if report is not None else []
        options = tuple(f"target {k}: {report.reason[k]}" for k in bad) or ("(none)",)
        if tuple(self.failing.options) != options:
            self._setting = True  # viser resets the value to the first option: not a choice
            try:
                self.failing.options = options
            finally:
                self._setting = False
