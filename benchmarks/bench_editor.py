"""Benchmark: the studio's latency at size, and the demo's first frame in the browser.

Run: ``python benchmarks/bench_editor.py [--edits N] [--no-browser]``.

1. A step edit on one path of a project of 1,000 and of 10,000 linear segments (20 raster paths of
   50 or 500 segments, k = 5 mm; then all in one path, which the edit must derive whole): the time from the edit (``set_segment_options``, what
   the Step field commits) to every scene handle and panel updated, in an in-process studio
   (viser queues the updates to the websocket when the call returns). Goals: 100 ms and 300 ms.
   The baseline measured in the same run is the same edit derived from scratch: the whole
   document validated, every path discretized and its deviation measured (what each edit cost
   before results were kept per path content).
   Then a key point of one segment in the middle of the one path moved (the Edit tab's drag),
   against the same edit with what is kept per segment and per check forgotten first: every
   segment validated, dumped, built, oriented and measured again, the whole path's IK and
   collisions computed again (the earlier code's work). Goals: 100 ms and 300 ms.
2. The demo's first rendered frame in headless Debian Chromium with software WebGL, best of 6
   interleaved with the baseline, the first frame of an empty viser server in the same browser
   (goal: within 1.2x of it). From opening the page to the work-piece's node in the scene, and to
   the first frame rendered after that, which draws it; for the studio as it is (the picture of the
   cell sent ahead of the panels) and with the replay as viser sends it (the earlier code); and
   to the studio's tabs shown, which the picture's frame delays.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cadpath.studio.state import StudioState  # noqa: E402
from cadpath.studio.state.results import _derive  # noqa: E402
from cadpath.studio.studio import Studio  # noqa: E402

from cadpath.project import Project, dump_project, parse_project  # noqa: E402
from cadpath.project.schema import PathDoc, SegmentDoc  # noqa: E402
from tests.browser import ARGS, CHROMIUM, free_port  # noqa: E402


def big_project(folder: Path, segments: int, paths: int = 20) -> Path:
    """The demo cell with ``paths`` raster paths of ``segments / paths`` linear segments (10 mm, 1 mm)."""
    shutil.copytree(ROOT / "assets" / "demo", folder)
    project = Project.open(folder / "project.json")
    doc = project.doc.model_copy(deep=True)
    per = segments // paths
    doc.paths = []
    for p in range(paths):
        y0 = -0.19 + 0.019 * p

        def point(k: int, y0: float = y0) -> list[float]:  # a raster: 20 columns, rows 1 mm apart
            row, col = divmod(k, 20)
            return [0.30 + 0.01 * (col if row % 2 == 0 else 19 - col), y0 + 0.001 * row, 0.1]

        segs = [
            SegmentDoc(kind="linear", points=[point(i), point(i + 1)], step=0.005, orientations=[[0.0, 1.0, 0.0, 0.0]])
            for i in range(per)
        ]
        doc.paths.append(PathDoc(name=f"p{p}", segments=segs))
    target = folder / "big.json"
    target.write_text(dump_project(doc))
    return target


def edit_latency(segments: int, edits: int, paths: int = 20) -> tuple[float, float, int]:
    folder = Path(tempfile.mkdtemp()) / "cell"
    state = StudioState.open(big_project(folder, segments, paths))
    studio = Studio(state, port=free_port())
    try:
        state.station.select(f"p{min(3, paths - 1)}")
        times = []
        for i in range(edits):
            t0 = time.perf_counter()
            with state.lock:
                # a new value every time: no result of an earlier edit can be reused
                state.station.set_segment_options(step=0.005 * (1.0 + 0.001 * (i + 1)))
            times.append(time.perf_counter() - t0)
        targets = sum(len(state.results.derived(p.name).targets) for p in state.doc.paths)
        scratch = []
        for _ in range(3):
            t0 = time.perf_counter()
            doc = parse_project(state.doc.model_dump(mode="json"), "bench")
            fresh = Project(doc, state.project.folder, state.project.path, state.project.cell())
            for p in doc.paths:
                _derive(fresh, p.name)
            scratch.append(time.perf_counter() - t0)
        return statistics.median(times), statistics.median(scratch), targets
    finally:
        studio.server.stop()


def move_latency(segments: int, edits: int, earlier: bool) -> tuple[float, int]:
    """A key point of one segment in the middle of a one-path project of ``segments`` moved (the
    Edit tab's drag), to every handle updated; ``earlier``: what is kept per segment and per check
    forgotten before each edit, so that every segment is validated, dumped, estimated, built,
    oriented and measured again and the whole path's IK and collisions computed again (the earlier
    code's work for this edit)."""
    from cadpath.studio.state import results

    folder = Path(tempfile.mkdtemp()) / "cell"
    state = StudioState.open(big_project(folder, segments, 1))
    studio = Studio(state, port=free_port())
    try:
        state.station.select("p0")
        mid = segments // 2
        row, col = divmod(mid + 1, 20)
        times = []
        for i in range(edits):
            if earlier:
                state.project._pieces.clear()
                results._DEVIATION.clear()
                state.results._memos.clear()
                for seg in state.doc.paths[0].segments:
                    seg.__pydantic_private__["_memo"] = {}
            t0 = time.perf_counter()
            with state.lock:  # a new place every time: no result of an earlier edit can be reused
                x = 0.30 + 0.01 * (col if row % 2 == 0 else 19 - col)
                state.station.move_key_point("p0", mid, 1, [x + 0.0001 * (i + 1), -0.19 + 0.001 * row, 0.1])
            times.append(time.perf_counter() - t0)
        return statistics.median(times), len(state.results.derived("p0").targets)
    finally:
        studio.server.stop()


FRAMES = """(node) => {
  const m = window.__viserMutable, info = window.__viserTestpoints && window.__viserTestpoints.rendererInfo;
  if (!m || !info) return false;
  const now = performance.now(), t = (window.__cadpathFrames = window.__cadpathFrames || {});
  if (node === null) return info.render.frame > 0 ? (t.drawn = t.mounted = t.panels = now, true) : false;
  if (t.panels === undefined && [...document.querySelectorAll('[role="tab"]')].some((e) => e.textContent === "Build"))
    t.panels = now;
  if (t.mounted === undefined && m.nodeRefFromName[node]) { t.mountedAt = info.render.frame; t.mounted = now; }
  if (t.drawn === undefined && t.mounted !== undefined && info.render.frame > t.mountedAt) t.drawn = now;
  return t.drawn !== undefined && t.panels !== undefined;
}"""
"""Polled in the page: the time the node is in the scene (mounted), the time of the first frame
rendered after that (drawn: the frame that shows it), and the time the panels' tabs are on the
page. An empty page has all three at its first frame."""


def first_frame(url: str, wait_node: str | None) -> tuple[float, float, float]:
    """Seconds from opening ``url`` to ``wait_node`` mounted, to the first frame that draws it, and
    to the studio's tabs shown."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        t0 = time.perf_counter()
        page.goto(url)
        opened = page.evaluate("performance.now()") / 1e3 - (time.perf_counter() - t0)  # page clock at t0
        page.wait_for_function(FRAMES, arg=wait_node, timeout=60000, polling=10)
        times = page.evaluate("window.__cadpathFrames")
        browser.close()
    return times["mounted"] / 1e3 - opened, times["drawn"] / 1e3 - opened, times["panels"] / 1e3 - opened


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=15)
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument("--browser-only", action="store_true", help="only the first frame")
    args = parser.parse_args()
    for n, goal in ((1_000, 0.100), (10_000, 0.300)) if not args.browser_only else ():
        ours, scratch, targets = edit_latency(n, args.edits)
        print(
            f"{n:>6} segments ({targets} targets, 20 paths): step edit of one path -> handles updated "
            f"{ours * 1e3:.1f} ms (goal {goal * 1e3:.0f} ms, {'met' if ours < goal else 'NOT met'}); "
            f"derived from scratch {scratch * 1e3:.1f} ms; ratio {scratch / ours:.1f}x"
        )
    for n in (1_000, 10_000) if not args.browser_only else ():  # the edited path holds every segment
        ours, scratch, targets = edit_latency(n, max(3, args.edits // 3), paths=1)
        print(
            f"{n:>6} segments ({targets} targets) in one path: step edit -> handles updated {ours * 1e3:.1f} ms; "
            f"derived from scratch {scratch * 1e3:.1f} ms; ratio {scratch / ours:.1f}x"
        )
    for n, goal in ((1_000, 0.100), (10_000, 0.300)) if not args.browser_only else ():  # one segment changes
        ours, targets = move_latency(n, args.edits, earlier=False)
        before, _ = move_latency(n, max(3, args.edits // 3), earlier=True)
        print(
            f"{n:>6} segments ({targets} targets) in one path: a key point of one segment moved -> handles updated "
            f"{ours * 1e3:.1f} ms (goal {goal * 1e3:.0f} ms, {'met' if ours < goal else 'NOT met'}); "
            f"every segment derived again (the earlier code) {before * 1e3:.1f} ms; ratio {before / ours:.1f}x"
        )
    if args.no_browser:
        return
    import viser

    folder = Path(tempfile.mkdtemp()) / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    studio = Studio(StudioState.open(folder / "project.json"), port=free_port())
    earlier = Studio(StudioState.open(folder / "project.json"), port=free_port())
    if earlier.replay is not None:
        earlier.replay.remove()  # the replay as viser sends it: the earlier code
    empty = viser.ViserServer(host="127.0.0.1", port=free_port())
    try:
        runs = [
            (
                first_frame(f"http://127.0.0.1:{studio.server.get_port()}", "/cell/workpiece"),
                first_frame(f"http://127.0.0.1:{earlier.server.get_port()}", "/cell/workpiece"),
                first_frame(f"http://127.0.0.1:{empty.get_port()}", None)[1],
            )
            for _ in range(6)
        ]  # fmt: skip  (interleaved: the machine's load falls on all three)
    finally:
        studio.server.stop()
        earlier.server.stop()
        empty.stop()
    blank = min(r[2] for r in runs)
    print(f"empty viser server's first frame (headless Chromium, software WebGL): {blank:.2f} s (best of 6)")
    for label, which in (("the cell first (now)", 0), ("the replay as viser sends it (earlier)", 1)):
        mounted, drawn, panels = (min(r[which][i] for r in runs) for i in range(3))
        print(
            f"demo, {label}: work-piece in the scene {mounted:.2f} s ({mounted / blank:.2f}x); first frame that "
            f"draws it {drawn:.2f} s ({drawn / blank:.2f}x; goal <= 1.2x: {'met' if drawn <= 1.2 * blank else 'NOT met'}); "
            f"tabs shown {panels:.2f} s"
        )


if __name__ == "__main__":
    main()
