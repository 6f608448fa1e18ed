"""The Build tab: the build mode and its help, the settings of new segments (and of the selected
path's), undo and redo."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cadpath.options import ORIENTATIONS, PROJECTIONS, SPACINGS, TOOL_X_MODES

from ..state.studio import EDGE_PICKS, FRAME_RULES, MODE_LABELS, MODES
from .base import Panel


class BuildPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g, state = studio.server.gui, studio.guard, self.state
        self.mode = gui.add_dropdown("Mode", tuple(MODE_LABELS[m] for m in MODES), initial_value=MODE_LABELS["off"])

        @self.mode.on_update
        @g
        def _(event: Any) -> None:
            mode = next(m for m in MODES if MODE_LABELS[m] == self.mode.value)
            if mode != state.mode:
                state.set_mode(mode)
                self.studio.set_status(f"mode: {MODE_LABELS[mode]}" + ("" if mode == "off" else "; click on the cell"))

        self.help = gui.add_markdown("")
        first = self._first_segment
        # no min or max on the typed fields: the state refuses a bad value with the reason
        self.step_mm = self.bind(
            gui.add_number("Step k (mm)", initial_value=state.step * 1e3, step=0.1),
            lambda: (first("step") or state.step) * 1e3,
            lambda v: self._set("step k", step=float(v) / 1e3),
        )
        self.tolerance_mm = self.bind(
            gui.add_number("Chord tolerance (mm)", initial_value=0.0, step=0.001, hint="0: the step k alone"),
            lambda: (first("tolerance", missing=state.tolerance) or 0.0) * 1e3,
            lambda v: self._set("chord tolerance", tolerance=float(v) / 1e3),
        )
        self.spacing = self.bind(
            gui.add_dropdown("Spacing", SPACINGS, initial_value=state.spacing),
            lambda: first("spacing") or state.spacing,
            lambda v: self._set("spacing", spacing=v),
            typed=False,
        )
        self.orientation = self.bind(
            gui.add_dropdown("Orientation", ORIENTATIONS, initial_value=state.orientation),
            lambda: first("orientation") or state.orientation,
            lambda v: self._set("orientation", orientation=v),
            typed=False,
        )
        self.projection = self.bind(
            gui.add_dropdown("Projection", PROJECTIONS, initial_value=state.projection),
            lambda: first("projection") or state.projection,
            lambda v: self._set("projection", projection=v),
            typed=False,
        )
        self.edge_pick = gui.add_dropdown("Edge pick", EDGE_PICKS, initial_value=state.edge_pick)
        self.edge_pick.on_update(g(lambda e: state.set_edge_pick(self.edge_pick.value)))
        self.tool_x = self.bind(
            gui.add_dropdown("Tool x", TOOL_X_MODES, initial_value="keys"),
            lambda: first("tool_x") or state.process.get("tool_x", "keys"),
            lambda v: self._set("tool x", process={"tool_x": v}),
            typed=False,
        )
        for key, label in (("lead_deg", "Lead (deg)"), ("tilt_deg", "Tilt (deg)"), ("spin_deg", "Spin (deg)")):
            handle = self.bind(gui.add_number(label, initial_value=0.0, step=1.0), *self._angle_field(key))
            setattr(self, key.replace("_deg", ""), handle)
        self.undo = gui.add_button("Undo")
        self.redo = gui.add_button("Redo")

        @self.undo.on_click
        @g
        def _(event: Any) -> None:
            self.studio.set_status(f"Undo: {state.undo()}")

        @self.redo.on_click
        @g
        def _(event: Any) -> None:
            self.studio.set_status(f"Redo: {state.redo()}")

        cancel = gui.add_button("Cancel picks")

        @cancel.on_click
        @g
        def _(event: Any) -> None:
            state.set_mode(state.mode)
            self.studio.set_status("picks cancelled")

        delete = gui.add_button("Delete last segment")

        @delete.on_click
        @g
        def _(event: Any) -> None:
            name = self.studio.selected()
            state.delete_last_segment(name)
            self.studio.set_status(f"deleted the last segment of {name!r} (undo to bring it back)")

    def _angle_field(self, key: str) -> tuple[Callable[[], Any], Callable[[Any], str]]:
        def read() -> Any:
            return self._first_segment(key, missing=self.state.process.get(key, 0.0)) or 0.0

        def write(value: Any) -> str:
            return self._set(key.replace("_deg", ""), process={key: float(value)})

        return read, write

    def _first_segment(self, key: str, missing: Any = None) -> Any:
        """A setting of the selected path's first segment (what the field edits), else ``missing``."""
        name = self.state.selected_path
        if name is None:
            return missing
        segments = self.state._path(self.state.doc, name).segments
        return getattr(segments[0], key) if segments else missing

    def _set(self, what: str, **options: Any) -> str:
        self.state.set_segment_options(**options)
        (value,) = options.values()
        if isinstance(value, dict):
            (value,) = value.values()
        where = f" (and path {self.state.selected_path!r})" if self.state.selected_path else ""
        return (
            f"{what} set to {value:g} for new segments{where}"
            if isinstance(value, float)
            else (f"{what} set to {value} for new segments{where}")
        )

    def refresh(self) -> None:
        state = self.state
        label = MODE_LABELS[state.mode]
        if self.mode.value != label:
            self.mode.value = label
        undo, redo = state.undo_label(), state.redo_label()
        self.undo.label = f"Undo: {undo}" if undo else "Undo"
        self.redo.label = f"Redo: {redo}" if redo else "Redo"
        text = f"**{label}**"
        if state.mode == "frame":
            text += "\n\n" + FRAME_RULES
            if state.reteach:
                text += f"\n\nThe three points re-teach frame **{state.reteach}**."
        if state.mode == "edge":
            parts = ", ".join(state.project.step_parts()) or "none in this cell"
            if state.edge_pick == "one edge":
                text += (
                    f"\n\nClick on a STEP part ({parts}) near one of its edges (the dark lines): the segment "
                    "follows that exact edge, the tool on the face you clicked."
                )
            else:
                text += f"\n\nClick on a face of a STEP part ({parts}): a new path {state.edge_pick.split(' of')[0]}."
        elif state.mode != "off":
            picks = {owner: len(p) for owner, p in state.picks.items() if p}
            done = max(picks.values(), default=0)
            need = state.picks_needed(next(iter(picks), ""))
            text += f"\n\nPicked {done}; click on a part: {need} more point{'s' if need != 1 else ''}."
            if state.mode != "frame" and state._continues():
                text += " The segment starts at the end of the selected path."
            if len(picks) > 1:
                text += f" ({len(picks)} tabs are picking; each tab's picks are its own.)"
        if state.pick_warning:
            text += f"\n\n⚠ {state.pick_warning}"
        if self.help.content != text:
            self.help.content = text
