"""The View controls (above the tabs): fit the camera to the selection or the cell, and the
standard views. The camera opens fitted to the selected path."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Panel

#: Direction from the look-at point to the camera, and the camera's up, per standard view.
VIEWS = {
    "Top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "Front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "Side": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "Iso": ((1.0, -1.0, 0.8), (0.0, 0.0, 1.0)),
}
#: Vertical field of view assumed before a browser reports its own [rad].
FOV = np.radians(50.0)


def fit_camera(
    lo: Any, hi: Any, direction: Any, fov: float = FOV, margin: float = 1.15
) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and look-at point that show the box ``lo``-``hi`` from ``direction``: the
    box's bounding sphere fills the field of view (with ``margin``)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.01)
    d = np.asarray(direction, dtype=np.float64)
    distance = margin * radius / np.sin(fov / 2)
    return centre + d / np.linalg.norm(d) * distance, centre


class ViewPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        self.direction = np.asarray(VIEWS["Iso"][0])
        self.up = np.asarray(VIEWS["Iso"][1])
        with gui.add_folder("Camera", expand_by_default=True):
            fit = gui.add_button_group("Fit", ("Selection", "Cell"))
            views = gui.add_button_group("Look from", tuple(VIEWS))

        @fit.on_click
        @g
        def _(event: Any) -> None:
            self.fit(event.client, cell=fit.value == "Cell")

        @views.on_click
        @g
        def _(event: Any) -> None:
            self.direction, self.up = (np.asarray(v) for v in VIEWS[views.value])
            self.fit(event.client, cell=False)

    def bounds(self, cell: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The box to fit: the selected path (or part in the Station tab), else the cell."""
        state = self.state
        chosen = [self.studio.station.item] + ([("path", state.selected_path)] if state.selected_path else [])
        for item in chosen if not cell else []:
            box = self.studio.view.item_bounds(item)
            if box is not None:
                return box
        whole = state.project.cell().bounds
        if whole is None:
            return np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 0.5])
        return whole[0], whole[1]

    def fit(self, client: Any, cell: bool = False) -> None:
        lo, hi = self.bounds(cell)
        clients = [client] if client is not None else list(self.studio.server.get_clients().values())
        for c in clients:
            position, look_at = fit_camera(lo, hi, self.direction, float(c.camera.fov))
            with c.atomic():  # viser keeps the view direction when the position is set: position first
                c.camera.position = tuple(position)
                c.camera.look_at = tuple(look_at)
                c.camera.up_direction = tuple(self.up)
        what = "the cell" if cell else "the selection"
        self.studio.set_status(f"view fitted to {what} ({(hi - lo).max() * 1e3:.0f} mm across)")

    def set_initial_camera(self) -> None:
        """New tabs open looking at the selected path (or the cell) from the iso direction."""
        lo, hi = self.bounds()
        position, look_at = fit_camera(lo, hi, self.direction, margin=1.3)
        cam = self.studio.server.initial_camera
        cam.up = tuple(self.up)
        cam.look_at = tuple(look_at)
        cam.position = tuple(position)
