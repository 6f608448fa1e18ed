"""The studio's document: the project, its labelled undo history, autosave and recovery, files.

Every change goes through :meth:`DocumentState.commit`: the new document is checked and every path
discretized first, and only if that succeeds (and it is autosaved) does it replace the old one, so
the document is never left half-changed.

Document versions share what they did not change: an edit copies the parts it changes
(:meth:`DocumentState.edit`) and keeps the other paths as the same objects, so a commit checks,
derives and autosaves only what changed, and the history holds versions, not JSON texts.
"""

from __future__ import annotations

import json
import shutil
import threading
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from pathlib import Path as FilePath
from typing import Any, NamedTuple

from cadpath.errors import CadpathError, StudioError
from cadpath.project import Project, ProjectDoc, dump_project, parse_project, write_atomic
from cadpath.project.schema import PathDoc, ProgramDoc, SegmentDoc, kept, reference_problems

from .tabs import TabSession, tab_label

#: Versions kept for undo.
MAX_HISTORY = 200
#: Commits of one field this close together [s] (and nothing else between) are one undo step: a
#: value typed slowly, or over a slow connection, whose keys arrive apart.
MERGE_WINDOW = 5.0


class TextOf:
    """Texts of document paths, kept while the same path object is in use: versions share the
    paths an edit did not change, and a committed path is never changed in place."""

    def __init__(self, text: Callable[[PathDoc], str], size: int = 2048) -> None:
        self.text, self.size = text, size
        self._kept: dict[int, tuple[PathDoc, str]] = {}

    def __call__(self, path: PathDoc) -> str:
        found = self._kept.get(id(path))
        if found is None or found[0] is not path:
            if len(self._kept) >= self.size:
                self._kept.clear()
            found = (path, self.text(path))
            self._kept[id(path)] = found
        return found[1]


class Prepared(NamedTuple):
    """:meth:`DocumentState.prepare`'s result: the document it was prepared from, the checked new
    document, its derived project, and what the preparers run once it is adopted."""

    base: Project
    doc: ProjectDoc
    candidate: Project
    adopt: list[Callable[[], None]]


def _path_copy(path: PathDoc, segments: Collection[int] | None = None) -> PathDoc:
    """A copy of ``path`` to change: its fields, its segment list and the segments at the indices
    ``segments`` (default: all) are copies; the other segments are shared with ``path``."""
    copied = list(path.segments)
    for i in range(len(copied)) if segments is None else segments:
        if 0 <= i < len(copied):
            copied[i] = copied[i].model_copy()
    return path.model_copy(
        update={
            "segments": copied,
            "tool_rotation": None if path.tool_rotation is None else [list(k) for k in path.tool_rotation],
        }
    )


def _compact(seg: SegmentDoc) -> str:
    return seg.model_dump_json(exclude_none=True)


def _compact_path(path: PathDoc) -> str:
    """The path's compact JSON, its segments' texts kept on them (an edit of a long path dumps the
    segments it changed)."""
    head = path.model_dump_json(exclude_none=True, exclude={"segments"})
    return head[:-1] + ',"segments":[' + ",".join(kept(path.segments, "compact", _compact)) + "]}"


def free_name(names: set[str], prefix: str) -> str:
    """``prefix`` with the smallest number from 1 that makes a name not in ``names``."""
    i = 1
    while f"{prefix}{i}" in names:
        i += 1
    return f"{prefix}{i}"


def path_in(doc: ProjectDoc, name: str | None) -> PathDoc:
    """The path named ``name`` of ``doc`` (a refusal naming what to do if there is none)."""
    for p in doc.paths:
        if p.name == name:
            return p
    raise StudioError(f"no path named {name!r}; create one with 'New path'")


