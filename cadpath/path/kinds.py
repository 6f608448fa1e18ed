"""The segment kinds as the tools around the library see them: one entry per way of building a
segment, with its label, colour, key-point count and deviation reference.

The studio's build modes, the target colours, the legend and the picking rules are all read from
:data:`KINDS`, so that a new kind touches its positions module, :mod:`cadpath.path.segments`
(the class), the schema's ``kind`` and this table, and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Kind:
    """One way of building a segment."""

    mode: str
    """Identifier (the studio's build mode)."""
    kind: str
    """The segment document's ``kind``."""
    label: str
    key_points: int
    """Key points clicked for a new segment (one fewer when it continues a path)."""
    normals: bool
    """The key points carry the surface normals (the segment stands for the surface)."""
    color: tuple[int, int, int]
    deviation: str
    """What a target's distance is measured from."""


KINDS: tuple[Kind, ...] = (
    Kind("linear", "linear", "Linear", 2, False, (40, 120, 255), "the line through the end points"),
    Kind("circular", "arc", "Circular", 3, False, (255, 150, 20), "the circle through the three points"),
    Kind("nagata3", "nagata", "Nagata (3 points)", 3, False, (170, 60, 220), "the circle through the three points"),
    Kind(
        "nagata_normals",
        "nagata",
        "Nagata (surface normals)",
        2,
        True,
        (20, 180, 160),
        "the cell's surface (the closest point)",
    ),
    Kind("edge", "edge", "Edge (STEP part)", 1, False, (230, 90, 40), "the exact B-rep edge"),
)
BY_MODE: dict[str, Kind] = {k.mode: k for k in KINDS}


def kind_of(kind: str, key_points: int, normals: bool) -> Kind:
    """The entry of a library or document segment (``kind``, its key-point count, normals given)."""
    for k in KINDS:
        if k.kind == kind and (k.kind != "nagata" or k.normals == normals):
            return k
    raise KeyError(f"no segment kind {kind!r} with {key_points} key points")
