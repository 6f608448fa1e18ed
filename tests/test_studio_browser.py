"""End-to-end: the studio in headless Debian Chromium, driven by Playwright like a user.

Every test has a studio of its own on a fresh copy of the demo and a fresh page (tests/conftest.py),
and waits on state, never on time (tests/browser.py). Screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest

from .browser import (
    ARTIFACTS,
    choose,
    look,
    open_page,
    project_to_pixel,
    screenshot,
    tab_session,
    wait_for,
    wait_frames,
)
from .program_parsers import parse_urscript


def _targets_node(page, name):
    page.wait_for_function(f"() => !!window.__viserMutable.nodeRefFromName['/paths/{name}/targets']")


def test_scene_renders_with_pixels(page):
    img = screenshot(page, "01_demo_project.png")
    wood = np.all(np.abs(img.astype(int) - [196, 150, 96]) < 60, axis=2)
    assert wood.mean() > 0.005, "the wooden work-piece is not visible"
    assert (img.std(axis=2) > 10).mean() > 0.01  # more than a blank page


ORDER = """
const t = (window.__order = {});
function poll() {
  const m = window.__viserMutable, info = window.__viserTestpoints && window.__viserTestpoints.rendererInfo;
  if (!m || !info) return;
  const robot = !!m.nodeRefFromName["/robot"];
  const tabs = [...document.querySelectorAll('[role="tab"]')].some((e) => e.textContent === "Build");
  if (t.mountedAt === undefined && m.nodeRefFromName["/cell/workpiece"]) {
    Object.assign(t, { mountedAt: info.render.frame, robotAtMount: robot });
  }
  if (t.mountedAt !== undefined && t.drawn === undefined && info.render.frame > t.mountedAt) {
    const png = m.canvas.toDataURL("image/png"); // the frame as drawn (the canvas keeps its buffer)
    Object.assign(t, { drawn: info.render.frame, triangles: info.render.triangles, robotAtDrawn: robot, tabsAtDrawn: tabs, png });
  }
}
setInterval(poll, 1);
(function tick() { poll(); requestAnimationFrame(tick); })();
"""


def test_a_page_draws_the_cell_with_its_panels_before_the_robot_and_paths_arrive(browser, studio):
    workpiece = studio.state.project.cell().world_meshes()["workpiece"]
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        page = context.new_page()
        page.add_init_script(ORDER)
        page.goto(f"http://127.0.0.1:{studio.server.get_port()}")
        page.wait_for_function(
            "() => window.__order.drawn !== undefined && !!window.__viserMutable.nodeRefFromName['/robot'] && "
            "!!window.__viserMutable.nodeRefFromName['/paths/seam/targets']"
        )
        order = page.evaluate("window.__order")
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "02_first_frame_the_cell.png").write_bytes(base64.b64decode(order.pop("png").split(",")[1]))
        assert order["robotAtMount"] is False and order["robotAtDrawn"] is False, order
        assert order["triangles"] >= len(workpiece.faces), order  # that frame drew the cell
        wait_for(lambda: studio.replay.answered >= 1, what="the page's answers to both reads")
        page.get_by_role("tab", name="Station").click()  # the panels work as before
        page.get_by_role("button", name="Duplicate path").wait_for()
    finally:
        context.close()


def test_build_linear_segment_by_clicking(page, studio):
    page.get_by_role("tab", name="Station").click()
    page.get_by_role("button", name="New path").click()
    wait_for(lambda: "path1" in studio.state.station.path_names(), what="the new path")
    page.get_by_role("tab", name="Build").click()
    choose(page, "Mode", "Linear")
    wait_for(lambda: tab_session(studio).mode == "linear", what="linear mode")
    for i, xy in enumerate([(0.34, 0.05), (0.40, 0.05)]):
        z = studio.state.project.cell().pick([xy[0], xy[1], 0.5], [0, 0, -1]).point[2]
        x, y = project_to_pixel(page, studio, f"/test/p{i}", (xy[0], xy[1], z))
        page.mouse.click(x, y)
        wait_for(
            lambda i=i: (
                sum(map(len, studio.state.picking.picks.values())) == i + 1
                or studio.state.results.derived("path1") is not None
            ),
            what=f"pick {i}",
        )
    d = wait_for(lambda: studio.state.results.derived("path1"), what="the linear segment")
    segment = studio.state.document.path("path1").segments[0]
    assert segment.kind == "linear"
    np.testing.assert_allclose(np.array(segment.points)[:, :2], [(0.34, 0.05), (0.40, 0.05)], atol=0.003)
    assert 10 <= len(d.targets) <= 16  # about 60 mm at 5 mm
    _targets_node(page, "path1")
    screenshot(page, "02_linear_segment.png")


def test_check_reachability_and_scrub(page, studio):
    page.get_by_role("tab", name="Robot").click()
    page.get_by_role("button", name="Check reachability").click()
    name = studio.state.document.selected_path
    wait_for(lambda: f"reachability of {name!r}" in studio.status_text, what="the reachability check")
    assert studio.state.results.reach(name).ok.all()
    track = page.locator(".mantine-Slider-root").first.bounding_box()
    page.mouse.click(track["x"] + 0.6 * track["width"], track["y"] + track["height"] / 2)
    wait_for(lambda: studio.robot.scrub.value >= 3, what="the slider")
    i = int(studio.robot.scrub.value)
    robot, _ = studio.state.results.robot()
    np.testing.assert_allclose(
        robot.fk(studio.robot.q_path[i])[0], studio.state.results.derived(name).targets.poses[i], atol=1e-9
    )
    screenshot(page, "03_reachability_scrubbed.png")


def test_download_and_load_back(page, studio, tmp_path):
    page.get_by_role("tab", name="File").click()
    with page.expect_download() as info:
        page.get_by_role("button", name="Download project").click()
    target = tmp_path / "downloaded.json"
    info.value.save_as(target)
    downloaded = json.loads(target.read_text())
    assert downloaded == json.loads(studio.state.document.project_json())
    with studio.state.lock:
        studio.state.station.delete_path("plate_edge")
    assert "plate_edge" not in studio.state.station.path_names()
    page.locator("input[type=file]").first.set_input_files(str(target))
    wait_for(lambda: "plate_edge" in studio.state.station.path_names(), what="the uploaded project")
    assert json.loads(studio.state.document.project_json()) == downloaded


def test_second_tab_sees_edits_from_the_first(page, browser, studio):
    second = open_page(browser, studio, 1000, 700)
    _targets_node(second, studio.state.document.selected_path)
    page.get_by_role("tab", name="Build").click()
    field = page.get_by_label("Step k (mm)", exact=True)
    field.fill("2.5")
    field.press("Enter")
    name = studio.state.document.selected_path
    wait_for(lambda: abs(studio.state.document.path(name).segments[0].step - 0.0025) < 1e-12, what="the edit")
    second.get_by_role("tab", name="Build").click()
    second.wait_for_function("() => [...document.querySelectorAll('input')].some(i => i.value === '2.5')")
    assert studio.state.results.stats(name)["step_max"] <= 0.0026
    second.context.close()


def test_export_panel_downloads_a_program(page, studio, tmp_path):
    page.get_by_role("tab", name="Export").click()
    with page.expect_download() as info:
        page.get_by_role("button", name="Download program").click()
    target = tmp_path / info.value.suggested_filename
    info.value.save_as(target)
    text = target.read_text()
    name = studio.state.document.selected_path
    assert target.name == f"{name}.script"
    prog = parse_urscript(text)
    targets = studio.state.results.derived(name).targets
    kinds = [m.kind for m in prog.moves]
    assert prog.name == name and kinds[0] == "joint" and kinds.count("circular") == 2
    # the retract starts at the last target, backed off 20 mm along the tool axis (approach field)
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])  # the demo base_link is the world; the pendant's Base is turned
    last = flip @ targets.poses[-1]
    np.testing.assert_allclose(prog.moves[-1].pose[:3, 3], last[:3, 3] - 0.02 * last[:3, 2], atol=1e-8)


def test_simulation_panel_runs_and_replays(page, studio):
    page.get_by_role("tab", name="Simulate").click()
    page.get_by_role("button", name="Run").click()
    wait_for(
        lambda: studio.state.analysis.simulation is not None and "simulated" in studio.status_text,
        what="the simulation",
    )
    runs = studio.state.analysis.simulation.runs
    assert runs["fuzzy-pi"].metrics["peak_force_n"] < runs["none"].metrics["peak_force_n"]
    page.wait_for_function("() => document.querySelectorAll('.uplot').length >= 1")
    page.get_by_role("button", name="Play / pause").click()
    wait_for(lambda: studio.simulate.replay_slider.value > 50, what="the replay to advance")
    page.get_by_role("button", name="Play / pause").click()  # pause
    wait_for(lambda: not studio._playing.is_alive(), what="the replay to pause")
    k = studio.simulate.replay_slider.value
    wait_frames(page)
    assert studio.simulate.replay_slider.value == k  # paused: nothing advances it any more
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/sim/force']")
    screenshot(page, "04_simulation_replay.png")


def test_failing_target_shows_a_ghost_robot_with_the_reason(page, studio):
    with studio.state.lock:
        studio.state.station.select("seam")
        studio.state.station.set_robot(base=np.array([[1, 0, 0, -0.3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    page.get_by_role("tab", name="Robot").click()
    page.get_by_role("button", name="Check reachability").click()
    wait_for(lambda: "reachability of 'seam'" in studio.status_text, what="the reachability check")
    report = studio.state.results.reach("seam")
    last = int(report.failing[-1])
    page.get_by_role("tab", name="Targets").click()
    choose(page, "Failing targets", f"target {last}: {report.reason[last]}")
    wait_for(lambda: int(studio.robot.scrub.value) == last, what="the scrub to the failing target")
    page.wait_for_function(
        f"() => !!window.__viserMutable.nodeRefFromName['/ghost_{report.reason[last]}'] && "
        "!!window.__viserMutable.nodeRefFromName['/failure']"
    )
    expected = f"target {last}: {report.reason[last]}"
    label_js = (
        "() => JSON.stringify(window.__viserSceneTree.getState()['/failure/label'] ?? null, (k, v) => "
        "(v instanceof Object && !(v instanceof Array) && Object.keys(v).length > 50) ? undefined : v)"
    )
    # an earlier target's label may still be shown while the new one is on its way
    page.wait_for_function(f"() => ({label_js})().includes({expected!r})")
    assert expected in page.evaluate(label_js)
    screenshot(page, "05_failing_target_ghost.png")


def test_targets_coloured_by_chord_error(page, studio):
    with studio.state.lock:
        studio.state.station.select("seam")
    page.get_by_role("tab", name="Targets").click()
    choose(page, "Colour by", "chord error")
    wait_for(lambda: studio.view.color_mode == "chord error", what="the chord error colouring")
    d = studio.state.results.derived("seam")
    wait_for(lambda: "max chord error" in studio.targets.stats_md.content, what="the chord statistics")
    # the handler sets the view's mode before it redraws the panels: wait for the legend itself
    expected = f"{float(np.max(d.chord)) * 1e3:.4f} mm"
    wait_for(lambda: expected in studio.targets.legend.content, what="the chord error legend")
    xs, chord, dist = studio.targets.plot.data
    np.testing.assert_allclose(xs, d.targets.s * 1e3)
    np.testing.assert_allclose(chord, d.chord * 1e3)
    np.testing.assert_allclose(dist, np.abs(d.deviation) * 1e3)
    kinds = set(d.kinds)
    assert {"linear", "circular", "nagata3", "nagata_normals"} <= kinds  # the build modes (cadpath.path.kinds)
    stretch_segment = d.targets.segment[1:]  # the move into a target belongs to that target's segment
    for i, kind in enumerate(d.kinds):  # every kind has its chord error (0 only on lines)
        assert bool(d.targets.chord_error[stretch_segment == i].max() > 0) == (kind != "linear")
    look(page, studio, (0.62, -0.32, 0.33), (0.46, 0.0, 0.05))
    screenshot(page, "06_chord_error.png")


def test_optimise_panel_runs_shows_the_map_and_applies(page, studio):
    with studio.state.lock:
        studio.state.station.select("seam")
    page.get_by_role("tab", name="Optimise").click()
    box = page.get_by_label("Step (deg)", exact=True)
    box.fill("15")
    box.press("Enter")
    wait_for(lambda: float(studio.optimise.opt_step.value) == 15.0, what="the step field")
    page.get_by_role("button", name="Run optimisation").click()
    wait_for(
        lambda: studio.state.analysis.optimization is not None and "optimised" in studio.status_text, what="the search"
    )
    name, result = studio.state.analysis.optimization.path, studio.state.analysis.optimization.result
    assert name == "seam" and result.feasible and "with the optimised rotation" in studio.optimise.opt_md.content
    assert studio.optimise.opt_map.image.shape[0] == 3 * len(result.grid_deg)
    page.get_by_role("button", name="Apply to the path").click()
    wait_for(lambda: studio.state.document.path("seam").tool_rotation, what="the applied rotation")
    screenshot(page, "07_optimise_map.png")
    with studio.state.lock:
        studio.state.document.undo()
    assert studio.state.document.path("seam").tool_rotation is None


def test_an_edge_click_on_the_step_part_builds_an_exact_path(page, studio):
    brep, pose = studio.state.project.brep("plate"), studio.state.project.part_pose("plate")
    hole = next(e for e in brep.edges if e.kind == "circle" and e.closed and e.center[2] > 0.005)  # the top rim
    page.get_by_role("tab", name="Station").click()
    page.get_by_role("button", name="New path").click()
    wait_for(lambda: studio.state.document.selected_path not in (None, "seam", "plate_edge"), what="the new path")
    name = studio.state.document.selected_path
    page.get_by_role("tab", name="Build").click()
    choose(page, "Mode", "Edge (STEP part)")
    wait_for(lambda: tab_session(studio).mode == "edge", what="edge mode")
    look(page, studio, (0.21, 0.52, 0.30), (0.21, 0.225, 0.0))  # down at the plate, from beyond it
    # click on the top face 2 mm outside the hole's rim
    local = hole.center + np.array([hole.radius + 0.002, 0.0, 0.0])
    x, y = project_to_pixel(page, studio, "/test/edge_click", pose[:3, :3] @ local + pose[:3, 3])
    page.mouse.click(x, y)
    try:
        d = wait_for(lambda: studio.state.results.derived(name), what="the edge path")
    except AssertionError as err:
        raise AssertionError(f"{err}; the status says {studio.status_text!r}") from None
    segment = studio.state.document.path(name).segments[0]
    assert (segment.kind, segment.part, segment.edge) == ("edge", "plate", hole.index)
    world_centre = pose[:3, :3] @ hole.center + pose[:3, 3]
    radial = np.linalg.norm(d.targets.positions[:, :2] - world_centre[:2], axis=1)
    assert np.max(np.abs(radial - hole.radius)) <= 1e-9
    wait_for(lambda: f"edge {hole.index} (circle" in studio.status_text, what="the status")
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/picked_edges']")
    look(page, studio, (0.30, 0.36, 0.14), (0.25, 0.23, 0.0))  # closer, for the picture
    page.mouse.move(700, 880)  # off the plate: no hover outline in the picture
    screenshot(page, "08_edge_path.png")
    look(page, studio, (0.21, 0.52, 0.30), (0.21, 0.225, 0.0))
    # a click on the mesh part is refused with the reason, and the document is unchanged
    before = studio.state.document.project_json()
    wood = studio.state.project.cell().pick([0.40, 0.0, 0.5], [0, 0, -1]).point
    x, y = project_to_pixel(page, studio, "/test/wood_click", wood)
    page.mouse.click(x, y)
    wait_for(lambda: "is a mesh: edges are picked on STEP parts (plate)" in studio.status_text, what="the refusal")
    assert studio.state.document.project_json() == before
    choose(page, "Mode", "Off (view)")


def test_timing_panel_times_the_program_and_plays_it_in_real_time(page, studio):
    with studio.state.lock:
        studio.state.station.select("seam")
    page.get_by_role("tab", name="Timing").click()
    page.get_by_role("button", name="Time the program").click()
    wait_for(lambda: "timed 'seam'" in studio.status_text, what="the timing")
    name, cycle = studio.state.analysis.timing.path, studio.state.analysis.timing.cycle
    assert name == "seam" and f"cycle time **{cycle.total:.2f} s**" in studio.timing.time_md.content
    t, tcp, asked = studio.timing.time_plot.data
    np.testing.assert_allclose(t, cycle.path.t)
    assert np.max(tcp) <= asked[0] * (1 + 1e-6)
    assert abs(float(studio.timing.timeline.max) - round(cycle.path.duration, 2)) < 1e-9
    page.get_by_role("button", name="Play / pause program").click()
    wait_for(lambda: len(studio.timing.playback_log) >= 20, what="the playback to run 20 frames")
    page.get_by_role("button", name="Play / pause program").click()  # pause
    wait_for(lambda: not studio._playing.is_alive(), what="the pause")
    # program time against the server's own clock at every frame it showed: 1x is real time
    log = np.array(studio.timing.playback_log)
    rate = np.diff(log[:, 1]) / np.diff(log[:, 0])
    np.testing.assert_allclose(rate[log[1:, 1] < cycle.path.duration], 1.0, rtol=1e-9)
    at = float(studio.timing.timeline.value)
    assert at == pytest.approx(round(log[-1, 1], 2))
    wait_frames(page)
    assert float(studio.timing.timeline.value) == at  # paused: nothing advances it any more
    q, k = studio.state.analysis.timed_joints(at)
    assert cycle.path.t[k] <= at + 1e-9
    robot, _ = studio.state.results.robot()
    pos = studio.state.project.targets("seam").positions
    near = min(np.linalg.norm(robot.fk(q[None])[0][:3, 3] - pos[j]) for j in (k, min(k + 1, len(pos) - 1)))
    assert near <= 0.006  # the robot is between the targets it passes at that time
    screenshot(page, "09_timing.png")


def test_base_placement_heat_map_and_a_pin_clicked_on_the_map(page, studio):
    with studio.state.lock:
        studio.state.station.select("seam")
    before = np.asarray(studio.state.doc.robot.base).copy()
    page.get_by_role("tab", name="Optimise").click()
    choose(page, "Weigh", "the selected path")
    wait_for(lambda: studio.optimise.base_weigh.value == "the selected path", what="the choice")
    page.get_by_role("button", name="Run base placement").click()
    wait_for(lambda: studio.state.analysis.base_search is not None, what="the base placement")
    name, result = studio.state.analysis.base_search.paths, studio.state.analysis.base_search.result
    assert name == "seam" and result.report.fraction == 1.0
    assert len(result.heat) == 49 and np.all((result.heat[:, 2] >= 0) & (result.heat[:, 2] <= 1))
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/base_heat']")
    page.get_by_role("button", name="Move the robot there").click()
    wait_for(lambda: "robot moved to" in studio.status_text, what="the robot to move")
    np.testing.assert_allclose(studio.state.doc.robot.base, result.base, atol=1e-12)
    np.testing.assert_allclose(np.asarray(studio.robot.base_xyz.value) / 1e3, result.base[:3, 3], atol=1e-6)
    look(page, studio, (0.2, -1.0, 1.1), (0.1, 0.0, 0.0))  # from above
    page.mouse.move(700, 880)
    screenshot(page, "10_base_placement.png")

    hist = [np.asarray(doc.robot.base)[:2, 3].tolist() for _, doc in studio.state.document.history[-4:]]
    with studio.state.lock:
        studio.state.document.undo()
    assert np.allclose(studio.state.doc.robot.base, before, atol=1e-12), (hist, result.base[:2, 3], result.yaw_deg)
    # the optimisation map stands in the scene: a click on it pins the tool angle there
    box = page.get_by_label("Step (deg)", exact=True)
    box.fill("15")
    box.press("Enter")
    wait_for(lambda: float(studio.optimise.opt_step.value) == 15.0, what="the step field")
    page.get_by_role("button", name="Run optimisation").click()
    wait_for(lambda: "optimised 'seam'" in studio.status_text, what="the optimisation")
    first = studio.state.analysis.optimization.result
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/opt_map']")
    grid = np.asarray(first.grid_deg)
    target, j = 40, int(np.argmin(np.abs(grid - 90.0)))
    (cx, cy, cz), (w, h) = studio.optimise.MAP_CENTRE, studio.optimise.MAP_SIZE
    n = len(first.angles_deg)
    point = (cx - w / 2 + (target + 0.5) / n * w, cy, cz - h / 2 + (j + 0.5) / len(grid) * h)
    look(page, studio, (cx, cy - 0.5, cz), (cx, cy, cz))  # in front of the map, past the robot
    x, y = project_to_pixel(page, studio, "/test/map_click", point)
    page.mouse.click(x, y)
    wait_for(lambda: "pinned the tool at" in studio.status_text, what="the pin")
    pins = studio.state.analysis.pins["seam"]
    ((pinned_target, pinned_angle),) = pins.items()
    assert abs(pinned_target - target) <= 1 and pinned_angle == grid[j]
    again = studio.state.analysis.optimization.result
    assert again.angles_deg[pinned_target] == pytest.approx(pinned_angle)
    studio.state.analysis.pins.clear()
