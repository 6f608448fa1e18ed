"""An edit inside a long path derives and checks only what it changed, with the results of a
derivation from scratch: a segment document keeps what is derived from its content until a field
is assigned; the studio validates only the segments an edit made; the IK of unchanged blocks of
targets and the collision verdicts of unchanged joint angles come from the last check."""

from __future__ import annotations

import copy
import json
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.project import Project, dump_project
from cadpath.project.estimate import path_targets
from cadpath.project.schema import PathDoc, SegmentDoc, segments_digest
from cadpath.reach import ReachMemo, check_reachability
from cadpath.robot import load_robot
from cadpath.robot import robot as robot_module

from .helpers import long_seam

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "assets" / "demo"


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint8)


@contextmanager
def small_blocks(block: int = 64, chunk: int = 32):
    """The IK's blocks made small, so that short batches have several of them."""
    keep = robot_module._IK_BLOCK, robot_module._MIN_CHUNK
    robot_module._IK_BLOCK, robot_module._MIN_CHUNK = block, chunk
    try:
        yield
    finally:
        robot_module._IK_BLOCK, robot_module._MIN_CHUNK = keep


# -- segment documents ---------------------------------------------------------------------------

CHANGES = st.sampled_from(
    [
        ("step", 0.002),
        ("step", 0.004),
        ("points", [[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]]),
        ("points", [[0.0, 0.0, 0.0], [0.0, 0.01, 0.0]]),
        ("tolerance", 1e-4),
        ("tolerance", None),
        ("lead_deg", 5.0),
        ("spacing", "uniform"),
    ]
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.sampled_from(["copy", "model_copy", "update", "set"]), CHANGES)))
def test_what_a_segment_keeps_is_always_what_its_fields_give(steps):
    """Copies made every way and fields assigned in any order: each document's kept JSON, digest
    and target estimate are those of its fields now, and a copy's change never reaches its original."""
    docs = [SegmentDoc(kind="linear", points=[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]) for _ in range(4)]
    for d in docs:
        d.content_key(), d.digest()
    for i, how, (field, value) in steps:
        before = docs[i].model_dump_json()
        if how == "copy":
            made = copy.copy(docs[i])
            setattr(made, field, value)
        elif how == "model_copy":
            made = docs[i].model_copy()
            setattr(made, field, value)
        elif how == "update":
            made = docs[i].model_copy(update={field: value})
        else:
            setattr(docs[i], field, value)
            made = docs[i]
        if made is not docs[i]:
            assert docs[i].content_key() == docs[i].model_dump_json() == before
            docs.append(made)
        for d in docs:
            assert d.content_key() == d.model_dump_json()
            fresh = SegmentDoc.model_validate_json(d.model_dump_json())
            assert fresh == d and d.digest() == fresh.digest()
            assert path_targets(PathDoc(name="a", segments=[d])) == path_targets(PathDoc(name="a", segments=[fresh]))


