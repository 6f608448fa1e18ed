"""The rotation search's faster paths give the earlier ones' results: the compiled programme
against the array form it replaces (``tests/earlier_search.py``), and collisions shared across
the tool's turns against checking every configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.optimize import optimize_tool_rotation
from cadpath.optimize.rotation import RotationWeights
from cadpath.optimize.viterbi import viterbi
from cadpath.project import Project
from cadpath.reach import CollisionChecker
from tests.earlier_search import earlier_search, old_viterbi

DEMO = Path(__file__).resolve().parents[1] / "assets" / "demo" / "project.json"


@st.composite
def programmes(draw):
    n = draw(st.integers(1, 12))
    k = draw(st.sampled_from([1, 2, 3, 5, 8, 12]))
    full = draw(st.booleans())
    step = 360.0 / k if full else draw(st.sampled_from([5.0, 10.0, 30.0]))
    rad = np.radians(-180.0 + step * np.arange(k)) if full else np.radians(step * np.arange(k) - step * (k // 2))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    # joints close together (many allowed transitions, branch changes among them) or spread out
    spread = draw(st.sampled_from([0.2, 1.0, 3.0, 7.0]))
    q = rng.normal(0.0, spread, size=(n, k, 8, 6))
    if draw(st.booleans()):  # branches that coincide: exact ties
        q[:, :, 1::2] = q[:, :, ::2]
    valid = rng.random((n, k, 8)) < draw(st.sampled_from([0.1, 0.5, 0.9, 1.0]))
    cost = rng.random((n, k, 8)) * draw(st.sampled_from([0.0, 0.01, 1.0]))
    limit = np.radians(draw(st.sampled_from([0.0, step, 2 * step, 360.0])))
    jump = draw(st.sampled_from([0.3, 0.5, 1.0, 2.4]))
    weights = RotationWeights(joint=draw(st.sampled_from([1.0, 0.7])), angle=draw(st.sampled_from([0.2, 0.0])))
    return q, valid, cost, rad, limit + 1e-12, jump, weights


@settings(max_examples=300, deadline=None)
@given(programmes())
def test_the_compiled_programme_gives_the_array_forms_optimum_to_the_last_bit(case):
    q, valid, cost, rad, limit, jump, w = case
    path, total, reached = viterbi(q, valid, cost, rad, limit, jump, w)
    old_path, old_total, old_reached = old_viterbi(q, valid, cost, rad, limit, jump, w)
    assert reached == old_reached
    assert total == old_total  # the same number, not close
    if old_path is None:
        assert path is None
    else:
        assert np.array_equal(path, old_path)


def test_a_progress_call_can_stop_the_programme():
    rng = np.random.default_rng(1)
    q = rng.normal(0, 0.1, (600, 4, 8, 6))

    def stop(share: float) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        viterbi(
            q,
            np.ones((600, 4, 8), bool),
            np.zeros((600, 4, 8)),
            np.radians([0, 5, 10, 15]),
            0.2,
            0.5,
            RotationWeights(),
            stop,
        )


@pytest.fixture(scope="module")
def hard_demo():
    """The demo seam at 250 targets with the robot moved back (the optimum without collisions puts
    the upper arm through the table at most targets)."""
    project = Project.open(DEMO)
    doc = project.doc.model_copy(deep=True)
    length = float(project.targets("seam").s[-1])
    for seg in doc.paths[0].segments:
        seg.step = length / 250
    doc.robot.base[0][3] = -0.27
    project = project.derive(doc)
    robot = project.robot()
    return robot, project.targets("seam"), CollisionChecker(robot, project.cell().world_meshes())


@pytest.mark.parametrize("step_deg", [5.0, 15.0])
def test_the_search_with_collisions_shared_across_turns_equals_the_earlier_search(hard_demo, step_deg):
    robot, targets, checker = hard_demo
    new = optimize_tool_rotation(robot, targets, cell=checker, step_deg=step_deg)
    with earlier_search():
        old = optimize_tool_rotation(robot, targets, cell=checker, step_deg=step_deg)
    plain = optimize_tool_rotation(robot, targets, collisions=False, step_deg=step_deg)
    assert checker.colliding(plain.report.q).mean() > 0.5  # collisions decide this search
    assert new.feasible and old.feasible
    assert new.cost == old.cost
    assert np.array_equal(new.angles_deg, old.angles_deg)
    assert np.array_equal(new.report.q, old.report.q)
    assert not checker.colliding(new.report.q).any()
    # every state the earlier search forbade is forbidden (it checked only the targets it hit)
    assert not (new.state_ok & ~old.state_ok).any()


def test_arm_pairs_share_their_verdict_across_the_last_joint(hard_demo):
    """Configurations that differ in the last joint alone get the same arm verdict, the arm verdict
    never says more than the full one, and pairs that turn with the last joint are not arm pairs."""
    robot, targets, checker = hard_demo
    names = dict(zip(checker.pair_names, checker.arm_pairs, strict=True))
    assert (
        names[("upper_arm_link_0", "cell:table")] and names[("tool", "cell:plate")]
    )  # the tool is a cylinder on the axis
    assert not names[("wrist_3_link_0", "cell:plate")] and not names[("ee_link_0", "tool")]
    sol = robot.solve_ik(targets.poses)
    q = sol.q[sol.valid]
    rng = np.random.default_rng(3)
    turned = q.copy()
    turned[:, 5] = rng.uniform(-np.pi, np.pi, len(q))
    arm = checker.colliding(q, arm_only=True)
    assert arm.any() and not arm.all()
    assert np.array_equal(checker.colliding(turned, arm_only=True), arm)
    assert not (arm & ~checker.colliding(q)).any()


def test_a_tool_off_the_last_axis_is_not_shared():
    from tests.test_optimize import angled_tool

    project = Project.open(DEMO)
    robot = project.robot()
    from cadpath.robot import load_robot

    tilted = load_robot(robot.spec.name, base=robot.base, tcp=angled_tool())
    checker = CollisionChecker(tilted, project.cell().world_meshes())
    names = dict(zip(checker.pair_names, checker.arm_pairs, strict=True))
    assert not names[("tool", "cell:plate")] and names[("upper_arm_link_0", "cell:table")]
    assert not checker._tip_on_axis


@pytest.fixture(scope="module")
def demo_paths():
    project = Project.open(DEMO)
    return project.robot(), [project.targets(n) for n in ("seam", "plate_edge")]


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-0.5, 0.3), st.floats(-0.4, 0.4), st.floats(-180.0, 180.0)), min_size=1, max_size=70)
)
def test_placements_scored_in_one_batch_score_as_one_at_a_time(demo_paths, where):
    """The batched IK over many bases gives every placement the verdicts (and so the score) the
    robot placed there gives, to the bit; more than one batch when there are more than 64."""
    from cadpath.optimize import placement

    robot, paths = demo_paths
    z = float(robot.base[2, 3])
    batched = placement.placement_scores(robot, paths, z, where)
    assert batched == [placement.placement_score(robot, paths, x, y, z, w) for x, y, w in where]


def test_the_ik_from_many_bases_is_each_placed_robots_ik(demo_paths):
    from dataclasses import replace

    from cadpath.optimize.placement import _pose

    robot, paths = demo_paths
    poses = paths[0].poses
    bases = np.array(
        [_pose(x, y, 0.0, np.radians(w)) for x, y, w in [(-0.2, 0.1, 30), (0.1, -0.2, -120), (0.0, 0.0, 0)] * 5]
    )
    sol = robot.solve_ik_from_bases(bases, poses)  # 15 x 73 poses: solved in parallel blocks
    for p, base in enumerate(bases):
        own = replace(robot, base=base).solve_ik(poses)
        part = slice(p * len(poses), (p + 1) * len(poses))
        assert np.array_equal(sol.q[part], own.q) and np.array_equal(sol.valid[part], own.valid)
    assert sol.valid.any() and not sol.valid.all()


def test_the_ik_of_poses_known_rigid_is_the_checked_ik(demo_paths):
    """The rotation search's grid skips the rigid-pose check (its poses are turned checked targets):
    the same solution as the checked call, and the checked call still refuses a scaled pose."""
    from cadpath.errors import GeometryError
    from cadpath.optimize import rotate_about_tool_z

    robot, paths = demo_paths
    poses = paths[0].poses
    grid = np.radians(np.arange(-180.0, 180.0, 5.0))
    turned = rotate_about_tool_z(np.repeat(poses, len(grid), axis=0), np.tile(grid, len(poses)))
    fast, checked = robot.solve_ik_rigid(turned), robot.solve_ik(turned)
    assert np.array_equal(fast.q, checked.q) and np.array_equal(fast.valid, checked.valid)
    scaled = turned[:3].copy()
    scaled[1, :3, :3] *= 1.01
    with pytest.raises(GeometryError, match=r"T_world_tool\[1\] is not a rigid pose"):
        robot.solve_ik(scaled)
