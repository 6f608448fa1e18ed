"""What a robot program moves, whatever its language: the motion list every reader gives.

Poses are the TCP in the controller's base frame (the work object or $BASE composed in), metres;
joints are the controller's, radians. Each move keeps the file line it came from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from cadpath.checks import FloatArray

#: A character no number of the grammars holds: a bulk pass that finds one leaves the line to the
#: grammar (``float()`` takes "inf", "+5" and "1_0", which the grammars refuse).
NOT_A_NUMBER = re.compile(r"[^0-9eE.,\- \t]")


@dataclass(frozen=True, eq=False)
class ProgramMove:
    """One motion instruction of a program."""

    kind: str
    """"joint", "linear" or "circular"."""
    line: int
    """The file line of the instruction (from 1)."""
    pose: FloatArray | None = None
    """The TCP at the move's end in the controller's base frame, (4, 4) [m]; None for a joint
    move given in joints."""
    joints: FloatArray | None = None
    """The controller's joints at the end of a joint move given in joints, (6,) [rad]."""
    via: FloatArray | None = None
    """A circular move's via point, (4, 4) [m]."""
    blend: float = 0.0
    """The blend radius, zone or approximation distance at the move's end [m] (0: reached exactly;
    Fanuc: the CNT value / 100 as a fraction, see :mod:`cadpath.programs.motion`)."""
    speed: float | None = None
    """The TCP speed [m/s] (None: the controller's default or a joint move)."""
    config: tuple = ()
    """The configuration data written with the point (RAPID confdata, KRL Status and Turn, Fanuc CONFIG)."""
    label: str = ""
    """The point's name or the instruction's comment."""


@dataclass(frozen=True, eq=False)
class Unsupported:
    """An instruction the reader does not carry over (named with where it is)."""

    line: int
    column: int
    text: str


@dataclass(frozen=True, eq=False)
class Program:
    """A program read back: its moves in order, tool and work object, what was left out."""

    language: str
    name: str
    moves: tuple[ProgramMove, ...]
    tool: FloatArray = field(default_factory=lambda: np.eye(4))
    """The TCP in the controller's flange frame (its tool 0), (4, 4) [m]."""
    frame: FloatArray = field(default_factory=lambda: np.eye(4))
    """The work object / base / user frame the points are given in, in the controller's base frame."""
    unsupported: tuple[Unsupported, ...] = ()

    def poses(self) -> FloatArray:
        """The Cartesian moves' end poses, (M, 4, 4)."""
        return np.stack([m.pose for m in self.moves if m.pose is not None])

    def describe_unsupported(self) -> list[str]:
        return [f"line {u.line}, column {u.column}: {u.text} (not carried over)" for u in self.unsupported]


def finite(program: Program) -> Program:
    """The program, once every number it moves by is finite (a value like ``1E999`` overflows).

    Raises:
        ProgramError: naming the first move whose pose, via, joints, speed or blend is not finite.
    """
    from cadpath.errors import ProgramError

    for arr in (program.tool, program.frame):
        if not np.all(np.isfinite(arr)):
            raise ProgramError(f"the {program.language} program's tool or frame is not a finite number")
    moves = program.moves
    arrays = [a for m in moves for a in (m.pose, m.via, m.joints) if a is not None]
    numbers = [m.blend for m in moves] + [m.speed for m in moves if m.speed is not None]
    poses = [a for a in arrays if a.shape == (4, 4)]
    total = (np.stack(poses).sum() if poses else 0.0) + sum(float(a.sum()) for a in arrays if a.shape != (4, 4))
    if np.isfinite(total) and np.isfinite(np.sum(numbers)):  # one sum: inf and nan do not cancel out
        return program
    for m in moves:  # which one
        for name in ("pose", "via", "joints"):
            value = getattr(m, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise ProgramError(f"line {m.line}: the move's {name} is not a finite number", line=m.line)
        if not np.isfinite(m.blend) or (m.speed is not None and not np.isfinite(m.speed)):
            raise ProgramError(f"line {m.line}: the move's speed or blend is not a finite number", line=m.line)
    return program


__all__ = ["NOT_A_NUMBER", "Program", "ProgramMove", "Unsupported", "finite"]
