"""What belongs to one browser tab and not to the document: the path it builds on, its build
mode and its picks (the document, with its undo history, is shared by every tab).

Each tab is an *owner* (its client id; "" is the library, which has no tab). A tab's session is
made when the tab first acts and starts on the path shown then; it changes only by that tab's
own choices, so a path chosen in one tab never redirects another tab's clicks.
"""

from __future__ import annotations

from dataclasses import dataclass
from string import ascii_uppercase


@dataclass
class TabSession:
    """One tab's own state."""

    label: str
    """Short name of the tab in the scene and the status ("A", "B", ...; "" for the library)."""
    path: str | None = None
    """The path this tab's picks build on (None: the path shown in the shared tabs)."""
    mode: str = "off"
    reteach: str | None = None
    """A frame whose three points this tab's next frame picks replace."""


def tab_label(index: int) -> str:
    """ "A".."Z", then "AA", "AB", ... for the ``index``-th tab (from 0)."""
    letters = ""
    index += 1
    while index > 0:
        index, rest = divmod(index - 1, 26)
        letters = ascii_uppercase[rest] + letters
    return letters
