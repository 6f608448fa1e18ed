"""The studio on an ABB arm, in Chromium: the Model list grouped by vendor, the arm drawn from its
generated model, the Export tab offering the arm's program and tables only, and a downloaded RAPID
module that runs with configuration monitoring on; then the same cell switched to a KUKA arm."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from .browser import choose, free_port, look, open_page, screenshot, wait_for, wait_frames
from .program_parsers import parse_krl, parse_rapid

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def abb_studio(tmp_path):
    from cadpath.studio.state import StudioState
    from cadpath.studio.studio import Studio

    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    s = Studio(StudioState.open(folder / "project_abb.json"), host="127.0.0.1", port=free_port())
    yield s
    s.server.stop()


def _options(page, label):
    page.get_by_label(label, exact=True).click()
    names = [o.inner_text() for o in page.get_by_role("option").all()]
    page.keyboard.press("Escape")
    return names


def test_an_abb_arm_in_the_studio_writes_a_rapid_module_with_configuration_monitoring_on(browser, abb_studio, tmp_path):
    page = open_page(browser, abb_studio)
    try:
        page.get_by_text("all reachable, collision-free").wait_for()
        page.get_by_role("tab", name="Robot").click()
        page.get_by_text("ABB IRB 2400/10: OPW arm, reach 1550 mm, payload 10 kg; link shapes simplified").wait_for()
        models = _options(page, "Model")
        assert models[:3] == [
            "Universal Robots: UR3 (ur3)",
            "Universal Robots: UR5 (ur5)",
            "Universal Robots: UR10 (ur10)",
        ]
        assert "ABB: IRB 2400/10 (irb2400)" in models and "Fanuc: R-2000iC/165F (r2000ic165f)" in models
        vendors = [m.split(":")[0] for m in models]
        assert vendors == sorted(vendors, key=["Universal Robots", "ABB", "KUKA", "Fanuc"].index)  # grouped
        look(page, abb_studio, (1.2, -2.6, 1.9), (-0.35, -0.3, 0.55))  # the whole arm and the cell
        wait_frames(page, 3)
        screenshot(page, "52_abb_arm_robot_tab.png")
        page.get_by_role("tab", name="Export").click()
        assert _options(page, "Format") == ["csv", "json", "rapid"]
        page.get_by_text("checked on the ABB IRB 2400/10").wait_for()
        with page.expect_download() as info:
            page.get_by_role("button", name="Download program").click()
        target = tmp_path / info.value.suggested_filename
        info.value.save_as(target)
        prog = parse_rapid(target.read_text())
        assert target.name == "seam.mod" and prog.monitoring == "On"
        assert all(len(m.config) == 4 for m in prog.moves if m.kind == "linear")
        screenshot(page, "53_abb_export_tab.png")
        # the same cell on a KUKA arm: the Export tab follows it
        page.get_by_role("tab", name="Robot").click()
        choose(page, "Model", "KUKA: KR 6 R900 sixx (kr6r900)")
        wait_for(lambda: abb_studio.state.doc.robot.model == "kr6r900", what="the KUKA arm")
        # at the IRB 2400's place the smaller arm reaches nothing: the summary says so; the arm is
        # then moved where the demo's KUKA variant has it (as the base placement would)
        page.get_by_text("seam: 0/80 reachable").wait_for()
        import json

        kuka_base = json.loads((ROOT / "assets" / "demo" / "project_kuka.json").read_text())["robot"]["base"]
        with abb_studio.state.lock:
            abb_studio.state.station.set_robot(base=kuka_base, label="robot base (placement)")
        page.get_by_text("all reachable, collision-free").wait_for()
        page.get_by_role("tab", name="Export").click()
        wait_for(lambda: _options(page, "Format") == ["csv", "json", "krl"], what="the KUKA formats")
        with page.expect_download() as info:
            page.get_by_role("button", name="Download program").click()
        src = tmp_path / info.value.suggested_filename
        info.value.save_as(src)
        assert src.name == "seam.src" and "checked on the KUKA KR 6 R900 sixx" in src.read_text()
        files = dict(abb_studio.state.analysis.last_export.files)
        prog = parse_krl(files["seam.src"], files["seam.dat"])
        assert prog.moves[0].kind == "joint" and len(prog.moves[0].config) == 2  # PTP with Status and Turn
        wait_frames(page, 3)
        screenshot(page, "54_kuka_arm_export.png")
    finally:
        page.context.close()


def test_a_urscript_program_imported_shows_its_executed_motion_and_goes_out_as_rapid(browser, tmp_path):
    """File tab: a URScript program (the demo's seam, written by cadpath) is imported as a path;
    the Export tab checks its executed motion against the CAD (plot, orange motion in the scene);
    the same cell on the demo's ABB arm writes the imported path as RAPID."""
    import json

    from cadpath.studio.state import StudioState
    from cadpath.studio.studio import Studio

    from cadpath.export import ExportOptions, export_path
    from cadpath.project import Project

    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    script = tmp_path / "seam.script"
    script.write_text(
        export_path(Project.open(folder / "project.json"), ExportOptions("urscript", arcs="linear")).files[0][1]
    )
    studio = Studio(StudioState.open(folder / "project.json"), host="127.0.0.1", port=free_port())
    page = open_page(browser, studio)
    try:
        page.get_by_role("tab", name="File").click()
        page.locator("input[type=file]").nth(2).set_input_files(str(script))  # project, mesh, program
        wait_for(lambda: "seam_2" in [p.name for p in studio.state.doc.paths], what="the imported path")
        wait_for(lambda: "imported seam.script as path 'seam_2'" in studio.status_text, what="the import's status")
        assert studio.state.document.selected_path == "seam_2"
        assert len(studio.state.project.targets("seam_2")) == 81  # the seam's 80 targets and the retract point
        page.get_by_role("tab", name="Export").click()
        page.get_by_role("button", name="Check the executed motion").click()
        page.get_by_text(
            re.compile(r"Executed motion of seam_2 as urscript .* largest distance from the CAD")
        ).wait_for()
        run = studio.state.analysis.executed
        assert run is not None and run.result.largest < 0.001
        assert float(np.max(run.per_target)) == pytest.approx(run.result.largest)  # every point counted
        # and its cycle time as the controller runs it, blends and exact stops included
        page.get_by_text(re.compile(r"Cycle time as the controller runs it: \d+\.\d{3} s")).wait_for()
        assert run.time is not None and run.time.stops >= 2 and run.time.total > 7.0, run.time_problem
        wait_frames(page, 3)
        screenshot(page, "55_imported_program_executed_motion.png")
        # the Targets tab colours the path by it
        page.get_by_role("tab", name="Targets").click()
        choose(page, "Colour by", "executed motion")
        page.get_by_text(re.compile(rf"executed motion: .* 0 to {run.result.largest * 1e3:.4f} mm")).wait_for()
        wait_frames(page, 3)
        screenshot(page, "57_coloured_by_the_executed_motion.png")
        page.get_by_role("tab", name="Export").click()
        abb = json.loads((ROOT / "assets" / "demo" / "project_abb.json").read_text())["robot"]
        with studio.state.lock:
            studio.state.station.set_robot(model=abb["model"], base=abb["base"], label="the ABB arm")
        wait_for(lambda: _options(page, "Format") == ["csv", "json", "rapid"], what="the ABB formats")
        with page.expect_download() as info:
            page.get_by_role("button", name="Download program").click()
        target = tmp_path / info.value.suggested_filename
        info.value.save_as(target)
        prog = parse_rapid(target.read_text())
        assert target.name == "seam_2.mod" and prog.monitoring == "On"
        screenshot(page, "56_imported_program_as_rapid.png")
    finally:
        page.context.close()
        studio.server.stop()
