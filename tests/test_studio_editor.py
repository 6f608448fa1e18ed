"""The studio as a document editor, in headless Debian Chromium: bound fields, undo, the station
tree, per-tab picks, the view and the demo as a copy. Each test has its own studio and page
(tests/conftest.py) and waits on state (tests/browser.py). Screenshots go to ``test-artifacts/``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from cadpath.studio.panels.view import MIN_RADIUS, PANEL_PX, fit_camera
from cadpath.studio.state import StudioState
from cadpath.studio.studio import Studio

from cadpath.demo import demo_project

from .browser import choose, free_port, look, open_page, project_to_pixel, screenshot, wait_for

ROOT = Path(__file__).resolve().parents[1]


def _yaw(studio):
    base = np.asarray(studio.state.doc.robot.base)
    return float(np.degrees(np.arctan2(base[1, 0], base[0, 0])))


def test_the_camera_opens_on_the_selected_path_and_fits_on_demand(page, studio):
    lo, hi = studio.view_panel.bounds()
    d = studio.state.results.derived("seam").targets.positions
    np.testing.assert_allclose(lo, d.min(axis=0))
    np.testing.assert_allclose(hi, d.max(axis=0))
    img = screenshot(page, "20_opens_on_the_path.png")
    wood = np.all(np.abs(img.astype(int) - [196, 150, 96]) < 60, axis=2).mean()
    assert wood > 0.02, f"the work-piece's lit top fills {wood * 100:.1f} % of the view"  # 0.25 % before
    a = project_to_pixel(page, studio, "/test/lo", d.min(axis=0))
    b = project_to_pixel(page, studio, "/test/hi", d.max(axis=0))
    assert np.hypot(a[0] - b[0], a[1] - b[1]) > 250, "the path spans under 250 of the 1400 pixels"  # 40 before
    # the Selection row's Top (the Cell row comes first)
    page.get_by_role("button", name="Top", exact=True).nth(1).click()
    wait_for(lambda: "view: the selection from the top" in studio.status_text, what="the fit")
    client = next(iter(studio.server.get_clients().values()))
    width, height = client.camera.image_width, client.camera.image_height
    position, look_at = fit_camera(
        d.min(axis=0),
        d.max(axis=0),
        (0, 0, 1),
        float(client.camera.fov),
        aspect=width / height,
        covered=PANEL_PX / width,
        up=(0, 1, 0),
        min_radius=MIN_RADIUS,
    )
    try:
        wait_for(lambda: np.allclose(client.camera.look_at, look_at, atol=1e-3), what="the camera")
    except AssertionError:
        raise AssertionError(
            f"camera looks at {client.camera.look_at} from {client.camera.position}, not at {look_at} from {position}"
        ) from None
    assert np.allclose(client.camera.position, position, atol=1e-3)

    # the browser's own camera (three.js), not only the server's record of it: compared with a
    # marker node placed where the camera should be (the browser's world axes are not viser's)
    studio.server.scene.add_frame("/test/camera", position=tuple(position), show_axes=False)
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/test/camera']")

    def camera_offset():
        return page.evaluate(
            """() => { const m = window.__viserMutable; const V = m.camera.position.constructor;
               const a = m.nodeRefFromName['/test/camera'].getWorldPosition(new V());
               return a.distanceTo(m.camera.getWorldPosition(new V())); }"""
        )

    wait_for(lambda: camera_offset() < 1e-3, what="the browser's camera at the fitted position")
    page.mouse.move(5, 450)
    screenshot(page, "21_top_view_fitted.png")
    # the path lies in the part of the view the panel leaves free, not under the panel
    panel_left = page.evaluate("() => document.querySelector('[role=tablist]').getBoundingClientRect().left")
    for k, p in enumerate((d.min(axis=0), d.max(axis=0), d.mean(axis=0))):
        x, y = project_to_pixel(page, studio, f"/test/sel{k}", p)
        assert 0 < x < panel_left and 0 < y < 900, (
            f"a corner of the path is at pixel {x:.0f}, the panel starts at {panel_left:.0f}"
        )

    # the Cell row: the whole cell from the top, every corner of its box clear of the panel
    page.get_by_role("button", name="Top", exact=True).nth(0).click()
    wait_for(lambda: "view: the cell from the top" in studio.status_text, what="the fit to the cell")
    lo, hi = studio.state.project.cell().bounds
    wait_for(lambda: not np.allclose(client.camera.look_at, look_at, atol=1e-3), what="the camera to move")
    look(page, studio, client.camera.position, client.camera.look_at)
    for k, corner in enumerate([(x, y, hi[2]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]):
        x, y = project_to_pixel(page, studio, f"/test/cell{k}", corner)
        assert 0 < x < panel_left and 0 < y < 900, f"cell corner {corner} at pixel ({x:.0f}, {y:.0f})"
    screenshot(page, "22_cell_from_the_top.png")


def test_a_typed_value_is_one_undo_step_and_undo_shows_in_the_field(page, studio):
    page.get_by_role("tab", name="Robot").click()
    yaw = page.get_by_label("Base yaw (deg)", exact=True)
    steps = len(studio.state.document.history)
    yaw.fill("")
    yaw.press_sequentially("-45", delay=80)  # three key presses
    yaw.press("Enter")
    wait_for(lambda: abs(_yaw(studio) + 45.0) < 1e-9, what="the yaw edit")
    wait_for(lambda: not any(f.busy() for f in studio.robot.fields), what="no edit still on its way")
    assert len(studio.state.document.history) == steps + 1 and studio.state.document.undo_label() == "robot base yaw"
    page.get_by_role("tab", name="Build").click()
    page.get_by_role("button", name="Undo: robot base yaw").click()
    wait_for(lambda: abs(_yaw(studio)) < 1e-9, what="the undo")
    wait_for(lambda: "Undo: robot base yaw" in studio.status_text, what="the undo in the status line")
    page.get_by_role("tab", name="Robot").click()
    wait_for(lambda: yaw.input_value() == "0", what="the field to show the undone value")
    tcp = page.get_by_label("TCP length (mm)", exact=True)
    tcp.fill("120")
    tcp.press("Tab")  # leaving the field commits too
    wait_for(lambda: abs(np.asarray(studio.state.doc.robot.tcp)[2, 3] - 0.12) < 1e-12, what="the TCP edit")
    assert abs(_yaw(studio)) < 1e-9  # the undone yaw did not come back with the next edit
    screenshot(page, "22_fields_follow_undo.png")


def test_keys_that_arrive_slowly_are_still_one_undo_step(page, studio):
    """A slow connection: each key arrives after the field's pause, so intermediate values commit,
    but one field's commits in a row are one undo step back to the value before the first key."""
    from cadpath.studio.panels.binding import SETTLE

    page.get_by_role("tab", name="Robot").click()
    yaw = page.get_by_label("Base yaw (deg)", exact=True)
    steps = len(studio.state.document.history)
    yaw.fill("")
    yaw.press_sequentially("-45", delay=int(1500 * SETTLE))  # every key after the pause
    yaw.press("Enter")
    wait_for(lambda: abs(_yaw(studio) + 45.0) < 1e-9, what="the yaw edit")
    wait_for(lambda: not any(f.busy() for f in studio.robot.fields), what="no edit still on its way")
    assert len(studio.state.document.history) == steps + 1 and studio.state.document.undo_label() == "robot base yaw"
    with studio.state.lock:
        studio.state.document.undo()
    assert abs(_yaw(studio)) < 1e-9  # back to before the first key, not to -4


