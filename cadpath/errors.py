"""Exceptions raised by cadpath.

Every error the library raises on bad input derives from :class:`CadpathError`, and every one that
is about a bad value also derives from :class:`ValueError`, so callers that only know the standard
library still catch it. Messages name the offending value and what would be valid.
"""

from __future__ import annotations


class CadpathError(Exception):
    """Base class of every error raised by cadpath."""


class GeometryError(CadpathError, ValueError):
    """Degenerate or invalid geometric input: coincident points, bad normals, bad steps, NaN."""
