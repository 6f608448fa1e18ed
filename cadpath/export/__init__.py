"""Export: target tables (CSV, JSON) and robot programs (URScript, ABB RAPID, KUKA KRL).

Every format is a pure function ``(job, **options) -> text`` behind one registry::

    export(job, "rapid")  ->  str
"""

from __future__ import annotations

from cadpath.export.calibration import Calibration, calibrate, remap
from cadpath.export.job import ExportError, ExportJob
from cadpath.export.krl import split_krl
from cadpath.export.registry import export, extension, formats
from cadpath.export.tables import targets_csv
from cadpath.export.usecase import ExportOptions, ExportResult, export_path

__all__ = [
    "Calibration",
    "ExportError",
    "ExportJob",
    "ExportOptions",
    "ExportResult",
    "calibrate",
    "export",
    "export_path",
    "extension",
    "formats",
    "remap",
    "split_krl",
    "targets_csv",
]