def test_an_invalid_value_is_refused_and_the_field_restored(page, studio):
    page.get_by_role("tab", name="Build").click()
    step = page.get_by_label("Step k (mm)", exact=True)
    before, steps = studio.state.document.project_json(), len(studio.state.document.history)
    step.fill("0")
    step.press("Enter")
    wait_for(lambda: "Refused: step k must be more than 0" in studio.status_text, what="the refusal")
    wait_for(lambda: step.input_value() == "5", what="the field to be restored")
    assert studio.state.document.project_json() == before and len(studio.state.document.history) == steps
    assert "step k must be more than 0 and at most 10000 mm, got 0 mm" in page.inner_text("body")


def test_a_60_m_upload_warns_then_the_part_is_fixed_moved_and_deleted(page, studio, tmp_path):
    box = trimesh.creation.box(extents=[60.0, 10.0, 10.0])  # 60 mm meant; taken as metres, 60 m
    box.apply_translation([0.0, 0.0, 5.0])
    path = tmp_path / "rail.stl"
    box.export(path)
    page.get_by_role("tab", name="File").click()
    choose(page, "Mesh units", "m")
    page.locator("input[type=file]").nth(1).set_input_files(str(path))
    wait_for(lambda: "rail" in {c.name for c in studio.state.doc.cell}, what="the upload")
    wait_for(lambda: "this part is 60.0 m across in m; did you mean mm?" in page.inner_text("body"), what="the warning")
    page.mouse.move(5, 450)
    screenshot(page, "23_upload_size_warning.png")
    page.get_by_role("tab", name="Station").click()
    choose(page, "Item", "part: rail")
    wait_for(lambda: studio.station.item == ("part", "rail"), what="the part to be chosen")
    choose(page, "Units of the file", "mm")
    wait_for(lambda: studio.state.doc.cell[-1].units == "mm", what="the units")
    assert np.max(studio.state.project.cell().parts["rail"].world_mesh.extents) == pytest.approx(0.06, rel=1e-9)
    x = page.get_by_label("Position (mm)", exact=True)
    x.fill("650")
    x.press("Enter")
    wait_for(lambda: abs(studio.state.project.part_pose("rail")[0, 3] - 0.65) < 1e-12, what="the move")
    bounds = studio.state.project.cell().parts["rail"].world_mesh.bounds
    np.testing.assert_allclose(bounds[:, 0], [0.65 - 0.03, 0.65 + 0.03], atol=1e-9)  # 60 mm long at x 650 mm
    page.mouse.move(5, 450)
    screenshot(page, "24_part_moved_in_the_station.png")
    page.get_by_role("button", name="Delete…").click()
    page.get_by_role("button", name="Delete part rail").click()
    wait_for(lambda: "rail" not in {c.name for c in studio.state.doc.cell}, what="the deletion")
    wait_for(lambda: "deleted" in studio.status_text, what="the deletion in the status line")
    assert studio.state.document.undo_label() == "delete part rail"


