"""A layer of the scene: the nodes of one drawing and the key of what they show. A layer is drawn
again only when its key changes, and :meth:`Layer.clear` removes its nodes (its next drawing then
always happens)."""

from __future__ import annotations

from typing import Any

_UNDRAWN = object()


class Layer:
    def __init__(self, name: str) -> None:
        self.name = name
        self.key: Any = _UNDRAWN
        self.nodes: list[Any] = []

    def current(self, key: Any) -> bool:
        """Whether the layer already shows ``key``."""
        return self.key is not _UNDRAWN and self.key == key

    def clear(self) -> None:
        """Remove the layer's nodes; it is drawn again on the next change."""
        for node in self.nodes:
            node.remove()
        self.nodes = []
        self.key = _UNDRAWN

    def start(self, key: Any) -> list[Any]:
        """Clear for a new drawing of ``key``; returns the list to put its nodes in."""
        self.clear()
        self.key = key
        return self.nodes
