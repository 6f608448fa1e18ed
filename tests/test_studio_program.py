"""The station's program in the studio, in Chromium: the Program tab builds the program tree from
the demo's paths (add, reorder, reverse, home), plans it with the order chosen, shows the cycle
time part by part, plays the whole program back and downloads it as one URScript program."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np

from .browser import choose, free_port, open_page, screenshot, wait_for, wait_frames
from .program_parsers import parse_urscript

ROOT = Path(__file__).resolve().parents[1]


def test_the_program_tab_builds_plans_plays_and_downloads_the_whole_program(browser, tmp_path):
    from cadpath.studio.state import StudioState
    from cadpath.studio.studio import Studio

    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    studio = Studio(StudioState.open(folder / "project.json"), host="127.0.0.1", port=free_port())
    page = open_page(browser, studio)
    state = studio.state
    try:
        page.get_by_role("tab", name="Program").click()
        page.get_by_text("the program runs every path in the Station list's order").wait_for()
        choose(page, "Path to add", "seam")
        page.get_by_role("button", name="Add to the program").click()
        wait_for(lambda: [i.path for i in state.program.items()] == ["seam"], what="seam in the program")
        choose(page, "Path to add", "plate_edge")
        page.get_by_role("button", name="Add to the program").click()
        wait_for(lambda: [i.path for i in state.program.items()] == ["seam", "plate_edge"], what="both paths")
        choose(page, "Program item", "2. plate_edge")
        page.get_by_role("button", name="Up").click()
        wait_for(lambda: [i.path for i in state.program.items()] == ["plate_edge", "seam"], what="moved up")
        page.get_by_role("button", name="Reverse").click()
        wait_for(lambda: state.program.items()[0].reversed, what="reversed")
        page.get_by_text(re.compile(r"plate_edge\s+reversed")).first.wait_for()
        home = page.locator("xpath=//label[normalize-space()='Home (deg)']/ancestor::div[.//input][1]//input")
        home.fill("0,-90,90,-90,-90,0")
        home.press("Enter")
        wait_for(lambda: state.doc.program.home_deg == [0, -90, 90, -90, -90, 0], what="the home")
        choose(page, "Order", "auto")
        page.get_by_role("button", name="Plan the program").click()
        page.get_by_text(re.compile(r"Cycle time of the whole program: \d+\.\d\d s")).wait_for()
        plan = state.program.planned.plan
        assert len(plan.parts) == 2 and all(link.clear for link in plan.links)
        assert plan.chosen_link_time <= plan.given_link_time + 1e-9
        page.get_by_text(re.compile(r"link to \w+ \(joint\): \d+\.\d{3} s")).first.wait_for()
        page.get_by_role("tab", name="Timing").click()  # the Timing tab shows it part by part too
        page.get_by_text(re.compile(rf"The whole program: {plan.total:.2f} s")).wait_for()
        page.get_by_role("tab", name="Program").click()
        # the whole program, played back: the robot moves through it in real time
        page.get_by_role("button", name="Play / pause the whole program").click()
        panel = studio.program
        wait_for(lambda: panel.playback_log and panel.playback_log[-1][1] > 3.0, what="3 s of the program played")
        wait_frames(page, 3)
        screenshot(page, "61_the_whole_program_played_back.png")
        (a_wall, a_prog), (b_wall, b_prog) = panel.playback_log[0], panel.playback_log[-1]
        page.get_by_role("button", name="Play / pause the whole program").click()  # pause
        assert b_prog - a_prog > 0 and abs((b_prog - a_prog) - (b_wall - a_wall)) < 0.5 * (b_wall - a_wall) + 0.2
        with page.expect_download() as info:
            page.get_by_role("button", name="Download the program").click()
        target = tmp_path / info.value.suggested_filename
        info.value.save_as(target)
        prog = parse_urscript(target.read_text())
        joints = [m.q for m in prog.moves if m.kind == "joint" and m.q is not None]
        np.testing.assert_allclose(joints[0], np.radians([0, -90, 90, -90, -90, 0]), atol=1e-8)
        assert target.name == "job.script" and len([m for m in prog.moves if m.kind == "linear"]) > 100
        # the program is part of the document: undo takes the home back
        page.get_by_role("button", name=re.compile("Undo")).click()
        wait_for(lambda: state.doc.program.home_deg is None, what="undo of the home")
    finally:
        page.context.close()
        studio.server.stop()