class DocumentState:
    """The project document with its history, shared by the other parts of the state.

    The other parts hear of it through explicit listeners, never by overriding its methods:
    :attr:`listeners` after every change, :attr:`derivers` for every path of a document about to
    be committed, :attr:`preparers` off the lock for a candidate document, :attr:`tab_resets`
    when a tab's picks in progress no longer apply.
    """

    project: Project
    recovery_path: FilePath | None
    history: list[tuple[str, ProjectDoc]]
    """(what the edit did, the version before it), oldest first."""
    future: list[tuple[str, ProjectDoc]]
    listeners: list[Callable[[], None]]
    lock: threading.RLock
    offered_recovery: FilePath | None
    save_folder: FilePath | None
    """Where a project opened as a copy (the bundled demo) is saved; None: beside its file."""

    def __init__(self, project: Project, recovery_path: FilePath | None = None) -> None:
        self.project = project
        self.recovery_path = recovery_path
        self.sessions: dict[str, TabSession] = {"": TabSession("")}
        """Each browser tab's own path, mode and picks (:mod:`.tabs`), by owner."""
        self._tabs_made = 0
        self.acting = ""
        """The owner (browser tab) whose callback runs now; set by the studio under the lock."""
        self._selected: str | None = project.doc.paths[0].name if project.doc.paths else None
        self.history, self.future, self.listeners = [], [], []
        self.derivers: list[Callable[[Project, PathDoc], object]] = []
        """Called with a candidate project and each of its paths with segments before a commit
        adopts it (the derived results); raising refuses the commit."""
        self.preparers: list[Callable[[Project], Callable[[], None]]] = []
        """Called off the lock with a candidate project (:meth:`prepare`); each returns what to run
        once that candidate is adopted (the collision model built for it)."""
        self.tab_resets: list[Callable[[str | None], None]] = []
        """Called when a tab's picks in progress no longer apply (None: every tab's)."""
        self.lock = threading.RLock()
        self.offered_recovery = None
        self.save_folder = None
        self.temporary_copy: FilePath | None = None
        """The temporary folder of a project opened as a copy (removed once the copy is saved)."""
        self._path_json = TextOf(_compact_path)
        self.merge_key: Any = None
        """Set by a field for its commit: commits of one field that follow one another (within
        :data:`MERGE_WINDOW`, nothing else between) are one undo step."""
        self._last_merge: tuple[Any, float] | None = None

    @property
    def doc(self) -> ProjectDoc:
        return self.project.doc

    @property
    def selected_path(self) -> str | None:
        """The path the shared tabs show (Targets, Robot, Timing...): the one chosen last, in any tab."""
        return self._selected

    @selected_path.setter
    def selected_path(self, name: str | None) -> None:
        self._selected = name
        if self.acting:  # the tab that chose it builds on it from now on
            self.session(self.acting).path = name

    def session(self, owner: str) -> TabSession:
        """The tab ``owner``'s own state, made on its first use (starting on the shown path)."""
        found = self.sessions.get(owner)
        if found is None:
            found = self.sessions[owner] = TabSession(tab_label(self._tabs_made), path=self._selected)
            self._tabs_made += 1
        return found

    @contextmanager
    def as_tab(self, owner: str) -> Iterator[None]:
        """Run a block as the tab ``owner`` (its mode, path and picks); under the lock."""
        before, self.acting = self.acting, owner
        try:
            yield
        finally:
            self.acting = before

    def end_session(self, owner: str) -> None:
        """A tab closed: its picks and choices go."""
        if owner:
            self.sessions.pop(owner, None)

    def build_path(self, owner: str | None = None) -> str | None:
        """The path ``owner``'s (default: the acting tab's) picks build on: its own choice while
        that path exists, else the shown one."""
        own = self.session(self.acting if owner is None else owner).path
        return own if own is not None and own in {p.name for p in self.doc.paths} else self._selected

    def path(self, name: str | None) -> PathDoc:
        """The current document's path named ``name`` (a refusal naming what to do if there is none)."""
        return path_in(self.doc, name)

    def reset_tab(self, owner: str | None) -> None:
        """The picks in progress of tab ``owner`` (None: every tab's) no longer apply."""
        for reset in self.tab_resets:
            reset(owner)

    # -- changes -----------------------------------------------------------------------------

    def notify(self) -> None:
        for listener in list(self.listeners):
            listener()

    def edit(self, *paths: str, segments: Collection[int] | None = None) -> ProjectDoc:
        """A copy of the document to change: cell, frames, robot and the named paths are copies,
        the other paths are shared with the current version (change only those named).

        The named paths' segments are copied one level deep: assign their fields (``seg.step =
        ...``, ``seg.points = [...]``), never change their lists in place. ``segments``: copy only
        the segments at these indices (an edit of a few segments of a long path); the others are
        the current version's: replace, add or remove them, never assign their fields."""
        doc = self.doc
        return doc.model_copy(
            update={
                "cell": [c.model_copy(deep=True) for c in doc.cell],
                "frames": [f.model_copy(deep=True) for f in doc.frames],
                "robot": doc.robot.model_copy(deep=True),
                "paths": [_path_copy(p, segments) if p.name in paths else p for p in doc.paths],
                "program": doc.program.model_copy(deep=True) if doc.program is not None else None,
            }
        )

    def _checked(self, new_doc: ProjectDoc) -> ProjectDoc:
        """``new_doc`` validated: cell, frames and robot, the changed paths (not shared with the
        current version) with their changed segments, the references between them and the
        targets the paths ask for. A path or segment shared with the current version was
        validated when it was committed and is taken as it is."""
        shared = {id(p) for p in self.doc.paths}
        kept_ids = {id(s) for p in self.doc.paths for s in p.segments}

        def fresh(path: PathDoc) -> Any:  # pydantic takes the kept segments (instances) as they are
            data = path.model_dump(mode="json", exclude={"segments"})
            data["segments"] = [s if id(s) in kept_ids else s.model_dump(mode="json") for s in path.segments]
            return data

        head: dict[str, Any] = new_doc.model_dump(mode="json", exclude={"paths", "program"})
        head["paths"] = [p if id(p) in shared else fresh(p) for p in new_doc.paths]
        valid = parse_project(head, "the edited project")
        program = None
        if new_doc.program is not None:  # its references to the paths are checked below, against them all
            try:
                program = ProgramDoc.model_validate(new_doc.program.model_dump(mode="json"))
            except ValueError as err:
                raise StudioError(f"the program: {err}") from None
        doc = ProjectDoc.model_construct(
            format=valid.format,
            version=valid.version,
            cell=valid.cell,
            frames=valid.frames,
            robot=valid.robot,
            paths=valid.paths,
            program=program,
        )
        problems = reference_problems(doc)
        if problems:
            raise StudioError("\n".join(problems))
        return doc

    def prepare(self, new_doc: ProjectDoc) -> Prepared:
        """The long part of a commit, without holding the lock: check ``new_doc`` and derive its
        paths (the cell, its ray engine and surface normals included). Pass the result to
        :meth:`commit` as ``prepared``; if the document changed meanwhile, commit derives again."""
        with self.lock:
            base = self.project
        checked = self._checked(new_doc)
        candidate = base.derive(checked)
        for p in checked.paths:
            if p.segments:
                candidate.targets(p.name)
        return Prepared(base, checked, candidate, [prepare(candidate) for prepare in self.preparers])

    def commit_off_lock(self, change: Callable[[ProjectDoc], ProjectDoc], label: str, *, tries: int = 3) -> None:
        """Commit ``change(current document)`` with the long part (:meth:`prepare`) off the lock:
        other tabs are answered meanwhile. An edit committed by someone else in between is kept:
        the change is applied again to the newer document (and prepared again, ``tries`` times,
        then under the lock)."""
        for _ in range(tries):
            with self.lock:
                base = self.edit()
            doc = change(base)
            prepared = self.prepare(doc)
            with self.lock:
                if prepared.base is self.project:
                    self.commit(doc, label, prepared=prepared)
                    return
        with self.lock:
            self.commit(change(self.edit()), label)

    def commit(
        self,
        new_doc: ProjectDoc,
        label: str = "edit",
        *,
        select: str | None = None,
        prepared: Prepared | None = None,
    ) -> None:
        """Replace the document after checking that every path still discretizes and autosaving it.

        All or nothing: a document that does not validate, or that cannot be autosaved, is not
        applied and the error says why. ``label`` says what the edit did ("Undo: base x").
        ``prepared`` is :meth:`prepare`'s result for ``new_doc``, used while the document it was
        prepared from is still the current one.
        """
        with self.lock:
            if self.offered_recovery is not None:
                raise StudioError(
                    f"unsaved work from {self.recovery_time()} was found: restore or discard it first "
                    "(File tab), so that it is not overwritten"
                )
            adopt = prepared is not None and prepared.base is self.project
            if prepared is not None and adopt:
                checked, candidate = prepared.doc, prepared.candidate
            else:
                checked = self._checked(new_doc)
                # the loaded cell and the paths whose documents did not change are reused
                candidate = self.project.derive(checked)
            for p in checked.paths:
                if p.segments:
                    candidate.targets(p.name)  # raises if the path does not discretize
                    for derive in self.derivers:
                        derive(candidate, p)
            self._autosave(checked)
            now, key = time.monotonic(), self.merge_key
            last = self._last_merge
            merge = (
                key is not None
                and last is not None
                and last[0] == key
                and now - last[1] <= MERGE_WINDOW
                and bool(self.history)
                and self.history[-1][0] == label
            )
            if not merge:  # a typed value arriving in bursts stays one step: the version before its first
                self.history.append((label, self.doc))
                del self.history[:-MAX_HISTORY]
            self._last_merge = None if key is None else (key, now)
            self.future.clear()
            self.project = candidate
            if prepared is not None and adopt:
                for adopted in prepared.adopt:
                    adopted()
            if select is not None:
                self.selected_path = select
            self._keep_selection()
        self.notify()

    def _keep_selection(self) -> None:
        names = [p.name for p in self.doc.paths]
        if self.selected_path not in names:
            self.selected_path = names[0] if names else None

    def _restore(self, doc: ProjectDoc) -> None:
        self._autosave(doc)
        self.project = self.project.derive(doc)
        self._keep_selection()
        self.reset_tab(None)

    def undo(self) -> str:
        """Undo the last edit; returns what it did."""
        with self.lock:
            if not self.history:
                raise StudioError("nothing to undo")
            label, doc = self.history[-1]
            current = self.doc
            self._restore(doc)
            self._last_merge = None
            self.history.pop()
            self.future.append((label, current))
        self.notify()
        return label

    def redo(self) -> str:
        """Redo the last undone edit; returns what it did."""
        with self.lock:
            if not self.future:
                raise StudioError("nothing to redo")
            label, doc = self.future[-1]
            current = self.doc
            self._restore(doc)
            self._last_merge = None
            self.future.pop()
            self.history.append((label, current))
        self.notify()
        return label

    def undo_label(self) -> str | None:
        return self.history[-1][0] if self.history else None

    def redo_label(self) -> str | None:
        return self.future[-1][0] if self.future else None

    # -- autosave and recovery -----------------------------------------------------------------

    def compact_json(self, doc: ProjectDoc) -> str:
        """The document as compact JSON (the recovery file), each path's text kept while the path
        is shared between versions."""
        head = json.dumps(doc.model_dump(mode="json", exclude_none=True, exclude={"paths"}))
        texts = [self._path_json(p) for p in doc.paths]
        return head[:-1] + (', "paths": [' + ", ".join(texts) + "]}\n")

    def _autosave(self, doc: ProjectDoc) -> None:
        if self.recovery_path is None:
            return
        try:
            write_atomic(self.recovery_path, self.compact_json(doc))
        except OSError as err:
            raise StudioError(
                f"the edit is not applied: the unsaved work cannot be kept in {self.recovery_path} ({err.strerror or err})"
            ) from err

    def find_recovery(self, *, always: bool = False) -> FilePath | None:
        """The recovery file when it holds work other than the document and is newer than the
        project's file (``always``: whatever its age, for a copy that has no file of its own)."""
        from cadpath.project import read_project

        rec, proj = self.recovery_path, self.project.path
        if rec is None or not rec.is_file() or (proj is None and not always):
            return None
        try:
            newer = always or proj is None or rec.stat().st_mtime > proj.stat().st_mtime
            differs = read_project(rec) != self.doc
        except (OSError, CadpathError):
            return None
        return rec if newer and differs else None

    def recovery_time(self) -> str:
        """When the offered recovery file was written (local time), or ""."""
        import datetime

        if self.offered_recovery is None:
            return ""
        stamp = datetime.datetime.fromtimestamp(self.offered_recovery.stat().st_mtime)
        return stamp.strftime("%Y-%m-%d %H:%M:%S")

    def resolve_recovery(self, restore: bool) -> None:
        """Restore the offered unsaved work (undoable) or discard it; edits wait for this choice."""
        with self.lock:
            rec = self.offered_recovery
            if rec is None:
                raise StudioError("there is no unsaved work to restore")
            if restore:
                from cadpath.project import read_project

                doc = read_project(rec)
                self._check_meshes(doc)
                self.offered_recovery = None
                self.commit(doc, "restore unsaved work")
            else:
                self.offered_recovery = None
                rec.unlink(missing_ok=True)
        self.notify()

    def _check_meshes(self, doc: ProjectDoc) -> None:
        """Every mesh of ``doc`` resolves inside the project folder and loads (nothing changes)."""
        candidate = Project(doc, self.project.folder, self.project.path)
        try:
            candidate.cell()
        except CadpathError as err:
            raise StudioError(f"refused, the document is unchanged: {err}") from err

    # -- files -------------------------------------------------------------------------------

    def save(self, path: str | FilePath | None = None, folder: str | FilePath | None = None) -> FilePath:
        """Save to ``path`` (a .json name, in ``folder`` when given) or to the file the project came from.

        A project opened as a copy (the bundled demo) has no file of its own: it is saved under a
        new name in :attr:`save_folder` (or ``folder``). Saved into another folder than its own,
        the project takes its meshes along (copied beside it, same relative names) and lives there
        from then on.
        """
        if path is None and (self.project.path is None or self.save_folder is not None):
            where = f" (it goes into {self.save_folder})" if self.save_folder is not None else ""
            raise StudioError(f"this project has no file of its own yet: type a file name and use Save as{where}")
        target = FilePath(path).expanduser() if path else self.project.path
        assert target is not None
        if target.suffix != ".json":
            raise StudioError(f"a project file ends in .json, got {target.name!r}")
        chosen = FilePath(folder).expanduser() if folder is not None and str(folder).strip() else None
        if chosen is not None and not chosen.is_absolute():
            raise StudioError(f"the folder to save into must be a full path (from /), got {str(folder)!r}")
        if chosen is not None and chosen.exists() and not chosen.is_dir():
            raise StudioError(f"{chosen} is a file, not a folder")
        base = chosen or self.save_folder or self.project.folder
        target = target if target.is_absolute() else base / target
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StudioError(f"cannot make the folder {target.parent}: {err.strerror or err}") from None
        moving = self.save_folder is not None or target.resolve().parent != self.project.folder.resolve()
        if self.offered_recovery is not None:
            raise StudioError("restore or discard the unsaved work found at start first (File tab)")
        if moving:
            self._copy_meshes(target.resolve().parent)
        self.project.save(target)
        if moving:  # the project now lives in its new folder
            self.project = Project(self.doc, target.resolve().parent, target.resolve())
            self.save_folder = None
            if self.temporary_copy is not None:
                shutil.rmtree(self.temporary_copy, ignore_errors=True)
                self.temporary_copy = None
        if self.recovery_path is not None:
            self.recovery_path.unlink(missing_ok=True)
            self.recovery_path = target.with_suffix(".recovery.json")
        return target

    def _copy_meshes(self, folder: FilePath) -> None:
        """Copy the cell's mesh files into ``folder`` (same relative paths); an existing file with
        other content is refused, never overwritten."""
        from cadpath.project import resolve_mesh

        plan = []
        for part in self.doc.cell:
            src = resolve_mesh(self.project.folder, part.mesh)
            dst = folder / part.mesh
            if FilePath(part.mesh).is_absolute() or dst.resolve() == src.resolve():
                continue  # a mesh named by its full path, or already there
            if dst.exists() and dst.read_bytes() != src.read_bytes():
                raise StudioError(
                    f"{dst} exists with other content; save the copy into another folder or rename that file"
                )
            plan.append((src, dst))
        for src, dst in plan:
            dst.parent.mkdir(parents=True, exist_ok=True)
            if not dst.exists():
                shutil.copy2(src, dst)

    def project_json(self) -> str:
        return dump_project(self.doc)

    def load_json(self, text: str, source: str = "uploaded project") -> None:
        """Replace the document by a project given as JSON text (undoable)."""
        from cadpath.project.document import decode_json

        doc = parse_project(decode_json(text, source), source)
        self._check_meshes(doc)
        with self.lock:
            self.commit(doc, f"open {source}")
            # a project opened from elsewhere is saved only under a name the user confirms
            self.project.path = None