def test_equal_segments_are_equal_whatever_they_keep():
    a = SegmentDoc(kind="linear", points=[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    b = SegmentDoc(kind="linear", points=[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    a.content_key()
    assert a == b and segments_digest([a]) == segments_digest([b])
    b.step = 0.002
    assert a != b and segments_digest([a]) != segments_digest([b])
    assert segments_digest([a, b]) != segments_digest([b, a])


# -- the IK of unchanged blocks -------------------------------------------------------------------


def _poses(robot, rng, n: int) -> np.ndarray:
    """Tool poses of random joint angles, some with the wrist singular (q5 = 0), in runs."""
    if n == 0:
        return np.zeros((0, 4, 4))
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    q[:, 1] = rng.uniform(-2.0, -1.0, n)
    q[:, 2] = rng.uniform(0.5, 1.5, n)
    for r in rng.integers(0, n, 4):
        q[r : r + max(1, n // 12), 4] = 0.0
    return robot.fk(q)


@settings(max_examples=30, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(100, 400),
    st.floats(0.0, 1.0),
    st.integers(0, 40),
    st.integers(-20, 20),
    st.sampled_from([None, 0.3]),
)
def test_solving_again_gives_solve_ik_to_the_bit(seed, n, where, span, grow, hint):
    """A stretch of a long batch replaced (a longer, shorter or same-length one), wrist-singular
    runs included: solve_ik_again from the earlier batch's IK is solve_ik of the new batch."""
    robot = load_robot("ur5")
    rng = np.random.default_rng(seed)
    old = _poses(robot, rng, n)
    a = int(where * (n - span))
    new = np.concatenate([old[:a], _poses(robot, rng, max(0, span + grow)), old[a + span :]])
    with small_blocks():
        earlier = robot.solve_ik(old, q6_hint=hint)
        again = robot.solve_ik_again(new, (old, earlier), q6_hint=hint)
        fresh = robot.solve_ik(new, q6_hint=hint)
    for x, y in ((again.q, fresh.q), (again.solved, fresh.solved), (again.in_limits, fresh.in_limits)):
        np.testing.assert_array_equal(_bits(x), _bits(y))


def test_solving_again_solves_only_the_blocks_that_changed(monkeypatch):
    robot = load_robot("ur5")
    old = _poses(robot, np.random.default_rng(3), 640)  # ten blocks of 64
    new = old.copy()
    new[300, :3, 3] += 0.001  # in block 4
    solved = []
    plain = robot._solve_ik
    monkeypatch.setattr(robot, "_solve_ik", lambda p, *a: solved.append(len(p)) or plain(p, *a))
    with small_blocks():
        earlier = robot.solve_ik(old)
        solved.clear()
        again = robot.solve_ik_again(new, (old, earlier))
        assert solved == [64]
        np.testing.assert_array_equal(_bits(again.q), _bits(robot.solve_ik(new).q))
        solved.clear()
        robot.solve_ik_again(new, None)  # nothing to take from: every block
        assert sorted(solved) == [64] * 10


# -- the last check's collision verdicts ----------------------------------------------------------


def _report_arrays(report):
    return {
        name: getattr(report, name)
        for name in (
            "ok",
            "q",
            "reason",
            "detail",
            "branch",
            "limit_margin",
            "manipulability",
            "singularity",
            "singularity_ratio",
            "joint_step",
            "collision",
            "tip_depth",
        )
    }


def test_a_check_with_the_last_one_kept_is_a_check_from_scratch(tmp_path):
    """The demo's seam made long, then stretches of it sunk into the work-piece and lifted out
    again: each report, with the memo of the last check, equals a check from scratch."""
    shutil.copytree(DEMO, tmp_path / "demo")
    project = Project.open(tmp_path / "demo" / "project.json")
    name = project.doc.paths[0].name
    robot, checker = project.checker()
    seam = np.asarray(project.targets(name).poses)
    base = np.concatenate([seam, seam[::-1], seam])  # a long path (jumps where it turns back)
    memo = ReachMemo()
    rng = np.random.default_rng(7)
    sunk_somewhere = False
    with small_blocks():
        poses = base.copy()
        for _ in range(6):
            a = int(rng.integers(0, len(poses) - 20))
            b = a + int(rng.integers(1, 20))
            poses = poses.copy()
            poses[a:b, 2, 3] -= float(rng.choice([0.0, 0.004, 0.02]))  # the tool tip into the part
            kept = check_reachability(robot, poses, cell=checker, memo=memo)
            fresh = check_reachability(robot, poses, cell=checker)
            for key, value in _report_arrays(fresh).items():
                got = _report_arrays(kept)[key]
                if value is None:
                    assert got is None
                elif value.dtype.kind in "fc":
                    np.testing.assert_array_equal(_bits(got), _bits(value), err_msg=key)
                else:
                    np.testing.assert_array_equal(got, value, err_msg=key)
            sunk_somewhere |= bool(np.any(fresh.reason == "collision"))
    assert sunk_somewhere  # the verdicts taken from the memo included collisions
    other = load_robot("ur5", base=robot.base)  # another robot object: nothing taken from the memo
    report = check_reachability(other, poses, cell=checker, memo=memo)
    assert memo.robot is other and report.ok.shape == (len(poses),)


# -- the studio: only the changed segments validated, with their places named -----------------------


def _long_project(tmp_path, segments: int = 40) -> Path:
    shutil.copytree(DEMO, tmp_path / "demo")
    project = Project.open(tmp_path / "demo" / "project.json")
    doc = project.doc.model_copy(deep=True)
    long_seam(doc, segments)
    pieces = doc.paths[0].segments
    doc.paths.append(PathDoc(name="second", segments=[s.model_copy() for s in pieces[:3]]))
    target = tmp_path / "demo" / "long.json"
    target.write_text(dump_project(doc))
    return target


def test_an_edited_segment_is_validated_and_named_by_its_place(tmp_path):
    from cadpath.studio.state import StudioState

    from cadpath.errors import CadpathError

    state = StudioState.open(_long_project(tmp_path))
    before = state.document.project_json()
    doc = state.document.edit("second", segments=[2])
    at = [p.name for p in doc.paths].index("second")
    seg = doc.paths[at].segments[2]
    seg.__dict__["step"] = -1.0  # past the assignment's validation: the commit's must see it
    with pytest.raises(CadpathError, match=rf"paths\[{at}\]\.segments\[2\]\.step: Input should be greater than 0"):
        state.document.commit(doc, "bad step")
    assert state.document.project_json() == before
    # the segments not copied are the current version's objects, and stay so
    doc = state.document.edit("second", segments=[0])
    assert doc.paths[at].segments[1] is state.doc.paths[at].segments[1]
    assert doc.paths[at].segments[0] is not state.doc.paths[at].segments[0]


def test_a_refused_assignment_is_refused_again_at_the_commit(tmp_path):
    """pydantic leaves a field assigned when the segment's own rules refuse the assignment: the
    segment is then not taken as validated, and the commit refuses it too."""
    from cadpath.studio.state import StudioState

    from cadpath.errors import CadpathError

    state = StudioState.open(_long_project(tmp_path))
    before = state.document.project_json()
    name = state.doc.paths[0].name
    doc = state.document.edit(name, segments=[5])
    seg = doc.paths[0].segments[5]
    with pytest.raises(ValueError, match="a linear segment takes 2 points, got 3"):
        seg.points = [[0.3, 0.0, 0.05], [0.31, 0.0, 0.05], [0.32, 0.0, 0.05]]
    with pytest.raises(CadpathError, match=r"paths\[0\]\.segments\[5\]: a linear segment takes 2 points, got 3"):
        state.document.commit(doc, "three points on a line")
    assert state.document.project_json() == before
    with pytest.raises(ValueError, match="a linear segment takes 2 points, got 3"):  # kept in a list too
        PathDoc.model_validate({"name": "again", "segments": [seg]})


def test_the_recovery_file_holds_the_document(tmp_path):
    """Its paths' texts are joined from their segments' kept texts: read back, it is the document."""
    from cadpath.studio.state import StudioState

    from cadpath.project import parse_project

    state = StudioState.open(_long_project(tmp_path))
    name = state.doc.paths[0].name
    state.station.move_key_point(name, 20, 0, [0.41, 0.0, 0.06])
    state.station.set_segment_options(step=0.004)
    text = state.document.compact_json(state.doc)
    assert parse_project(json.loads(text)) == state.doc
    assert json.loads(text) == json.loads(state.doc.model_dump_json(exclude_none=True))
