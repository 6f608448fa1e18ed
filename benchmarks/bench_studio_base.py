"""Benchmark: base placement in the studio, from the click in the browser to the result shown.

Run: ``python benchmarks/bench_studio_base.py [--runs N]``. The demo studio runs in-process on
127.0.0.1, driven by headless Debian Chromium: the Optimise tab, *Run base placement* over both
paths (the panel's default ranges: 618 placements), until the status line gives the result. Each
run also checks that the search reported its progress before it ended. Goal (issue 29): under
10 s. Printed beside it: the same search called directly in the library (what the click costs
on top of it).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cadpath.studio.state import StudioState  # noqa: E402
from cadpath.studio.studio import Studio  # noqa: E402

from tests.browser import ARGS, CHROMIUM, free_port, open_page, wait_for  # noqa: E402


def main() -> None:
    from playwright.sync_api import sync_playwright

    from cadpath.optimize import optimize_base

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp()) / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    studio = Studio(StudioState.open(folder / "project.json"), port=free_port())
    said: list[str] = []
    set_status = studio.set_status

    def record(text: str) -> None:
        said.append(text)
        set_status(text)

    studio.set_status = record  # type: ignore[method-assign]
    times, progressed = [], []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
            page = open_page(browser, studio)
            page.get_by_role("tab", name="Optimise").click()
            for _ in range(args.runs):
                studio.state.analysis.base_search = None
                said.clear()
                t0 = time.perf_counter()
                page.get_by_role("button", name="Run base placement").click()
                wait_for(
                    lambda: (
                        studio.state.analysis.base_search is not None
                        and studio.status_text.startswith("base placement for")
                    ),
                    what="the base placement's result",
                )
                times.append(time.perf_counter() - t0)
                progressed.append(any("%" in t and "Cancel" in t for t in said))
            browser.close()
        project = studio.state.project
        paths = [project.targets(p.name) for p in project.doc.paths]
        t0 = time.perf_counter()
        result = optimize_base(project.robot(), paths, x=(-0.3, 0.3), y=(-0.3, 0.3), cell=project.cell().world_meshes())
        t_lib = time.perf_counter() - t0
    finally:
        studio.server.stop()
    best = min(times)
    print(f"the demo's two paths, {result.evaluated} placements; load {os.getloadavg()[0]:.2f}")
    print(
        f"studio, click -> result shown: {', '.join(f'{t:.2f}' for t in times)} s; best {best:.2f} s "
        f"(goal < 10 s: {'met' if best < 10.0 else 'NOT met'}); progress shown in every run: {all(progressed)}"
    )
    print(f"the same search in the library: {t_lib:.2f} s")


if __name__ == "__main__":
    main()
