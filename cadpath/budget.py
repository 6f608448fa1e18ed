"""Work budgets: the work an input asks for, estimated from the input before any of it is done,
and the documented limits past which it is refused with the estimate and the limit.

The limits bound a call to minutes on one core, not seconds; each is a module constant, so a
caller with a bigger machine can raise it knowingly.
"""

from __future__ import annotations

from cadpath.errors import BudgetError

#: Triangles of a cell (each part, and all together), counted before a file is expanded.
MAX_CELL_FACES = 5_000_000
#: Targets of all the paths of one document together.
MAX_DOCUMENT_TARGETS = 4_000_000
#: Targets of one path checked for reachability or exported (about 12 us a target with collisions).
MAX_CHECK_TARGETS = 1_000_000
#: Targets of one path timed (the time grid holds every target and more).
MAX_TIMING_TARGETS = 200_000
#: States of the tool-rotation search: targets x angles x 8 IK branches.
MAX_SEARCH_STATES = 40_000_000
#: Candidate base poses of a base placement.
MAX_BASE_CANDIDATES = 20_000
#: Smallest step k along a CAD edge [m] (10 micrometres).
MIN_EDGE_STEP = 1e-5
#: Smallest chord tolerance of a CAD edge's fit [m] (1 micrometre; the STEP reader's own is 1e-7).
MIN_EDGE_TOLERANCE = 1e-6
#: Largest distance of a robot base (placed or searched) from the world origin [m]: a cell's size.
MAX_BASE_OFFSET = 20.0
#: Largest TCP offset from the flange [m].
MAX_TCP_OFFSET = 2.0


def refuse_over(what: str, estimate: float, limit: float, hint: str) -> None:
    """Raise :class:`BudgetError` when ``estimate`` passes ``limit``: "<what>: about N, more than
    the limit of M; <hint>"."""
    if estimate > limit:
        raise BudgetError(f"{what}: about {estimate:,.0f}, more than the limit of {limit:,.0f}; {hint}")


__all__ = [
    "MAX_BASE_CANDIDATES",
    "MAX_BASE_OFFSET",
    "MAX_CELL_FACES",
    "MAX_CHECK_TARGETS",
    "MAX_DOCUMENT_TARGETS",
    "MAX_SEARCH_STATES",
    "MAX_TCP_OFFSET",
    "MAX_TIMING_TARGETS",
    "MIN_EDGE_STEP",
    "MIN_EDGE_TOLERANCE",
    "BudgetError",
    "refuse_over",
]
