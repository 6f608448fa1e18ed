"""The studio's state, composed of five parts (as viser's server has a ``scene`` and a ``gui``):
``document`` (the project, its undo history, tabs, autosave and files), ``results`` (what is
derived from it, cached), ``station`` (edits of parts, frames, paths, robot), ``picking`` (the
build tools) and ``analysis`` (timing, searches, simulation, export). Each is constructed with
the parts it uses and hears of changes through the document's listeners.

Nothing here imports viser: the whole state is tested without a browser.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from pathlib import Path as FilePath
from typing import Any

from cadpath.options import PROJECTIONS
from cadpath.project import Project, ProjectDoc

from .analysis import Analysis
from .history import DocumentState, StudioError
from .picking import EDGE_PICKS, FRAME_RULES, MODE_LABELS, MODES, Pick, Picking
from .program import ProgramEditor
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


class StudioState:
    """The studio document with history, derived results, station edits, picking and analyses."""

    def __init__(self, project: Project, recovery_path: FilePath | None = None) -> None:
        self.document = DocumentState(project, recovery_path)
        self.results = Results(self.document)
        self.station = Station(self.document, self.results)
        self.picking = Picking(self.document, self.results, self.station)
        self.analysis = Analysis(self.document, self.results, self.station)
        self.program = ProgramEditor(self.document)

    # the document's, the most used, named here for short
    @property
    def doc(self) -> ProjectDoc:
        return self.document.doc

    @property
    def project(self) -> Project:
        return self.document.project

    @property
    def lock(self) -> threading.RLock:
        return self.document.lock

    def station_check(self) -> Any:
        """Every path, its approach and retract lines (the export's approach distance) and the
        moves between them, checked against the cell (:meth:`Results.station_check`)."""
        return self.results.station_check(self.analysis.approach)

    @classmethod
    def open(cls, path: str | FilePath, recovery_path: str | FilePath | None = None) -> StudioState:
        """Open a project; a recovery file newer than it is kept and offered (see :meth:`resolve_recovery`)."""
        from cadpath.project import clean_temporary_files

        project = Project.open(path)
        clean_temporary_files(project.folder)
        rec = FilePath(recovery_path) if recovery_path else FilePath(path).with_suffix(".recovery.json")
        state = cls(project, rec)
        state.document.offered_recovery = state.document.find_recovery()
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
        document = state.document
        document.project.path = None
        document.save_folder = folder
        document.temporary_copy = temp
        document.offered_recovery = document.find_recovery(always=True)
        return state
