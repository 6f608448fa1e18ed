"""What the tabs share about the view but is not the document: the station item chosen, the
colouring of the targets, the target the robot is shown at, names and robot shown. Panels set it
and read it (a panel never reads another panel's widgets); the scene draws from it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ViewState:
    item: tuple[str, str] | None = None
    """The Station tab's chosen item (kind, name): highlighted, and what *Selection* views fit."""
    color_mode: str = "segment kind"
    """How targets are coloured (one of :data:`cadpath.studio.state.COLOR_MODES`)."""
    target: int | None = None
    """The target the robot is shown at (the Robot tab's slider follows it), or None."""
    show_names: bool = False
    show_robot: bool = True
