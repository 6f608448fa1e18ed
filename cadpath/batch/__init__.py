"""Batch studies (``cadpath batch STUDY``): many projects or variants of one, each through the
single commands' steps, as Dask tasks on a local cluster or an existing scheduler, with a report.
"""

from __future__ import annotations

from cadpath.batch.runner import StudyRun, run_study
from cadpath.batch.study import Item, Study, StudyError, read_study

__all__ = ["Item", "Study", "StudyError", "StudyRun", "read_study", "run_study"]
