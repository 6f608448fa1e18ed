"""Loops compiled with numba, on first use.

A few inner loops are sequential or touch every element once, where numpy pays a call, a
temporary and a pass over memory per operation (the rotation search's dynamic programme, the
poses written from quaternions). They are written as plain Python over arrays and compiled when
first called: importing numba costs a quarter of a second, which a session that never calls
them does not pay, and the machine code is kept beside the module (``cache=True``), so a later
process loads it in a fraction of a second. No fast-math: the compiled loop does the arithmetic
the array form does, in the same order, and gives the same numbers.

A loop that may run on several cores iterates over ``prange(n)`` (a global of its module):
``range`` when the function runs as Python, ``numba.prange`` once it is compiled.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

#: From this many elements on, the library's element-wise passes run compiled (below it, the first
#: call's loading would cost more than it saves; both give the same numbers).
FROM = 50_000


def prange(*args: int) -> range:
    """``range`` in Python; the compiled loop's ``numba.prange`` (see the module)."""
    return range(*args)


#: One compiled parallel loop at a time: each already uses every core, and numba's simplest
#: threading layer (the one left when neither TBB nor OpenMP loads) aborts the process when two
#: threads launch parallel loops at once (a studio search beside an edit, say).
_PARALLEL = threading.Lock()


class Compiled:
    """``fn`` compiled on its first call (``parallel``: its ``prange`` loops on every core)."""

    def __init__(self, fn: Callable[..., Any], *, parallel: bool = False) -> None:
        self.fn, self.parallel = fn, parallel
        self._jitted: Callable[..., Any] | None = None
        self._compiling = threading.Lock()

    def __call__(self, *args: Any) -> Any:
        if self._jitted is None:
            with self._compiling:
                self._compile()
        assert self._jitted is not None
        if self.parallel:
            with _PARALLEL:
                return self._jitted(*args)
        return self._jitted(*args)

    def _compile(self) -> None:
        if self._jitted is None:
            import numba

            if "prange" in self.fn.__globals__:
                self.fn.__globals__["prange"] = numba.prange
            try:
                self._jitted = numba.njit(cache=True, nogil=True, parallel=self.parallel)(self.fn)
            except RuntimeError:  # nowhere to keep the machine code (a read-only install): compile each run
                self._jitted = numba.njit(nogil=True, parallel=self.parallel)(self.fn)


__all__ = ["FROM", "Compiled", "prange"]
