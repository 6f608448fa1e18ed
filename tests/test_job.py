"""One program for the whole station (cadpath.job): the demo's paths in one program per controller,
read back to the paths' targets in order with the linking moves between them; a wall placed
between two paths, where the straight joint move collides and the planned one does not, checked
by an independent dense sweep of the exported joint moves; the order over 6 paths against brute
force; bad input refused by name."""

from __future__ import annotations

import itertools
import shutil

import numpy as np
import pytest

from cadpath.job import JobError, JobItem, best_order, plan_job, write_program
from cadpath.job.order import order_cost
from cadpath.programs import read_text
from cadpath.timing.cycle import joint_move_time

from .program_parsers import parse_urscript
from .test_programs import ROOT, VARIANT, controller_in_world

HOME = np.radians([0, -90, 90, -90, -90, 0])


@pytest.fixture(scope="module")
def demo():
    from cadpath.project import Project

    return Project.open(ROOT / "assets" / "demo" / "project.json")


@pytest.fixture(scope="module")
def walled(tmp_path_factory):
    """The demo cell with an 8 cm box where the straight joint move from the seam to the plate's
    edge passes (its tool, half-way)."""
    import trimesh

    from cadpath.project import Project
    from cadpath.project.schema import CellPartDoc

    folder = tmp_path_factory.mktemp("walled") / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    project = Project.open(folder / "project.json")
    plan = plan_job(project)
    q0, q1 = plan.links[0].waypoints[0], plan.links[0].waypoints[-1]
    middle = project.robot().fk(((q0 + q1) / 2)[None])[0]
    trimesh.creation.box(extents=[0.08, 0.08, 0.08]).export(folder / "meshes" / "wall.stl")
    pose = np.eye(4)
    pose[:3, 3] = middle[:3, 3]
    doc = project.doc.model_copy(deep=True)
    doc.cell.append(CellPartDoc(name="wall", mesh="meshes/wall.stl", units="m", pose=pose.tolist()))
    project.derive(doc).save(folder / "project.json")
    return Project.open(folder / "project.json"), q0, q1


def _dense_sweep_collides(project, waypoints, step=0.0005):
    """An independent sweep: every configuration no more than ``step`` of arm motion apart (a
    quarter of the planner's final check), each checked by the collision checker and the limits."""
    robot = project.robot()
    checker = project.checker()[1]
    bound = robot.spec.reach + np.linalg.norm(robot.tcp[:3, 3]) + 0.15
    hits = []
    for a, b in itertools.pairwise(np.asarray(waypoints)):
        n = max(2, int(np.ceil(bound * np.abs(b - a).sum() / step)) + 1)
        qs = a + np.linspace(0, 1, n)[:, None] * (b - a)
        assert np.all(qs >= robot.lower - 1e-9) and np.all(qs <= robot.upper + 1e-9)
        hits.append(bool(checker.colliding(qs).any()))
    return any(hits)


def test_the_demo_in_one_urscript_program_reads_back_to_its_paths_in_order(demo):
    plan = plan_job(demo, home=HOME)
    assert [p.item.path for p in plan.parts] == ["seam", "plate_edge"]
    assert len(plan.links) == 3 and all(link.clear for link in plan.links)
    assert [link.strategy for link in plan.links] == ["joint", "joint", "joint"]
    assert max(link.planning_s for link in plan.links) < 5.0
    text = write_program(plan, "urscript", arcs="linear")[0][1]
    theirs = parse_urscript(text)  # the test's own parser
    ours = read_text(text, "urscript")
    to_ctrl = np.linalg.inv(controller_in_world(demo))
    want = []
    for name in ("seam", "plate_edge"):  # each path's targets, then its retract point, in order
        poses = to_ctrl @ demo.targets(name).poses
        retract = poses[-1].copy()
        retract[:3, 3] -= 0.02 * retract[:3, 2]
        want += [*poses[:, :3, 3], retract[:3, 3]]
    got = np.stack([m.pose[:3, 3] for m in theirs.moves if m.kind == "linear"])
    np.testing.assert_allclose(got, np.stack(want), atol=2e-9)
    joints = [m.q for m in theirs.moves if m.kind == "joint" and m.q is not None]
    np.testing.assert_allclose(joints[0], HOME, atol=1e-8)
    np.testing.assert_allclose(joints[-1], HOME, atol=1e-8)
    assert len(ours.moves) == len(theirs.moves)  # the library's reader agrees with the test's
    # the cycle time adds up: links and paths
    assert plan.total == pytest.approx(sum(t for _, t in plan.parts_times))
    assert plan.total > sum(p.cycle.total for p in plan.parts)


