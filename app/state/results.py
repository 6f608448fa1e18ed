"""Results derived from the document: targets, deviation and chord error, reachability.

They are cached on each path's content (its segments and tool rotation, with the cell they are
measured against), not on its name or on the whole document: an edit of one path re-derives that
path only, renaming or re-framing a path re-derives nothing, and undo finds the earlier results.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from weakref import WeakKeyDictionary

import numpy as np
from numpy.typing import NDArray

from cadpath.path.circle import circle_from_points
from cadpath.path.deviation import segment_deviation
from cadpath.path.kinds import kind_of
from cadpath.path.targets import Targets
from cadpath.project import Project
from cadpath.project.schema import PathDoc, segments_digest

from .history import DocumentState, StudioError, TextOf

#: Results kept per cache (paths of the current version and of recent undo steps).
CACHE_SIZE = 512


@dataclass
class Derived:
    """Results derived from one path's content."""

    targets: Targets
    kinds: list[str]
    """The build mode (:data:`cadpath.path.kinds.KINDS`) of each library segment."""
    deviation: NDArray[np.float64]
    """Distance of each target from its intended curve [m], shape (N,)."""
    deviation_percent: NDArray[np.float64]
    """Radial deviation in % of the radius for arc and three-point Nagata targets, else 0."""
    chord: NDArray[np.float64]
    """Chord error at each target: the larger of the moves into and out of it [m], shape (N,)."""


class LRU(OrderedDict[str, Any]):
    """A dict that forgets its least recently used entries beyond ``size``."""

    def __init__(self, size: int = CACHE_SIZE) -> None:
        super().__init__()
        self.size = size

    def get_recent(self, key: str) -> Any:
        if key not in self:
            return None
        self.move_to_end(key)
        return self[key]

    def put(self, key: str, value: Any) -> None:
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.size:
            self.popitem(last=False)


class Results:
    """The results derived from the document, cached on what they depend on; it derives every
    path of a document before that document is committed (a :attr:`DocumentState.derivers`
    listener) and builds the collision model off the lock (a preparer)."""

    def __init__(self, document: DocumentState) -> None:
        self.document = document
        self._derived = LRU()
        self._reach = LRU()
        self._content = TextOf(lambda p: json.dumps(p.tool_rotation) + segments_digest(p.segments), 4 * CACHE_SIZE)
        self._robot: tuple[str, Any, Any] | None = None
        self._memos: dict[str, Any] = {}
        """Per path name, its last reachability check (:class:`cadpath.reach.ReachMemo`): the next
        check of an edited long path takes the unchanged IK and collision verdicts from it."""
        self._memo_lock = threading.Lock()
        """One check at a time uses the memos (a panel's read may run off the document's lock)."""
        self._station_memo: tuple[str, dict[bytes, Any]] = ("", {})
        self.derive_count = 0
        """How many times a path's results were computed (not found in the cache)."""
        self.config: dict[str, int] = {}
        """Pinned IK configuration for the reachability check, e.g. {"elbow": 1}."""
        document.derivers.append(self.derive_in)
        document.preparers.append(self.prepare)

    def _cell_key(self, project: Project) -> str:
        return str([c.model_dump_json() for c in project.doc.cell])

    def content_key(self, path: PathDoc, project: Project | None = None) -> str:
        """What a path's results depend on: its segments, tool rotation and the cell."""
        return self._cell_key(project or self.document.project) + self._content(path)

    def derived(self, name: str) -> Derived | None:
        """Targets and deviation of a path (None for a path without segments)."""
        return self.derive_in(self.document.project, self.document.path(name))

    def derive_in(self, project: Project, path: PathDoc) -> Derived | None:
        """A path's results in ``project`` (a candidate or the document's); None without segments."""
        if not path.segments:
            return None
        key = self.content_key(path, project)
        found = self._derived.get_recent(key)
        if found is not None:
            return found
        result = _derive(project, path.name)
        self.derive_count += 1
        self._derived.put(key, result)
        return result

    def prepare(self, candidate: Project) -> Callable[[], None]:
        """Build a candidate's robot and collision model (off the lock); kept once it is adopted."""
        robot, checker = candidate.checker()
        key = candidate.doc.robot.model_dump_json() + self._cell_key(candidate)

        def adopt() -> None:
            self._robot = (key, robot, checker)

        return adopt

    def robot(self) -> tuple[Any, Any]:
        """The placed robot and its collision checker for the cell (cached on robot and cell)."""
        key = self.document.project.doc.robot.model_dump_json() + self._cell_key(self.document.project)
        if self._robot is None or self._robot[0] != key:
            self._robot = (key, *self.document.project.checker())
        return self._robot[1], self._robot[2]

    def reach(self, name: str, *, compute: bool = True) -> Any:
        """The reachability report of a path (cached); None if not computed and ``compute`` is False."""
        from cadpath.reach import ReachMemo, check_reachability

        d = self.derived(name)
        if d is None:
            return None
        key = (
            self.content_key(self.document.path(name))
            + self.document.project.doc.robot.model_dump_json()
            + str(sorted(self.config.items()))
        )
        found = self._reach.get_recent(key)
        if found is not None or not compute:
            return found
        robot, checker = self.robot()
        with self._memo_lock:
            if len(self._memos) > len(self.document.doc.paths) + 8:  # paths gone or renamed
                self._memos.clear()
            memo = self._memos.setdefault(name, ReachMemo())
            report = check_reachability(robot, d.targets, cell=checker, config=self.config or None, memo=memo)
        self._reach.put(key, report)
        return report

    def result_key(self, names: list[str], *, base: bool = True) -> str:
        """What an analysis of the paths ``names`` depends on: their content (with the cell), the
        robot (its base too, unless ``base`` is False) and the pinned configuration; an overlay
        showing that analysis goes when this changes."""
        robot = self.document.doc.robot.model_dump(exclude=set() if base else {"base"})
        present = {p.name for p in self.document.doc.paths}
        paths = [self.content_key(self.document.path(n)) if n in present else "" for n in names]
        return str((paths, robot, sorted(self.config.items())))

    def set_config(self, shoulder: int = 0, wrist: int = 0, elbow: int = 0) -> None:
        """Pin IK configuration signs (+1 or -1; 0 leaves that choice free) and recheck."""
        for label, value in (("shoulder", shoulder), ("wrist", wrist), ("elbow", elbow)):
            if value not in (-1, 0, 1):
                raise StudioError(f"{label} must be +1, -1 or 0 (free), got {value!r}")
        self.config = {k: v for k, v in (("shoulder", shoulder), ("wrist", wrist), ("elbow", elbow)) if v}
        self.document.notify()

    def station_check(self, approach: float) -> Any:
        """Every path with segments, its approach and retract, and the joint moves between them,
        checked against the whole cell (:func:`cadpath.reach.check_station`) with approach and retract
        lines ``approach`` [m] long; cached on what it
        depends on, so only a change recomputes it."""
        from cadpath.reach import check_station

        names = [p.name for p in self.document.doc.paths if p.segments and self.derived(p.name) is not None]
        key = (
            "station"
            + str([(n, self.content_key(self.document.path(n))) for n in names])
            + self.document.doc.robot.model_dump_json()
            + str(sorted(self.config.items()))
            + repr(float(approach))
        )
        found = self._reach.get_recent(key)
        if found is not None:
            return found
        robot, checker = self.robot()
        reports = {n: self.reach(n) for n in names}
        same = self.document.doc.robot.model_dump_json() + self._cell_key(self.document.project)
        same += str(sorted(self.config.items())) + repr(float(approach))
        if self._station_memo[0] != same or len(self._station_memo[1]) > 8 * CACHE_SIZE:
            self._station_memo = (same, {})  # the lines' and links' verdicts hold for this robot, cell, ...
        result = check_station(
            robot,
            [(n, self.document.project.targets(n)) for n in names],
            cell=checker,
            approach=float(approach),
            config=self.config or None,
            reports=reports,
            memo=self._station_memo[1],
        )
        self._reach.put(key, result)
        return result

    def stats(self, name: str) -> dict[str, float]:
        """Target count, min/mean/max step [m] and max deviation [m] of a path."""
        d = self.derived(name)
        if d is None:
            return {"targets": 0.0}
        steps = d.targets.steps
        return {
            "targets": float(len(d.targets)),
            "length": float(d.targets.s[-1]),
            "step_min": float(steps.min()) if len(steps) else 0.0,
            "step_mean": float(steps.mean()) if len(steps) else 0.0,
            "step_max": float(steps.max()) if len(steps) else 0.0,
            "deviation_max": float(np.max(np.abs(d.deviation))),
            "deviation_percent_max": float(np.max(np.abs(d.deviation_percent))),
        }


