"""Robot programs read back: URScript, ABB RAPID, KUKA KRL and Fanuc TP into one motion list
(:class:`~cadpath.programs.moves.Program`), each with a grammar (lark) of its own.

``read_program(path)`` picks the reader by the file's ending (a KRL ``.src`` takes its ``.dat``
from beside it); ``read_text(text, language)`` reads text.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cadpath.errors import ProgramError
from cadpath.programs.fanuc import read_fanuc
from cadpath.programs.krl import read_krl
from cadpath.programs.moves import Program, ProgramMove, Unsupported
from cadpath.programs.rapid import read_rapid
from cadpath.programs.urscript import read_urscript

#: The reader of each language, and the file endings it reads.
READERS: dict[str, Any] = {"urscript": read_urscript, "rapid": read_rapid, "krl": read_krl, "fanuc": read_fanuc}
ENDINGS = {".script": "urscript", ".urp": "urscript", ".mod": "rapid", ".prg": "rapid", ".src": "krl", ".ls": "fanuc"}


@contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector held off while a reader builds its many small objects (none of
    them cyclic): it would otherwise walk them again and again (measured: a fifth of a large read)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def read_text(text: str, language: str, dat: str = "") -> Program:
    """A program given as text in ``language`` (one of :data:`READERS`); ``dat``: a KRL .dat."""
    if language not in READERS:
        raise ProgramError(f"programs are read in {', '.join(READERS)}, got {language!r}")
    if not text.strip():
        raise ProgramError(f"the {language} program is empty (line 1)", line=1, column=1)
    with _collector_paused():
        if language == "krl":
            return read_krl(text, dat)
        return READERS[language](text)


def read_program(path: str | Path, language: str | None = None) -> Program:
    """A program file (the language from its ending unless given)."""
    file = Path(path)
    lang = language or ENDINGS.get(file.suffix.lower())
    if lang is None:
        raise ProgramError(f"{file.name}: a program file ends in {', '.join(ENDINGS)} (or give the language)")
    try:
        text = file.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise ProgramError(f"cannot read {file}: {err.strerror or err}") from None
    dat = ""
    if lang == "krl":
        beside = file.with_suffix(".dat")
        dat = beside.read_text(encoding="utf-8", errors="replace") if beside.is_file() else ""
    return read_text(text, lang, dat)


__all__ = ["ENDINGS", "READERS", "Program", "ProgramMove", "Unsupported", "read_program", "read_text"]