@pytest.mark.parametrize("fmt", ["rapid", "krl", "fanuc"])
def test_every_vendor_writes_the_whole_program_and_every_pose_lands_on_its_target(fmt):
    from cadpath.project import Project

    project = Project.open(ROOT / "assets" / "demo" / VARIANT[fmt])
    robot = project.robot()
    plan = plan_job(project, home=robot.from_controller(np.radians(robot.spec.home_deg)))
    texts = [t for _, t in write_program(plan, fmt, arcs="linear")]
    prog = read_text(texts[0], fmt, texts[1] if len(texts) > 1 else "")  # the reader, not the writer's code
    assert not prog.unsupported, prog.describe_unsupported()
    # every linear move, as the controller composes it (work object / $BASE / UFRAME), is the CAD
    # target in the controller's frame (the test's own composition), both paths in order
    to_ctrl = np.linalg.inv(controller_in_world(project))
    want = []
    for name in ("seam", "plate_edge"):
        poses = to_ctrl @ project.targets(name).poses
        retract = poses[-1].copy()
        retract[:3, 3] -= 0.02 * retract[:3, 2]
        want += [*poses[:, :3, 3], retract[:3, 3]]
    got = np.stack([m.pose[:3, 3] for m in prog.moves if m.kind == "linear"])
    np.testing.assert_allclose(got, np.stack(want), atol=2e-9)
    joint_moves = [m for m in prog.moves if m.kind == "joint"]
    assert len(joint_moves) == 4  # home, the two approach points, home


def test_a_wall_between_two_paths_makes_the_link_go_round_it(walled):
    from cadpath.job.links import first_collision

    project, q0, q1 = walled
    assert first_collision(project.robot(), project.checker()[1], np.stack([q0, q1]))  # the straight move hits it
    assert _dense_sweep_collides(project, [q0, q1])
    plan = plan_job(project)
    link = plan.links[0]
    assert link.clear and link.strategy == "planned" and len(link.inner) >= 1, link.blocked
    assert "joint: joint move 1 collides" in link.blocked
    assert link.planning_s < 5.0
    # the exported program's joint moves between the paths, swept independently and finer
    text = write_program(plan, "urscript")[0][1]
    moves = parse_urscript(text).moves
    joints = [k for k, m in enumerate(moves) if m.kind == "joint"]
    second = joints[-1]  # the joint move to the plate's approach point
    written = [moves[k].q for k in range(joints[0] + 1, second + 1) if moves[k].kind == "joint"]
    np.testing.assert_allclose(written[-1], q1, atol=1e-8)
    route = np.vstack([plan.parts[0].q_retract[None], np.stack(written)])
    assert not _dense_sweep_collides(project, route)


def test_a_blocked_link_is_named_and_not_written(walled):
    project = walled[0]
    plan = plan_job(project, [JobItem("seam"), JobItem("plate_edge", link="joint")])
    assert not plan.links[0].clear and "collides" in plan.links[0].blocked and "wall" in plan.links[0].blocked
    with pytest.raises(JobError, match="blocked"):
        write_program(plan, "urscript")


