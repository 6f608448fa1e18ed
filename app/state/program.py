"""The station's program in the studio: its paths in order (the document's ``program``), edited
with undo like everything else, planned, timed part by part and played back end to end
(:mod:`cadpath.job`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.project.schema import ProgramDoc, ProgramItemDoc

from .history import DocumentState, StudioError


@dataclass(frozen=True)
class PlannedProgram:
    """The last plan: its :class:`cadpath.job.JobPlan` and its timeline for playback."""

    plan: Any
    t: Any
    """Times of the playback samples [s], (M,)."""
    q: Any
    """Joints at those times, (M, 6) [rad]."""
    doc: Any
    """The document version planned (each edit makes a new one; a plan of another is stale)."""


class ProgramEditor:
    """Edits of the document's program, its plan and playback."""

    def __init__(self, document: DocumentState) -> None:
        self.document = document
        self.planned: PlannedProgram | None = None

    # -- the document ------------------------------------------------------------------------

    def items(self) -> list[ProgramItemDoc]:
        program = self.document.doc.program
        return list(program.items) if program is not None else []

    def _edit(self) -> tuple[Any, ProgramDoc]:
        doc = self.document.edit()
        if doc.program is None:
            doc.program = ProgramDoc()
        return doc, doc.program

    def _index(self, index: int) -> int:
        n = len(self.items())
        if not 0 <= index < n:
            raise StudioError(f"the program has no item {index + 1} (it has {n})")
        return index

    def add(self, path: str) -> None:
        self.document.path(path)
        doc, program = self._edit()
        program.items.append(ProgramItemDoc(path=path))
        self.document.commit(doc, f"add {path} to the program")

    def remove(self, index: int) -> None:
        i = self._index(index)
        doc, program = self._edit()
        gone = program.items.pop(i)
        self.document.commit(doc, f"remove {gone.path} from the program")

    def move(self, index: int, by: int) -> None:
        i = self._index(index)
        j = int(np.clip(i + by, 0, len(self.items()) - 1))
        if i == j:
            raise StudioError(f"item {i + 1} is already {'first' if by < 0 else 'last'}")
        doc, program = self._edit()
        program.items.insert(j, program.items.pop(i))
        self.document.commit(doc, f"move {program.items[j].path} {'up' if by < 0 else 'down'} in the program")

    def reverse(self, index: int) -> None:
        i = self._index(index)
        doc, program = self._edit()
        program.items[i].reversed = not program.items[i].reversed
        self.document.commit(
            doc, f"run {program.items[i].path} {'reversed' if program.items[i].reversed else 'forwards'}"
        )

    def set_link(self, index: int, strategy: str) -> None:
        from cadpath.job.links import STRATEGIES

        i = self._index(index)
        if strategy not in STRATEGIES:
            raise StudioError(f"a link is one of {', '.join(STRATEGIES)}, got {strategy!r}")
        if self.items()[i].link == strategy:
            return
        doc, program = self._edit()
        program.items[i].link = strategy  # type: ignore[assignment]  # checked against STRATEGIES above
        self.document.commit(doc, f"link to {program.items[i].path}: {strategy}")

    def set_home(self, home_deg: Any) -> None:
        from cadpath.export.calibration import parse_joints

        try:
            home = None if home_deg in (None, "") else [float(v) for v in parse_joints(str(home_deg))]
        except Exception as err:
            raise StudioError(f"home must be six joint angles in degrees, 'j1,...,j6': {err}") from None
        program = self.document.doc.program
        if (program.home_deg if program is not None else None) == home:
            return
        doc, program = self._edit()
        program.home_deg = home
        self.document.commit(doc, "program home")

    # -- plan and playback -------------------------------------------------------------------

    def plan(self, order: str = "given", speed: float = 0.05, accel: float = 0.5) -> PlannedProgram:
        """Plan the program as the document has it (or, empty, every path in the list's order)."""
        from cadpath.errors import CadpathError
        from cadpath.job import plan_job
        from cadpath.job.plan import timeline
        from cadpath.timing import JointMoves

        project = self.document.project
        from cadpath.export.registry import programs_for
        from cadpath.robot.models import spec

        arm = spec(project.doc.robot.model)
        moves = JointMoves(programs_for(arm.vendor)[0], 0.5, arm.max_tcp_speed)
        try:
            plan = plan_job(project, order=order, speed=speed, accel=accel, joint_moves=moves)
        except CadpathError as err:
            raise StudioError(f"the program cannot be planned: {err}") from err
        t, q = timeline(plan)
        self.planned = PlannedProgram(plan, t, q, self.document.doc)
        return self.planned

    def stale(self) -> bool:
        return self.planned is None or self.planned.doc is not self.document.doc

    def joints_at(self, at: float) -> Any:
        if self.planned is None:
            raise StudioError("plan the program first ('Plan the program')")
        t, q = self.planned.t, self.planned.q
        k = int(np.clip(np.searchsorted(t, at), 1, len(t) - 1))
        f = 0.0 if t[k] <= t[k - 1] else float(np.clip((at - t[k - 1]) / (t[k] - t[k - 1]), 0.0, 1.0))
        return (1 - f) * q[k - 1] + f * q[k]

    def files(self, fmt: str | None = None) -> list[tuple[str, str]]:
        from cadpath.errors import CadpathError
        from cadpath.export.registry import programs_for
        from cadpath.job import write_program
        from cadpath.robot.models import spec

        if self.planned is None or self.stale():
            raise StudioError("plan the program first ('Plan the program'): the document changed since")
        arm = spec(self.document.doc.robot.model)
        try:
            return write_program(self.planned.plan, fmt or programs_for(arm.vendor)[0])
        except CadpathError as err:
            raise StudioError(str(err)) from err


__all__ = ["PlannedProgram", "ProgramEditor"]
