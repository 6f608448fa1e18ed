"""Work that may crash or run away (foreign readers: OpenCascade's STEP reader, mesh loaders) run
in a worker process with a time and a memory limit, so that a segmentation fault, an endless loop
or an allocation storm in a library is a named error and the caller lives on.

Workers come from a fork server (one clean process that forks them; the studio's threads are not
copied). The limits are :data:`READ_SECONDS` and :data:`READ_MEMORY_MB`, also settable by the
environment variables ``CADPATH_READ_SECONDS`` and ``CADPATH_READ_MEMORY_MB``.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from typing import Any

from cadpath.errors import CadpathError, IsolationError

#: The longest a foreign reader may take [s].
READ_SECONDS = float(os.environ.get("CADPATH_READ_SECONDS", "60"))
#: The most address space a foreign reader may use [MB].
READ_MEMORY_MB = int(os.environ.get("CADPATH_READ_MEMORY_MB", "2048"))

_CONTEXT: Any = None
_LOCK = threading.Lock()
_STARTING = threading.local()
#: The peak resident memory of the last worker that answered [MB] (None: it crashed or was stopped).
last_peak_mb: float | None = None


def _context() -> Any:
    global _CONTEXT
    with _LOCK:
        if _CONTEXT is None:
            from multiprocessing import spawn

            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(
                ["numpy", "trimesh", "cadpath.errors", "cadpath.cell.meshes", "OCP.STEPControl", "OCP.BRepMesh"]
            )
            original = spawn.get_preparation_data

            def preparation(name: str) -> dict[str, Any]:
                data: dict[str, Any] = original(name)
                if getattr(_STARTING, "on", False):  # our workers need no copy of the main module
                    data.pop("init_main_from_path", None)
                    data.pop("init_main_from_name", None)
                return data

            spawn.get_preparation_data = preparation
            _CONTEXT = ctx
        return _CONTEXT


def _child(conn: Any, fn: Callable[..., Any], args: tuple[Any, ...], memory_mb: int) -> None:
    import resource

    limit = memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        result: tuple[bool, Any] = (True, fn(*args))
    except MemoryError:
        result = (False, f"it needs more than the reader's {memory_mb:,} MB of memory")
    except CadpathError as err:
        result = (False, err)
    except Exception as err:  # a foreign library's own error: named, with its type
        result = (False, f"{type(err).__name__}: {err}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    try:
        conn.send((*result, peak))
    except MemoryError:
        conn.send((False, f"its result needs more than the reader's {memory_mb:,} MB of memory", peak))
    conn.close()


def run_isolated(
    fn: Callable[..., Any],
    *args: Any,
    what: str,
    seconds: float | None = None,
    memory_mb: int | None = None,
) -> Any:
    """``fn(*args)`` in a worker process (``fn`` and the result must pickle).

    Raises:
        IsolationError: the worker crashed (the signal named), took longer than ``seconds`` (it is
            killed), or ran out of ``memory_mb``; ``what`` starts the message.
        CadpathError: the one ``fn`` raised.
    """
    global last_peak_mb
    last_peak_mb = None
    seconds = READ_SECONDS if seconds is None else float(seconds)
    memory_mb = READ_MEMORY_MB if memory_mb is None else int(memory_mb)
    ctx = _context()
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn, args, memory_mb), daemon=True)
    _STARTING.on = True
    try:
        proc.start()
    finally:
        _STARTING.on = False
    send.close()
    try:
        if not receive.poll(seconds):
            proc.kill()
            proc.join()
            raise IsolationError(
                f"{what}: reading it took longer than {seconds:g} s and was stopped "
                "(CADPATH_READ_SECONDS raises the limit)"
            )
        try:
            ok, value, last_peak_mb = receive.recv()
        except EOFError:
            proc.join()
            code = proc.exitcode
            how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
            raise IsolationError(f"{what}: the reader crashed ({how}); the file is not readable") from None
    finally:
        receive.close()
    proc.join()
    if ok:
        return value
    if isinstance(value, CadpathError):
        raise value
    raise IsolationError(f"{what}: {value}")


__all__ = ["READ_MEMORY_MB", "READ_SECONDS", "IsolationError", "run_isolated"]
