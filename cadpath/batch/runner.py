"""Running a study on Dask: every item a task (a local cluster by default, workers = cores, or an
existing ``dask.distributed`` scheduler), the base search's grid split into tasks of its own,
results cached by each item's content so a rerun does only what changed, every file written
atomically, progress as it goes, a broken item recorded while the others go on.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadpath.batch.items import item_key, run_item
from cadpath.batch.report import as_csv, as_html, as_json
from cadpath.batch.study import Study, StudyError


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the whole new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass(frozen=True)
class StudyRun:
    """What a run did."""

    results: tuple[dict[str, Any], ...]
    computed: tuple[str, ...]
    """The items computed in this run (the others came from the cache)."""
    wall: float
    out: Path

    @property
    def failed(self) -> list[str]:
        return [r["name"] for r in self.results if r["status"] != "ok"]


def _client(scheduler: str | None, workers: int | None, timeout: float = 10.0) -> Any:
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as err:
            raise StudyError(
                f"cannot reach the Dask scheduler at {scheduler!r} ({err}); start one (dask scheduler) or leave "
                "--scheduler out for a local cluster"
            ) from None
    import dask

    n = workers or os.cpu_count() or 1
    # cadpath reads STEP files in a child process of its own (cadpath.isolation): workers may have children
    dask.config.set({"distributed.worker.daemon": False})
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
        silence_logs=40,
    )  # fmt: skip
    return Client(cluster)


def _item_folder(out: Path, name: str) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_.+" else "_" for c in name) or "item"
    return out / "items" / safe


def run_study(
    study: Study,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    client: Any = None,
    timeout: float = 10.0,
) -> StudyRun:
    """Run ``study`` into the folder ``out`` (see the module docstring): ``out/items/<item>/`` holds
    each item's programs, its varied project and result; ``out/report.html``, ``.json``, ``.csv``
    the table; ``out/cache/`` the results by content key. ``client``: an existing Dask client to
    run on; ``timeout``: how long to try reaching ``scheduler`` [s].

    Raises:
        StudyError: the scheduler cannot be reached.
    """
    folder = Path(out).resolve()
    started = time.perf_counter()
    settings = study.settings()
    specs: list[dict[str, Any]] = [{"name": i.name, "project": i.project, "variant": i.variant} for i in study.items]
    keys = [item_key(s, settings) for s in specs]
    results: dict[str, dict[str, Any]] = {}
    for spec, key in zip(specs, keys, strict=True):
        cached = folder / "cache" / f"{key}.json"
        if cached.is_file():
            with contextlib.suppress(json.JSONDecodeError):  # writes are atomic; a hand-edited file: redo it
                results[spec["name"]] = json.loads(cached.read_text(encoding="utf-8"))
    todo = [(s, k) for s, k in zip(specs, keys, strict=True) if s["name"] not in results]
    computed: list[str] = []

    def say(done: int) -> None:
        if progress is not None:
            failed = sum(1 for r in results.values() if r["status"] != "ok")
            running = ""
            if own is not None:
                try:
                    running = f", tasks running {sum(len(v) for v in own.processing().values())}"
                except Exception:  # the count is a courtesy
                    running = ""
            bar = "#" * round(20 * len(results) / max(len(specs), 1))
            progress(
                f"[{bar:<20}] items {len(results)}/{len(specs)} ({len(specs) - len(todo)} cached, "
                f"{failed} failed{running})"
            )

    own = None
    if todo:
        own = client or _client(scheduler, workers, timeout)
        try:
            from distributed import as_completed

            say(0)
            futures = {own.submit(run_item, s, settings, key=f"item-{k}", pure=False): (s, k) for s, k in todo}
            for future in as_completed(futures):
                spec, key = futures[future]
                try:
                    result = future.result()
                except Exception as err:  # the worker died or the task was lost
                    result = {"name": spec["name"], "status": "error", "error": f"{type(err).__name__}: {err}"}
                results[spec["name"]] = result
                computed.append(spec["name"])
                _write_item(folder, spec, result)
                if result["status"] == "ok":  # a failure is not cached: the next run tries again
                    write_atomic(folder / "cache" / f"{key}.json", json.dumps(result))
                say(len(computed))
        finally:
            if client is None:
                cluster = getattr(own, "cluster", None)
                own.close()
                if cluster is not None:
                    cluster.close()
    ordered = [results[s["name"]] for s in specs]
    wall = time.perf_counter() - started
    write_atomic(folder / "report.json", as_json(study, ordered, wall, len(computed)))
    write_atomic(folder / "report.csv", as_csv(ordered))
    write_atomic(folder / "report.html", as_html(study, ordered, wall, len(computed)))
    if progress is not None and not todo:
        progress(f"items {len(specs)}/{len(specs)}: every item from the cache")
    return StudyRun(tuple(ordered), tuple(computed), wall, folder)


def _write_item(folder: Path, spec: dict[str, Any], result: dict[str, Any]) -> None:
    """An item's files: its programs, its result and (a variant) the varied project the worker
    ran, with its meshes beside it."""
    from cadpath.batch.variants import save_beside
    from cadpath.project import Project, ProjectDoc

    here = _item_folder(folder, spec["name"])
    for name, text in result.get("programs", {}).items():
        write_atomic(here / name, text)
    if result["status"] == "ok" and result.get("project") is not None:
        varied = Project(ProjectDoc.model_validate(result["project"]), Path(spec["project"]).resolve().parent)
        save_beside(varied, here / "project.json")
    kept = {k: v for k, v in result.items() if k not in ("programs", "project")}
    write_atomic(here / "result.json", json.dumps(kept, indent=2))


__all__ = ["StudyRun", "run_study", "write_atomic"]
