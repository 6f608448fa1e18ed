"""The studio's state: the document with its history, the derived results, the build tools, the
station edits and the analyses, each in its own module and joined here.

Nothing here imports viser: the whole state is tested without a browser.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path as FilePath

from cadpath.options import PROJECTIONS
from cadpath.project import Project

from .analysis import Analysis
from .history import DocumentState, StudioError
from .picking import EDGE_PICKS, FRAME_RULES, MODE_LABELS, MODES, Pick, Picking
from .results import Derived, Results
from .station import MAX_UPLOAD, Station

#: The recovery file of the bundled demo's copy, in the folder it is saved into (the working folder).
DEMO_RECOVERY = "cadpath-demo.recovery.json"

__all__ = [
    "EDGE_PICKS",
    "FRAME_RULES",
    "MAX_UPLOAD",
    "MODES",
    "MODE_LABELS",
    "PROJECTIONS",
    "Derived",
    "Pick",
    "StudioError",
    "StudioState",
]


class StudioState(Results, Picking, Station, Analysis, DocumentState):
    """The studio document with history, picking, station edits, derived results and analyses."""

    def __init__(self, project: Project, recovery_path: FilePath | None = None) -> None:
        self._init_document(project, recovery_path)
        self._init_results()
        self._init_picking()
        self._init_station()
        self._init_analysis()

    @classmethod
    def open(cls, path: str | FilePath, recovery_path: str | FilePath | None = None) -> StudioState:
        """Open a project; a recovery file newer than it is kept and offered (see :meth:`resolve_recovery`)."""
        from cadpath.project import clean_temporary_files

        project = Project.open(path)
        clean_temporary_files(project.folder)
        rec = FilePath(recovery_path) if recovery_path else FilePath(path).with_suffix(".recovery.json")
        state = cls(project, rec)
        state.offered_recovery = state._find_recovery()
        return state

    @classmethod
    def open_copy(cls, path: str | FilePath, save_folder: str | FilePath) -> StudioState:
        """Open a copy of a project that must stay as it is (the bundled demo): it is copied with
        its folder to a temporary place (removed when the process ends or the copy is saved), and
        saving asks for a name in ``save_folder``. Every edit is autosaved from the first one to
        :data:`DEMO_RECOVERY` in ``save_folder``, and unsaved work found there is offered."""
        import atexit

        source = FilePath(path).resolve()
        temp = FilePath(tempfile.mkdtemp(prefix="cadpath-"))
        atexit.register(shutil.rmtree, temp, ignore_errors=True)
        work = temp / source.parent.name
        shutil.copytree(source.parent, work, ignore=shutil.ignore_patterns("*.recovery.json", ".*"))
        folder = FilePath(save_folder).resolve()
        state = cls(Project.open(work / source.name), folder / DEMO_RECOVERY)
        state.project.path = None
        state.save_folder = folder
        state.temporary_copy = temp
        state.offered_recovery = state._find_recovery(always=True)
        return state
