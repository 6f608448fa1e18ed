import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from cadpath.studio.state import Pick, StudioError, StudioState, colors_for
from cadpath.studio.state.studio_state import MAX_UPLOAD

from cadpath.errors import CadpathError
from cadpath.project import read_project

from .helpers import long_seam

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "assets" / "demo"
DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture
def state(tmp_path):
    shutil.copytree(DEMO, tmp_path / "demo")
    return StudioState.open(tmp_path / "demo" / "project.json")


def above(x, y):
    """A click ray straight down onto the work-piece at world (x, y)."""
    return np.array([x, y, 0.5]), DOWN


def test_frame_mode_three_picks(state):
    state.picking.set_mode("frame")
    assert state.picking.picks_needed() == 3
    state.picking.pick_ray(*above(0.32, -0.1))
    state.picking.pick_ray(*above(0.52, -0.1))
    assert state.picking.picks_needed() == 1
    message = state.picking.pick_ray(*above(0.32, 0.05))
    assert message == "frame wobj2 added"
    frame = state.project.frame_pose("wobj2")
    np.testing.assert_allclose(frame[:3, 0], [1, 0, 0], atol=0.02)
    assert frame[2, 2] > 0.99


def test_frame_mode_refuses_collinear_points(state):
    before = state.document.project_json()
    state.picking.set_mode("frame")
    up = np.array([0.0, 0.0, 1.0])
    state.picking.pick(Pick(np.array([0.32, 0.0, 0.05]), up, "workpiece"))
    state.picking.pick(Pick(np.array([0.42, 0.0, 0.05]), up, "workpiece"))
    with pytest.raises(StudioError, match=r"point 3 is 0\.00 deg from the line through the first two points: no frame"):
        state.picking.pick(Pick(np.array([0.52, 0.0, 0.05]), up, "workpiece"))
    # the refused pick is dropped at once; the two good ones stay for another third point
    assert (
        state.document.project_json() == before
        and len(state.picking.pending) == 2
        and state.picking.picks_needed() == 1
    )


def test_build_every_kind_in_a_new_path(state):
    name = state.station.new_path()
    state.station.set_segment_options(step=0.004, projection="none")  # the curves themselves, not projected
    state.picking.set_mode("linear")
    state.picking.pick_ray(*above(0.33, 0.04))
    assert "Linear segment added" in state.picking.pick_ray(*above(0.36, 0.04))
    state.picking.set_mode("circular")
    assert state.picking.picks_needed() == 2  # continues from the path's end
    state.picking.pick_ray(*above(0.39, 0.055))
    state.picking.pick_ray(*above(0.36, 0.07))
    state.picking.set_mode("nagata3")
    state.picking.pick_ray(*above(0.40, 0.075))
    state.picking.pick_ray(*above(0.45, 0.07))
    state.picking.set_mode("nagata_normals")
    assert state.picking.picks_needed() == 1
    state.picking.pick_ray(*above(0.50, 0.06))
    path = state.document.path(name)
    assert [s.kind for s in path.segments] == ["linear", "arc", "nagata", "nagata"]
    assert path.segments[3].normals is not None
    for a, b in zip(path.segments[:-1], path.segments[1:], strict=True):
        assert a.points[-1] == b.points[0]
    d = state.results.derived(name)
    assert d is not None and len(d.targets) > 20
    state.station.set_segment_options(
        spacing="uniform"
    )  # the paper's Nagata steps vary about k; uniform keeps them below
    assert state.results.stats(name)["step_max"] <= 0.004 * (1 + 1e-9)
    assert read_project(state.document.recovery_path) == state.doc  # autosaved


def test_undo_redo(state):
    original = state.document.project_json()
    state.station.set_segment_options(step=0.002)
    changed = state.document.project_json()
    assert changed != original
    state.document.undo()
    assert state.document.project_json() == original
    state.document.redo()
    assert state.document.project_json() == changed
    state.document.undo()
    with pytest.raises(StudioError, match="nothing to undo"):
        state.document.undo()