def test_the_order_of_six_paths_is_the_brute_force_optimum():
    rng = np.random.default_rng(7)
    n = 6
    starts = rng.uniform(-2, 2, (n, 2, 6))
    ends = rng.uniform(-2, 2, (n, 2, 6))
    vmax, amax = np.full(6, 2.0), np.full(6, 4.0)

    def move(a, b):
        return joint_move_time(a, b, vmax, amax)

    for home in (None, np.zeros(6)):
        chosen = best_order(starts, ends, move, home)
        from cadpath.job.order import link_costs

        tables = link_costs(starts, ends, home, move)
        best = min(
            order_cost((perm, rev), *tables)
            for perm in itertools.permutations(range(n))
            for rev in itertools.product((False, True), repeat=n)
        )
        assert chosen.exact and chosen.cost == pytest.approx(best, abs=1e-12)
        assert order_cost(chosen, *tables) == pytest.approx(chosen.cost)
        assert sorted(chosen.paths) == list(range(n))


def test_many_paths_take_the_heuristic_and_a_valid_order():
    rng = np.random.default_rng(3)
    n = 14
    starts, ends = rng.uniform(-2, 2, (n, 2, 6)), rng.uniform(-2, 2, (n, 2, 6))

    def move(a, b):
        return joint_move_time(a, b, np.full(6, 2.0), np.full(6, 4.0))

    chosen = best_order(starts, ends, move)
    from cadpath.job.order import link_costs

    tables = link_costs(starts, ends, None, move)
    assert not chosen.exact and sorted(chosen.paths) == list(range(n))
    given = order_cost((tuple(range(n)), (False,) * n), *tables)
    assert chosen.cost == pytest.approx(order_cost(chosen, *tables)) and chosen.cost < given


def test_the_auto_order_on_the_demo_saves_or_keeps(demo):
    plan = plan_job(demo, [JobItem("plate_edge", True), JobItem("seam", True)], home=HOME, order="auto")
    assert plan.chosen_link_time is not None and plan.given_link_time is not None
    assert plan.chosen_link_time <= plan.given_link_time + 1e-9
    assert "saves" in plan.summary()


def test_bad_programs_are_refused_by_name(demo):
    with pytest.raises(JobError, match="no_such_path"):
        plan_job(demo, [JobItem("no_such_path")])
    with pytest.raises(JobError, match="order must be"):
        plan_job(demo, order="fastest")
    plan = plan_job(demo)
    with pytest.raises(JobError, match="written as"):
        write_program(plan, "csv")
    with pytest.raises(JobError, match="name must be"):
        write_program(plan, "urscript", "1 job")


def test_the_command_line_writes_the_program(tmp_path, capsys):
    from cadpath.cli import main

    out = tmp_path / "job.script"
    code = main(
        ["program", str(ROOT / "assets" / "demo" / "project.json"), "--home-deg", "0,-90,90,-90,-90,0", "-o", str(out)]
    )
    assert code == 0 and out.read_text().startswith("def job():")
    said = capsys.readouterr().out
    assert "program: 2 paths, 3 links, cycle time" in said


def test_a_link_through_the_safe_plane_rises_to_its_height(demo):
    from cadpath.project.schema import ProgramDoc, ProgramItemDoc

    doc = demo.doc.model_copy(deep=True)
    doc.program = ProgramDoc(
        items=[ProgramItemDoc(path="seam"), ProgramItemDoc(path="plate_edge", link="plane")], safe_plane=0.25
    )
    plan = plan_job(demo.derive(doc))
    link = plan.links[0]
    assert link.clear and link.strategy == "plane" and len(link.inner) == 2
    np.testing.assert_allclose(demo.robot().fk(link.inner)[:, 2, 3], 0.25, atol=1e-6)  # both above-points on the plane
    assert not _dense_sweep_collides(demo, link.waypoints)
    doc.program.safe_plane = None
    with_none = plan_job(demo.derive(doc))
    assert not with_none.links[0].clear and "no safe plane" in with_none.links[0].blocked