def test_a_path_gets_a_work_frame_in_the_station(page, studio):
    page.get_by_role("tab", name="Station").click()
    choose(page, "Item", "path: seam")
    wait_for(lambda: studio.station.item == ("path", "seam"), what="the path to be chosen")
    assert studio.state.document.path("seam").frame == "wobj1"  # the demo's
    choose(page, "Work frame", "(world)")
    wait_for(lambda: studio.state.document.path("seam").frame is None, what="the world frame")
    assert studio.state.document.undo_label() == "frame of seam"
    choose(page, "Work frame", "wobj1")
    wait_for(lambda: studio.state.document.path("seam").frame == "wobj1", what="the frame")
    wait_for(lambda: "path 'seam' is in frame wobj1" in studio.status_text, what="the status")
    page.mouse.move(5, 450)
    screenshot(page, "26_station_path_frame.png")


def test_picks_belong_to_the_tab_that_makes_them(page, browser, studio):
    second = open_page(browser, studio)
    with studio.state.lock:
        studio.state.station.new_path("two_tabs")
        for owner in map(str, studio.server.get_clients()):  # each tab builds on it, linear
            with studio.state.document.as_tab(owner):
                studio.state.station.select("two_tabs")
                studio.state.picking.set_mode("linear")
    points = []
    for i, (pg, xy) in enumerate(((page, (0.33, 0.05)), (second, (0.36, 0.07)), (page, (0.40, 0.05)))):
        z = studio.state.project.cell().pick([xy[0], xy[1], 0.5], [0, 0, -1]).point[2]
        points.append((xy[0], xy[1], z))
        pg.mouse.click(*project_to_pixel(pg, studio, f"/test/pick{i}", (xy[0], xy[1], z)))
        if i < 2:  # the first tab's pick, then the second's, are held; the third makes the segment
            wait_for(lambda i=i: sum(len(p) for p in studio.state.picking.picks.values()) == i + 1, what=f"pick {i}")
    seg = wait_for(lambda: studio.state.document.path("two_tabs").segments, what="the first tab's segment")
    np.testing.assert_allclose(np.asarray(seg[0].points)[:, :2], [points[0][:2], points[2][:2]], atol=2e-3)
    assert sum(len(p) for p in studio.state.picking.picks.values()) == 1  # the second tab's pick waits for its partner
    page.mouse.move(5, 450)
    screenshot(page, "25_picks_per_tab.png")
    second.context.close()


def test_the_demo_opens_as_a_copy_and_saves_into_the_working_folder(browser, tmp_path):
    before = demo_project().read_bytes()
    work = tmp_path / "work"
    work.mkdir()
    s = Studio(StudioState.open_copy(demo_project(), work), host="127.0.0.1", port=free_port())
    try:
        pg = open_page(browser, s)
        pg.get_by_role("tab", name="File").click()
        pg.get_by_role("button", name="Save", exact=True).click()
        wait_for(lambda: "no file of its own yet" in s.status_text, what="the refusal to overwrite the demo")
        # viser's text inputs have no id for their label: the input beside the label
        field = pg.locator("xpath=//label[normalize-space()='Save as (file name)']/ancestor::div[.//input][1]//input")
        field.fill("my_cell.json")
        wait_for(lambda: s.files.save_as_text.value == "my_cell.json", what="the file name at the server")
        pg.get_by_role("button", name="Save as", exact=True).click()
        wait_for(lambda: (work / "my_cell.json").is_file(), what="the saved copy")
        assert demo_project().read_bytes() == before
        assert (work / "meshes" / "workpiece.stl").is_file()
        assert StudioState.open(work / "my_cell.json").doc == s.state.doc
        pg.context.close()
    finally:
        s.server.stop()