def test_click_on_nothing_and_bad_segment(state):
    state.picking.set_mode("linear")
    with pytest.raises(StudioError, match="hit no part"):
        state.picking.pick_ray([5.0, 5.0, 5.0], [0.0, 0.0, 1.0])
    state.station.new_path("bad")
    state.picking.set_mode("circular")
    before = state.document.project_json()
    state.picking.pick_ray(*above(0.33, 0.0))
    state.picking.pick_ray(*above(0.34, 0.0))
    with pytest.raises(StudioError, match=r"point 3 is 0\.000 mm from point 1; picks must be at least 0\.1 mm apart"):
        state.picking.pick_ray(*above(0.33, 0.0))  # back on the first point: refused when clicked
    assert state.document.project_json() == before and len(state.picking.pending) == 2


def test_step_is_validated_and_applies_live(state):
    n0 = state.results.stats("seam")["targets"]
    state.station.set_segment_options(step=0.0025)
    assert state.results.stats("seam")["targets"] > 1.8 * n0
    with pytest.raises(StudioError, match="step k must be more than 0 and at most 10000 mm, got -1000 mm"):
        state.station.set_segment_options(step=-1.0)


def test_move_key_point_moves_the_junction(state):
    seg = state.document.path("seam").segments
    old = np.array(seg[0].points[1])
    state.station.move_key_point("seam", 0, 1, old + [0.0, 0.0, 0.002])
    seg = state.document.path("seam").segments
    assert seg[0].points[1] == seg[1].points[0]
    assert seg[1].points[0][2] == pytest.approx(old[2] + 0.002)


def test_rename_delete_and_conflicts(state):
    state.station.new_path("second")
    with pytest.raises(StudioError, match="exists already"):
        state.station.rename_path("second", "seam")
    state.station.rename_path("second", "third")
    assert state.station.path_names() == ["seam", "plate_edge", "third"]
    state.station.delete_path("third")
    assert state.station.path_names() == ["seam", "plate_edge"]