#: Deviation of a library segment's own targets, per segment object (its first target or not,
#: its target count): an edit of one segment of a long path measures only that one.
_DEVIATION: WeakKeyDictionary[Any, tuple[tuple[bool, int], str, NDArray[np.float64], NDArray[np.float64] | None]] = (
    WeakKeyDictionary()
)


def _derive(project: Project, name: str) -> Derived:
    targets = project.targets(name)
    path = project.build_path(name)
    pct = np.zeros(len(targets))
    kinds = []
    bounds = np.searchsorted(targets.segment, np.arange(len(path.segments) + 1)).tolist()
    docs = project.path_doc(name).segments
    owner = project.segment_owner(name)
    parts: list[NDArray[np.float64]] = []
    for i, seg in enumerate(path.segments):
        a, b = bounds[i], bounds[i + 1]
        # a segment's own targets (not projected onto the cell) measure the same every time: the
        # project keeps the segment object while its content is unchanged
        own = docs[owner[i]].projection in (None, "none")
        key = (i == 0, b - a)
        kept = _DEVIATION.get(seg) if own else None
        if kept is not None and kept[0] == key:
            kinds.append(kept[1])
            parts.append(kept[2])
            if kept[3] is not None:
                pct[a:b] = kept[3]
            continue
        kinds.append(kind_of(seg.kind, len(seg.points), getattr(seg, "normals", None) is not None).mode)
        idx = slice(a, b)
        d = segment_deviation(seg, targets.positions[idx])
        share = None
        if d is None:  # a curve from surface normals stands for the surface: measure from it
            on_surface, _ = project.cell().surface_along(targets.positions[idx], targets.poses[idx, :3, 2])
            d = np.linalg.norm(targets.positions[idx] - on_surface, axis=1)
        else:
            if len(seg.points) == 3:
                share = 100.0 * d / circle_from_points(*seg.points).radius
                pct[idx] = share
            if own:
                _DEVIATION[seg] = (key, kinds[-1], d, share)
        parts.append(d)
    dev = np.concatenate(parts) if parts else np.zeros(0)
    chord = np.zeros(len(targets))
    if len(targets) > 1:
        err = targets.chord_error
        chord[:-1] = err
        chord[1:] = np.maximum(chord[1:], err)
    return Derived(targets, kinds, dev, pct, chord)