def test_another_tab_is_answered_while_a_large_mesh_is_read(page, studio, tmp_path):
    """A 16 MB mesh is uploaded in the browser; meanwhile another client (viser's own protocol,
    so that its figures are the server's, not a software-rendering browser's) makes edits, each
    answered while the file is read off the document's lock in an isolated worker."""
    import time

    from .test_concurrency import Client

    sphere = trimesh.creation.icosphere(subdivisions=7, radius=50.0)  # 327,680 triangles, in mm
    sphere.apply_translation([700.0, 350.0, 60.0])
    big = tmp_path / "big_sphere.stl"
    sphere.export(big)
    other = Client(studio.server.get_port())
    wait_for(lambda: len(studio.server.get_clients()) >= 2, what="the other client")
    page.get_by_role("tab", name="File").click()
    choose(page, "Mesh units", "mm")
    page.locator("input[type=file]").nth(1).set_input_files(str(big))
    wait_for(lambda: "reading big_sphere.stl" in studio.status_text, what="the upload to arrive and be read")
    latencies = []
    before = len(studio.state.doc.paths)
    while "big_sphere" not in {c.name for c in studio.state.doc.cell} and len(latencies) < 500:
        paths = len(studio.state.doc.paths)
        start = time.monotonic()
        other.update(studio.station.new_path, True)  # an edit from the other tab: a new path
        wait_for(lambda paths=paths: len(studio.state.doc.paths) > paths, what="the other tab's edit")
        latencies.append(time.monotonic() - start)
        time.sleep(0.1)  # the other user's pace (10 edits a second at most), not a wait
    wait_for(
        lambda: "big_sphere" in {c.name for c in studio.state.doc.cell},
        what=f"the part (the status says {studio.status_text!r})",
    )
    assert len(studio.state.doc.paths) == before + len(latencies)  # every edit made meanwhile is kept
    other.close()
    assert len(latencies) >= 3, "the mesh was read before the other tab could ask much"
    print(
        f"\n  other tab while a 16 MB mesh is read: {len(latencies)} edits answered, "
        f"median {np.median(latencies) * 1e3:.0f} ms, largest {max(latencies) * 1e3:.0f} ms"
    )
    assert np.median(latencies) < 0.5  # the goal; a blocked studio answers after the whole read


def test_a_key_point_dragged_by_its_gizmo_moves_along_the_axis_and_undoes(page, studio):
    """A click on a white key point shows its gizmo; dragging the gizmo's z arrow moves that key
    point along world z alone, the status says so, and undo puts it back exactly."""
    name = studio.state.document.selected_path
    point = np.asarray(studio.state.doc.paths[0].segments[0].points[-1], dtype=np.float64)
    look(page, studio, point + [0.05, -0.15, 0.15], point)
    page.mouse.click(*project_to_pixel(page, studio, "/test/key", point))
    key = wait_for(lambda: studio.view.selected_key, what="a key point selected")
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/gizmo']")
    picked = np.asarray(studio.state.doc.paths[0].segments[key[1]].points[key[2]], dtype=np.float64)
    assert key[0] == name and np.linalg.norm(picked - point) < 0.01  # the one clicked, or one beside it
    before = studio.state.document.project_json()
    a = project_to_pixel(page, studio, "/test/arrow_a", picked + [0.0, 0.0, 0.03])
    b = project_to_pixel(page, studio, "/test/arrow_b", picked + [0.0, 0.0, 0.05])
    page.mouse.move(*a)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(a[0] + (b[0] - a[0]) * k / 10, a[1] + (b[1] - a[1]) * k / 10)
    page.mouse.up()
    wait_for(lambda: "moved key point" in studio.status_text, what="the move committed")
    moved = np.asarray(studio.state.doc.paths[0].segments[key[1]].points[key[2]], dtype=np.float64)
    step = moved - picked
    assert 0.005 < step[2] < 0.04 and abs(step[0]) < 1e-9 and abs(step[1]) < 1e-9, step
    page.wait_for_function("() => document.body.innerText.includes('moved key point')")
    screenshot(page, "key_point_dragged.png")
    studio.state.document.undo()
    assert studio.state.document.project_json() == before
