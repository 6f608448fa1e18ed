"""Exporting targets: target tables now; robot programs build on the same registry."""

from cadpath.export.tables import targets_csv

__all__ = ["targets_csv"]
