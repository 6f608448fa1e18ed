"""The segment kinds as the tools around the library see them: every build mode with its label,
colour, key-point count and deviation reference, gathered from the segment classes
(:data:`cadpath.path.segments.SEGMENT_KINDS`, each declaring its ``displays``) and the edge kind
(built from a STEP part's B-rep, :mod:`cadpath.cad.edges`).

The studio's build modes, the target colours, the legend and the picking rules are all read from
:data:`KINDS`, so a new kind is its class (and its positions module) and nothing else.
"""

from __future__ import annotations

from cadpath.path.segments import SEGMENT_KINDS, Kind

#: The edge kind: a segment following an exact B-rep edge of a STEP part (expanded by the cad layer).
EDGE = Kind("edge", "edge", "Edge (STEP part)", 1, False, (230, 90, 40), "the exact B-rep edge")

KINDS: tuple[Kind, ...] = (*(d for cls in SEGMENT_KINDS.values() for d in cls.displays), EDGE)
BY_MODE: dict[str, Kind] = {k.mode: k for k in KINDS}
#: Every document ``kind``.
DOCUMENT_KINDS: tuple[str, ...] = (*SEGMENT_KINDS, EDGE.kind)


def kind_of(kind: str, key_points: int, normals: bool) -> Kind:
    """The entry of a library or document segment (``kind``, its key-point count, normals given)."""
    for k in KINDS:
        if k.kind == kind and (k.kind != "nagata" or k.normals == normals):
            return k
    raise KeyError(f"no segment kind {kind!r} with {key_points} key points")


__all__ = ["BY_MODE", "DOCUMENT_KINDS", "EDGE", "KINDS", "Kind", "kind_of"]