def test_reachability_and_colours(state):
    report = state.results.reach("seam")
    assert report.ok.all()
    d = state.results.derived("seam")
    colors = colors_for("reachability", d.kinds, d.targets.segment, d.deviation, report.reason, 1e-3)
    assert colors.shape == (len(d.targets), 3) and np.all(colors == [40, 190, 70])
    dev = colors_for("target distance", d.kinds, d.targets.segment, d.deviation, None, float(np.max(d.deviation)))
    assert tuple(dev[np.argmax(d.deviation)]) == (220, 30, 30)
    state.station.set_robot(base=np.array([[1, 0, 0, -0.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    assert not state.results.reach("seam").ok.all()  # recomputed for the moved robot


def test_mesh_upload_checks(state, tmp_path):
    with pytest.raises(StudioError, match="uploads must be one of"):
        state.station.add_mesh("part.exe", b"x")
    with pytest.raises(StudioError, match="over the upload limit"):
        state.station.add_mesh("big.stl", b"0" * (MAX_UPLOAD + 1))
    with pytest.raises(StudioError, match="empty"):
        state.station.add_mesh("e.stl", b"")
    with pytest.raises(StudioError, match=r"broken\.stl"):
        state.station.add_mesh("broken.stl", b"solid x\nfacet normal")
    box = trimesh.creation.box(extents=[100, 100, 100])
    box.apply_translation([800, 0, 50])
    path = tmp_path / "box.stl"
    box.export(path)
    part, warning = state.station.add_mesh("box.stl", path.read_bytes(), "mm")
    assert part == "box" and warning == ""
    hit = state.project.cell().pick([0.8, 0.0, 1.0], [0, 0, -1])
    assert hit.part == "box" and hit.point[2] == pytest.approx(0.1)
    # the same millimetre file taken as metres is 100 m across: added, with a warning naming mm
    part, warning = state.station.add_mesh("box.stl", path.read_bytes(), "m")
    assert part == "box_2" and warning.startswith("this part is 100.0 m across in m; did you mean mm?")
    assert state.station.set_part_units("box_2", "mm") == "" and state.doc.cell[-1].units == "mm"
    assert state.document.undo() == "units of box_2" and state.doc.cell[-1].units == "m"


def test_load_json_refuses_bad_documents(state):
    before = state.document.project_json()
    with pytest.raises(CadpathError, match="not valid JSON"):
        state.document.load_json("{")
    data = json.loads(before)
    data["paths"][0]["segments"][0]["step"] = 0
    with pytest.raises(Exception, match="greater than 0"):
        state.document.load_json(json.dumps(data))
    assert state.document.project_json() == before


def test_export_files_refuse_unreachable_unless_forced(state):
    from cadpath.export import ExportOptions

    with pytest.raises(Exception, match="runs on KUKA controllers, but this project's arm is the UR5"):
        state.analysis.export_files(ExportOptions("krl", path="seam"))
    kuka = state.doc.model_copy(deep=True)  # the demo's KUKA variant: the arm and its base
    kuka.robot.model, kuka.robot.base = "kr6r900", json.loads((DEMO / "project_kuka.json").read_text())["robot"]["base"]
    state.document.commit(kuka, "KUKA arm")
    files = state.analysis.export_files(ExportOptions("krl", path="seam"))
    assert [f for f, _ in files] == ["seam.src", "seam.dat"]
    assert "PTP XPapp" in files[0][1] and "LIN XP0" in files[0][1] and "DECL E6POS XP0=" in files[1][1]
    state.station.set_robot(
        base=np.array(kuka.robot.base) @ np.array([[1, 0, 0, -0.6], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    )
    with pytest.raises(Exception, match="fail the reachability check"):
        state.analysis.export_files(ExportOptions("krl", path="seam"))
    (name, text), _ = state.analysis.export_files(ExportOptions("krl", path="seam", force=True))
    assert name == "seam.src" and "WARNING: exported although targets" in text


def test_simulation_and_replay_positions(state):
    runs = state.analysis.simulate("seam")
    assert set(runs) == {"none", "fuzzy-pi"}
    assert runs["fuzzy-pi"].metrics["peak_force_n"] < runs["none"].metrics["peak_force_n"]
    state.results.reach("seam")
    run = runs["fuzzy-pi"]
    t = state.results.derived("seam").targets
    pos, z, q = state.analysis.replay_state("seam", run, 0)
    np.testing.assert_allclose(z, t.poses[0, :3, 2], atol=1e-12)  # the tool axis, at target 0
    np.testing.assert_allclose(pos, t.positions[0] + z * run.u[0], atol=1e-12)
    pos_end, _, q_end = state.analysis.replay_state("seam", run, len(run.time) - 1)
    np.testing.assert_allclose(pos_end, t.positions[-1] + t.poses[-1, :3, 2] * run.u[-1], atol=1e-9)
    assert q is not None and q_end is not None
    with pytest.raises(StudioError, match="'pi' or 'fuzzy-pi'"):
        state.analysis.simulate("seam", controller="none")


def test_pinned_configuration_and_calibrated_export(state):
    state.results.set_config(elbow=-1)
    report = state.results.reach("seam")
    from cadpath.robot import branch_signs

    assert all(branch_signs(b)[2] == -1 for b in report.branch if b >= 0)
    state.results.set_config()
    from cadpath.errors import CadpathError
    from cadpath.export import ExportOptions

    cad = np.array(state.doc.frames[0].points) * 1000.0 * [-1.0, -1.0, 1.0]  # in the pendant's Base frame
    ((_, text),) = state.analysis.export_files(ExportOptions("urscript", path="seam", taught_mm=cad + [2.0, 0.0, 0.0]))
    assert "wobj1 = p[-0.298000000, 0.120000000, 0.055000000" in text
    assert "matches the CAD one" in state.analysis.calibration_report
    bad = cad.copy()
    bad[2, 1] += 15.0
    with pytest.raises(CadpathError, match="check for a mistyped or mistaught point"):
        state.analysis.export_files(ExportOptions("urscript", path="seam", taught_mm=bad))
    with pytest.raises(StudioError, match=r"\+1, -1 or 0"):
        state.results.set_config(elbow=2)


def test_recovery_is_offered_kept_until_chosen_and_removed_by_save(tmp_path):
    import os

    shutil.copytree(DEMO, tmp_path / "demo")
    project = tmp_path / "demo" / "project.json"
    first = StudioState.open(project)
    assert first.document.offered_recovery is None
    first.station.set_robot(base=np.array([[1, 0, 0, 0.05], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    unsaved = first.document.recovery_path.read_text()
    stamp = project.stat().st_mtime + 5
    os.utime(first.document.recovery_path, (stamp, stamp))
    # the next session: the unsaved work is offered, and nothing overwrites it before the choice
    second = StudioState.open(project)
    assert second.document.offered_recovery == first.document.recovery_path and second.document.recovery_time()
    with pytest.raises(StudioError, match="restore or discard it first"):
        second.station.new_path("p2")
    with pytest.raises(StudioError, match="restore or discard"):
        second.document.save()
    assert second.document.recovery_path.read_text() == unsaved
    second.document.resolve_recovery(restore=True)
    assert np.asarray(second.doc.robot.base)[0, 3] == pytest.approx(0.05)
    second.document.save()
    assert not second.document.recovery_path.exists() and read_project(project) == second.doc
    # discarding removes the file and keeps the saved project
    second.station.set_robot(base=np.eye(4))
    later = project.stat().st_mtime + 10
    os.utime(second.document.recovery_path, (later, later))
    third = StudioState.open(project)
    assert third.document.offered_recovery is not None
    third.document.resolve_recovery(restore=False)
    assert not third.document.recovery_path.exists()
    assert np.asarray(third.doc.robot.base)[0, 3] == pytest.approx(0.05)


def test_refused_upload_leaves_the_document_byte_identical(state):
    before = state.document.project_json()
    data = json.loads(before)
    data["cell"][0]["mesh"] = "../../outside.stl"
    with pytest.raises(CadpathError, match="leaves the project folder"):
        state.document.load_json(json.dumps(data), "evil.json")
    data["cell"][0]["mesh"] = "meshes/missing.stl"
    with pytest.raises(CadpathError, match="no such mesh file"):
        state.document.load_json(json.dumps(data), "missing.json")
    assert state.document.project_json() == before
    # an opened project is saved only under a name the user gives
    state.document.load_json(before, "copy.json")
    with pytest.raises(StudioError, match="use Save as"):
        state.document.save()
    saved = state.document.save("copy.json")
    assert saved.name == "copy.json" and read_project(saved) == state.doc


def test_an_edit_that_cannot_be_autosaved_is_not_applied(state, tmp_path):
    before = state.document.project_json()
    state.document.recovery_path = tmp_path / "no-such-folder" / "project.recovery.json"
    with pytest.raises(StudioError, match="the edit is not applied"):
        state.station.new_path("p2")
    assert state.document.project_json() == before and state.document.history == []


def test_process_angles_and_tolerance_apply_to_the_selected_path(state):
    before = state.results.derived("seam").targets
    state.station.set_segment_options(process={"tool_x": "tangent", "lead_deg": 10.0})
    after = state.results.derived("seam").targets
    z0, z1 = before.poses[:, :3, 2], after.poses[:, :3, 2]
    lean = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", z0, z1), -1, 1)))
    np.testing.assert_allclose(lean[1:], 10.0, atol=1e-6)  # the junction-free targets lean by the lead
    assert all(s.lead_deg == 10.0 and s.tool_x == "tangent" for s in state.document.path("seam").segments)
    state.station.set_segment_options(tolerance=0.00002)
    assert state.results.derived("seam").targets.chord_error.max() <= 0.00002 * (1 + 1e-9)
    with pytest.raises(StudioError, match=r"lead must be within \+-90 deg, got 120"):
        state.station.set_segment_options(process={"lead_deg": 120.0})


def _on_plate(state, local):
    pose = state.project.part_pose("plate")
    return Pick(pose[:3, :3] @ np.asarray(local) + pose[:3, 3], np.array([0.0, 0.0, 1.0]), "plate")


def _top_face(brep):
    return max(
        (f for f in brep.faces if f.kind == "plane"),
        key=lambda f: brep.mesh.triangles_center[brep.face_of_triangle == f.index][:, 2].mean(),
    )


def test_edge_mode_follows_the_nearest_edge_and_continues_the_path(state):
    from cadpath.cad import face_boundary

    brep = state.project.brep("plate")
    loop = face_boundary(brep, _top_face(brep).index)
    first, second = brep.edges[loop[0]], brep.edges[loop[1]]
    middle = [e.points([(e.first + e.last) / 2])[0] for e in (first, second)]
    state.station.new_path("edges")
    state.picking.set_mode("edge")
    state.picking.pick(_on_plate(state, middle[0]))
    state.picking.pick(_on_plate(state, middle[1]))
    segs = state.document.path("edges").segments
    assert [s.edge for s in segs] == [first.index, second.index]
    d = state.results.derived("edges")
    pose = state.project.part_pose("plate")
    start = first.end if segs[0].reverse else first.start
    np.testing.assert_allclose(d.targets.positions[0], pose[:3, :3] @ start + pose[:3, 3], atol=1e-12)
    shared = [
        p
        for p in (second.start, second.end)
        if min(np.linalg.norm(p - first.start), np.linalg.norm(p - first.end)) < 1e-9
    ]
    assert shared  # the second edge runs on from the first one's end
    with pytest.raises(StudioError, match="no edge of 'plate' within 10 mm of the click"):
        centre = brep.mesh.bounds.mean(axis=0)
        state.picking.pick(_on_plate(state, [centre[0], centre[1], 0.01]))
    with pytest.raises(StudioError, match=r"'workpiece' is a mesh: edges are picked on STEP parts \(plate\)"):
        state.picking.pick(Pick(np.array([0.4, 0.0, 0.06]), np.array([0.0, 0.0, 1.0]), "workpiece"))


def test_face_proposals_round_the_boundary_and_along_concave_edges(state):
    brep = state.project.brep("plate")
    top = max(
        (f for f in brep.faces if f.kind == "plane"),
        key=lambda f: brep.mesh.triangles_center[brep.face_of_triangle == f.index][:, 2].mean(),
    )
    inside = brep.mesh.triangles_center[brep.face_of_triangle == top.index][0]
    state.picking.set_mode("edge")
    state.picking.set_edge_pick("face boundary")
    message = state.picking.pick(_on_plate(state, inside))
    name = state.document.selected_path
    assert f"round the boundary of face {top.index} of 'plate'" in message and name.startswith(f"face{top.index}_")
    d = state.results.derived(name)
    assert np.linalg.norm(d.targets.positions[0] - d.targets.positions[-1]) <= 1e-9  # closed round the face
    assert len(state.document.path(name).segments) == 5
    state.picking.set_edge_pick("concave edges of the face")
    before = state.document.project_json()
    with pytest.raises(StudioError, match=f"face {top.index} of 'plate' \\(plane\\) has no concave edges"):
        state.picking.pick(_on_plate(state, inside))
    assert state.document.project_json() == before
    with pytest.raises(StudioError, match="edge pick must be one of one edge, face boundary"):
        state.picking.set_edge_pick("all")


def test_segments_clicked_on_a_curved_part_follow_its_surface_by_default(state):
    """Projection defaults to 'axis' for new segments: a line clicked across the demo's curved
    work-piece lies on it (the straight line between the picks would dig into the hump)."""
    name = state.station.new_path()
    state.picking.set_mode("linear")
    state.picking.pick_ray(*above(0.33, -0.03))
    state.picking.pick_ray(*above(0.47, 0.03))
    seg = state.document.path(name).segments[0]
    assert seg.projection == "axis"
    d = state.results.derived(name)
    cell = state.project.cell()
    gap = np.linalg.norm(cell.closest(d.targets.positions)[0] - d.targets.positions, axis=1)
    assert gap.max() <= 1e-6
    # the same picks without projection: the straight line's targets stand off or dig into the part
    state.station.set_segment_options(projection="none")
    straight = state.results.derived(name).targets.positions
    assert np.linalg.norm(cell.closest(straight)[0] - straight, axis=1).max() > 1e-4


def test_projection_is_set_per_segment_from_the_build_options(state):
    state.station.select("seam")
    state.station.set_segment_options(projection="axis")
    assert {s.projection for s in state.document.path("seam").segments} == {"axis"}
    d = state.results.derived("seam")
    cell = state.project.cell()
    assert np.max(np.linalg.norm(cell.closest(d.targets.positions)[0] - d.targets.positions, axis=1)) <= 1e-6
    with pytest.raises(StudioError, match="projection must be one of none, axis, closest"):
        state.station.set_segment_options(projection="down")


def test_an_edit_of_one_path_derives_only_that_path(state):
    other = state.station.new_path("other")
    state.picking.set_mode("linear")
    state.picking.pick_ray(*above(0.33, 0.04))
    state.picking.pick_ray(*above(0.36, 0.04))
    state.station.select("seam")
    seam, kept = state.results.derived("seam"), state.results.derived(other)
    count = state.results.derive_count
    state.station.set_segment_options(step=0.003)  # the selected path only
    assert (
        state.results.derive_count == count + 1
        and state.results.derived(other) is kept
        and state.results.derived("seam") is not seam
    )
    shared = next(p for p in state.doc.paths if p.name == other)
    assert any(p is shared for _, doc in state.document.history[-1:] for p in doc.paths)  # versions share it
    state.station.rename_path(other, "renamed")  # a name is not content: nothing is derived again
    assert state.results.derive_count == count + 1 and state.results.derived("renamed") is kept
    assert state.document.undo() == "rename path other to renamed"
    assert state.document.undo() == "step k of seam"
    assert state.results.derived("seam") is seam and state.results.derive_count == count + 1  # undo finds the results


def test_station_edits_are_labelled_and_undoable(state):
    state.picking.set_mode("frame")
    for xy in ((0.32, -0.05), (0.45, -0.05), (0.32, 0.08)):
        state.picking.pick_ray(*above(*xy))
    frame = state.doc.frames[-1].name
    state.station.set_path_frame("seam", frame)
    assert state.document.undo_label() == "frame of seam"
    state.station.rename_frame(frame, "fixture_frame")
    assert state.document.path("seam").frame == "fixture_frame"
    assert state.station.delete_frame("fixture_frame") == ["seam"] and state.document.path("seam").frame is None
    state.document.undo()
    assert state.document.path("seam").frame == "fixture_frame"
    with pytest.raises(StudioError, match="no frame named 'nope'"):
        state.station.set_path_frame("seam", "nope")
    # duplicate, reverse, order
    copy = state.station.duplicate_path("seam")
    assert state.station.path_names()[:2] == ["seam", copy]
    before = state.results.derived(copy).targets.positions
    state.station.reverse_path(copy)
    after = state.results.derived(copy).targets.positions
    np.testing.assert_allclose(after[0], before[-1], atol=1e-12)
    np.testing.assert_allclose(after[-1], before[0], atol=1e-12)
    assert len(after) == len(before)
    state.station.move_path(copy, -1)
    assert state.station.path_names()[0] == copy and state.document.undo_label() == f"move path {copy} up"
    with pytest.raises(StudioError, match="already first"):
        state.station.move_path(copy, -1)
    # parts: move, hide, rename, delete (undo brings it back)
    pose = np.eye(4)
    pose[:3, 3] = [0.3, 0.0, -0.05]
    state.station.set_part_pose("table", pose)
    np.testing.assert_allclose(state.project.part_pose("table"), pose)
    state.station.set_part_visible("table", False)
    assert "table" in state.station.hidden
    state.station.rename_part("table", "bench")
    assert "bench" in state.station.hidden and next(c.name for c in state.doc.cell) == "bench"
    state.station.delete_part("bench")
    assert "bench" not in {c.name for c in state.doc.cell}
    assert state.document.undo() == "delete part bench" and "bench" in {c.name for c in state.doc.cell}
    with pytest.raises(StudioError, match="carries the edges of path"):
        state.station.delete_part("plate")


def test_frame_from_nearly_collinear_points_is_accepted_with_a_warning(state):
    state.picking.set_mode("frame")
    state.picking.pick_ray(*above(0.32, 0.0))
    state.picking.pick_ray(*above(0.42, 0.0))
    message = state.picking.pick_ray(*above(0.52, 0.0193))  # about 10 deg off the x axis
    a, b, c = np.asarray(state.doc.frames[-1].points)
    u, v = b - a, c - a
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v))  # closed form
    assert 5 < angle < 15 and "frame wobj" in message
    assert f"only {angle:.1f} deg from a line (under 20 deg)" in message


def test_picks_belong_to_the_tab_that_makes_them(state):
    state.station.new_path("tabs")
    state.picking.set_mode("linear")
    state.picking.pick_ray(*above(0.33, 0.04), owner="tab1")
    state.picking.pick_ray(*above(0.35, 0.06), owner="tab2")
    assert state.picking.picks_needed("tab1") == 1 and state.picking.picks_needed("tab2") == 1
    assert "added" in state.picking.pick_ray(*above(0.36, 0.04), owner="tab1")
    seg = state.document.path("tabs").segments[0]
    assert seg.points[0][0] == pytest.approx(0.33, abs=1e-9) and seg.points[1][0] == pytest.approx(0.36, abs=1e-9)


def test_the_demo_opens_as_a_copy_and_saves_into_the_working_folder(tmp_path):
    from cadpath.studio.cli import demo_project

    source = demo_project()
    before = source.read_bytes()
    work = tmp_path / "work"
    work.mkdir()
    state = StudioState.open_copy(source, work)
    state.station.new_path("mine")
    with pytest.raises(StudioError, match=r"no file of its own yet: type a file name and use Save as \(it goes into"):
        state.document.save()
    saved = state.document.save("cell.json")
    assert saved == work / "cell.json" and source.read_bytes() == before
    assert read_project(saved) == state.doc and (work / "meshes" / "plate.step").is_file()
    reopened = StudioState.open(saved)
    assert "mine" in reopened.station.path_names() and len(reopened.project.cell().parts) == len(state.doc.cell)
    saved.chmod(0o640)
    state.station.new_path("more")
    state.document.save()
    assert saved.stat().st_mode & 0o777 == 0o640  # saving keeps the file's mode


def _in_thread(fn):  # type: ignore[no-untyped-def]
    import threading

    out: dict[str, object] = {}

    def run():  # type: ignore[no-untyped-def]
        try:
            out["result"] = fn()
        except Exception as err:
            out["error"] = err

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t, out


def test_a_search_runs_off_the_document_one_at_a_time_and_can_be_cancelled(state):
    import threading
    import time

    from tests.browser import wait_for

    seen: list[float] = []
    held = threading.Event()  # the search waits at its first progress report until the test is done

    def progress(what: str, done: float) -> None:
        seen.append(done)
        held.wait(120)

    t, out = _in_thread(
        lambda: state.analysis.place_base(
            "seam", x=(-0.2, 0.2), y=(-0.2, 0.2), yaw_deg=(-180, 180), on_progress=progress
        )
    )
    wait_for(lambda: state.analysis.job is not None and seen, what="the search to start")
    # the document answers meanwhile: edits commit while the search runs
    took = []
    for k in range(20):
        start = time.monotonic()
        with state.lock:
            state.station.set_robot(tcp=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.11 + 1e-3 * k], [0, 0, 0, 1]])
        took.append(time.monotonic() - start)
    assert float(np.median(took)) < 0.5, took
    assert state.analysis.job is not None  # still running: the edits did not wait for it
    with pytest.raises(StudioError, match="is running: wait for it, or cancel it"):
        state.analysis.optimize_rotation("seam")
    held.set()
    t.join(300)
    # the edit changed the document the search ran on: its result is not kept
    assert isinstance(out.get("error"), StudioError) and "the document changed while" in str(out["error"])
    assert state.analysis.base_search is None and state.analysis.job is None
    assert seen == sorted(seen) and 0 < seen[-1] <= 1
    # cancelled: stops at its next step (held at its first report until the cancel is asked)
    second = threading.Event()
    t, out = _in_thread(
        lambda: state.analysis.place_base(
            "seam", x=(-0.2, 0.2), y=(-0.2, 0.2), on_progress=lambda w, d: second.wait(120)
        )
    )
    wait_for(lambda: state.analysis.job is not None and state.analysis.job_done > 0, what="the second search")
    assert "base placement" in state.analysis.cancel_job()
    second.set()
    t.join(300)
    assert "cancelled; nothing was kept" in str(out.get("error"))
    assert state.analysis.job is None and state.analysis.base_search is None
    with pytest.raises(StudioError, match="no search is running"):
        state.analysis.cancel_job()
    # left alone, it finishes and is kept
    result = state.analysis.place_base("seam", x=(-0.05, 0.05), y=(-0.05, 0.05), yaw_deg=(0, 0))
    assert state.analysis.base_search.paths == "seam" and state.analysis.base_search.result is result


def test_moving_one_key_point_of_a_long_path_derives_what_a_fresh_project_derives(tmp_path):
    """The pieces and deviations kept per segment: after moving one point of a 60-segment path
    (and back, and an undo), the targets, deviation and chord error are those a project opened
    afresh derives, bit for bit."""
    from cadpath.studio.state.results import _derive

    from cadpath.project import Project, dump_project
    from cadpath.reach import check_reachability

    shutil.copytree(DEMO, tmp_path / "demo")
    project = Project.open(tmp_path / "demo" / "project.json")
    doc = project.doc.model_copy(deep=True)
    a, b = long_seam(doc, 60)
    seam = doc.paths[0]
    (tmp_path / "demo" / "long.json").write_text(dump_project(doc))
    state = StudioState.open(tmp_path / "demo" / "long.json")
    name = seam.name
    state.results.derived(name)
    moved = (a + (b - a) * 30.5 / 60 + [0.0, 0.002, 0.0]).tolist()
    for _ in range(2):
        state.station.move_key_point(name, 30, 0, moved)
        fresh = _derive(Project(state.doc, state.project.folder), name)
        got = state.results.derived(name)
        assert got is not None
        for x, y in (
            (got.targets.poses, fresh.targets.poses),
            (got.deviation, fresh.deviation),
            (got.chord, fresh.chord),
        ):
            np.testing.assert_array_equal(x, y)
        assert np.max(got.deviation) < 1e-12  # straight segments: their targets on their lines
        # the reachability check taking the last check's IK and verdicts: a check from scratch
        robot, checker = state.results.robot()
        kept, scratch = state.results.reach(name), check_reachability(robot, fresh.targets, cell=checker)
        for field in ("q", "reason", "detail", "branch", "collision", "tip_depth", "singularity_ratio"):
            np.testing.assert_array_equal(getattr(kept, field), getattr(scratch, field))
        state.document.undo()
        fresh = _derive(Project(state.doc, state.project.folder), name)
        np.testing.assert_array_equal(state.results.derived(name).targets.poses, fresh.targets.poses)
