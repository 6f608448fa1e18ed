"""The formats: one entry per language, ``(write, file ending, what it writes)``, and the calls
that read it. Each writer is a pure function ``(job, **options) -> text``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cadpath.export.job import ExportError, ExportJob
from cadpath.export.krl import krl
from cadpath.export.rapid import rapid
from cadpath.export.tables import table_csv, table_json
from cadpath.export.urscript import urscript

_FORMATS: dict[str, tuple[Callable[..., str], str, str]] = {
    "csv": (table_csv, ".csv", "target table, CSV (units m/mm; quaternion, Euler or rotation vector)"),
    "json": (table_json, ".json", "target table, JSON"),
    "urscript": (urscript, ".script", "Universal Robots URScript program"),
    "rapid": (rapid, ".mod", "ABB RAPID module"),
    "krl": (krl, ".src", "KUKA KRL program (.src and .dat)"),
}


def formats() -> dict[str, str]:
    """Format names and what they write."""
    return {name: desc for name, (_, _, desc) in _FORMATS.items()}


def extension(fmt: str) -> str:
    """The file ending of a format."""
    return _FORMATS[fmt][1]


def export(job: ExportJob, fmt: str, **options: Any) -> str:
    """Write a job in a format (see :func:`formats`); ``options`` go to the format's function."""
    if fmt not in _FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; formats: {', '.join(_FORMATS)}")
    return _FORMATS[fmt][0](job, **options)


__all__ = ["export", "extension", "formats"]
