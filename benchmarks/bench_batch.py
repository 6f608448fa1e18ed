"""Benchmark: a batch study on Dask (cadpath.batch): the example study (12 variants of the demo:
reach with collisions, timing and a URScript program for both paths) at 1 and 2 local workers,
the cluster's overhead per task, and each item's own compute time, in one run.

Run: ``python benchmarks/bench_batch.py``. Prints the speedup, the overhead and an extrapolation
of the measured per-item costs to a 16-worker cluster and 1,000 variants.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cadpath.batch import read_study, run_study  # noqa: E402


def _noop(x: int) -> int:
    return x


def main() -> None:
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.worker.daemon": False})
    study = read_study(ROOT / "examples" / "study" / "study.json")
    print(f"{len(study.items)} items, steps {', '.join(study.steps)}; load {os.getloadavg()[0]:.1f}")
    walls = {}
    per_item: list[float] = []
    for workers in (1, 2):
        started = time.perf_counter()
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
            silence_logs=40,
        )  # fmt: skip
        client = Client(cluster)
        up = time.perf_counter() - started
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            run = run_study(study, out, client=client)
            walls[workers] = time.perf_counter() - t
        if workers == 1:
            per_item = [r["seconds"] for r in run.results]
        n = 400
        t = time.perf_counter()
        client.gather(client.map(_noop, range(n), pure=False))
        overhead = (time.perf_counter() - t) / n
        client.close()
        cluster.close()
        print(f"{workers} worker{'s' if workers > 1 else ' '}: study {walls[workers]:6.1f} s (cluster start {up:.1f} s), "
              f"overhead {overhead * 1e3:.2f} ms per task ({n} empty tasks)")  # fmt: skip
    speedup = walls[1] / walls[2]
    mean = statistics.mean(per_item)
    print(f"speedup 1 -> 2 workers: {speedup:.2f}x (ideal 2.00x on 2 cores)")
    print(f"per item (its own compute, 1 worker): mean {mean:.2f} s, max {max(per_item):.2f} s, "
          f"first {per_item[0]:.2f} s (a fresh worker loads the cell and the collision model)")  # fmt: skip
    warm = statistics.mean(per_item[1:]) if len(per_item) > 1 else mean
    est = 1000 * warm / 16
    print(f"1,000 variants on 16 workers: about {est:.0f} s ({est / 60:.1f} min) of compute "
          f"= 1000 x {warm:.2f} s / 16, plus a first item per worker ({per_item[0]:.1f} s) and {overhead * 1e3:.1f} ms "
          "per task of scheduling")  # fmt: skip


if __name__ == "__main__":
    main()
