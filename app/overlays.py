"""Scene overlays: nodes that show one analysis result (the optimisation map, the base heat map,
the slow stretches of a timing, the simulation's force), each kept with what its result was
computed from and removed as soon as the document no longer holds that (an edit, an undo, another
robot), so a stale map never stays in the scene."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass
class _Overlay:
    key: Any
    current: Callable[[], Any]
    handles: dict[str, Any] = field(default_factory=dict)
    """The overlay's scene nodes by node name (a node drawn again under its name replaces itself)."""


class Overlays:
    """The overlay layer of the scene, by overlay name."""

    def __init__(self) -> None:
        self.shown: dict[str, _Overlay] = {}

    def show(self, name: str, current: Callable[[], Any], handles: list[Any]) -> None:
        """Keep ``handles`` as overlay ``name`` while ``current()`` returns what it returns now;
        an earlier overlay of that name goes first (its nodes not drawn again are removed)."""
        new = {h.name: h for h in handles}
        old = self.shown.pop(name, None)
        for node, h in (old.handles if old is not None else {}).items():
            if node not in new:
                h.remove()
        self.shown[name] = _Overlay(current(), current, new)

    def add(self, name: str, handle: Any) -> None:
        """One more node of an overlay already shown (drawn while it plays, say)."""
        if name in self.shown:
            self.shown[name].handles[handle.name] = handle

    def clear(self, name: str | None = None) -> None:
        """Remove overlay ``name`` (None: all)."""
        for key in [name] if name is not None else list(self.shown):
            found = self.shown.pop(key, None) if key is not None else None
            for h in found.handles.values() if found is not None else []:
                h.remove()

    def prune(self) -> list[str]:
        """Remove every overlay whose result no longer matches the document; returns their names."""
        stale = [name for name, o in self.shown.items() if o.current() != o.key]
        for name in stale:
            self.clear(name)
        return stale
