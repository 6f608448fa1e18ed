"""Batch studies (cadpath.batch) on a local Dask cluster of 2 workers: the example study's 12
variants give the single commands' answers item by item, a killed run resumes without redoing
finished items, a broken variant is reported while the rest complete, the distributed base
search equals the in-process one, and bad studies or schedulers are refused by name."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadpath.batch import StudyError, read_study, run_study
from cadpath.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "study"


@pytest.fixture(scope="module")
def client():
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.worker.daemon": False})
    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        silence_logs=40,
    )
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _study(tmp_path: Path, rows: str, steps=("reach", "timing", "export")) -> Path:
    folder = tmp_path / "study"
    folder.mkdir(exist_ok=True)
    (folder / "variants.csv").write_text(rows)
    (folder / "study.json").write_text(
        json.dumps(
            {
                "name": "test",
                "project": str(ROOT / "assets" / "demo" / "project.json"),
                "variants": "variants.csv",
                "steps": list(steps),
                "formats": ["urscript"],
            }
        )
    )
    return folder / "study.json"


def test_twelve_variants_on_two_workers_give_the_single_commands_answers(client, tmp_path, capsys):
    from cadpath.project import Project
    from cadpath.reach import check_reachability
    from cadpath.timing import JointMoves, cycle_time

    study = read_study(EXAMPLE / "study.json")
    assert len(study.items) == 12
    run = run_study(study, tmp_path / "out", client=client)
    assert not run.failed and len(run.computed) == 12
    demo = Project.open(ROOT / "assets" / "demo" / "project.json")
    for result, item in zip(run.results, study.items, strict=True):
        folder = tmp_path / "out" / "items" / item.name
        saved = folder / "project.json"
        project_file = saved if item.variant else ROOT / "assets" / "demo" / "project.json"
        project = Project.open(project_file)
        robot = project.robot()
        checker = project.checker()[1]
        speed = float(item.variant.get("speed_mm_s") or 50) / 1e3
        for name in ("seam", "plate_edge"):
            targets = project.targets(name)
            report = check_reachability(robot, targets, cell=checker)
            assert result["paths"][name]["reachable"] == int(report.ok.sum())
            cycle = cycle_time(
                robot, targets, speed=speed, accel=0.5, approach=0.02, report=report,
                joint_moves=JointMoves("urscript", 0.5, robot.spec.max_tcp_speed),
            )  # fmt: skip
            assert result["paths"][name]["cycle_s"] == pytest.approx(cycle.total, rel=1e-9)
            # the program is the one `cadpath export` writes for the saved variant, byte for byte
            single = tmp_path / f"{item.name}-{name}.script"
            args = ["export", str(project_file), "--format", "urscript", "--path", name, "-o", str(single)]
            assert main([*args, "--speed-mm-s", str(speed * 1e3)]) == 0
            assert (folder / f"{name}.script").read_text() == single.read_text()
        # the variant is what its row says: the part moved by its offset, with its seam
        if item.variant.get("part_dx_mm") and not item.variant.get("base_dy_mm"):
            moved = project.targets("seam").positions - demo.targets("seam").positions
            np.testing.assert_allclose(moved, [[float(item.variant["part_dx_mm"]) / 1e3, 0, 0]] * len(moved), atol=1e-9)
            np.testing.assert_allclose(project.targets("plate_edge").positions, demo.targets("plate_edge").positions)
        if item.variant.get("tool_mm"):
            assert robot.tcp[2, 3] == pytest.approx(float(item.variant["tool_mm"]) / 1e3)
    # `cadpath time` says the same cycle time for an item
    capsys.readouterr()
    assert main(["time", str(tmp_path / "out" / "items" / "part+x20" / "project.json"), "--path", "seam"]) == 0
    said = capsys.readouterr().out
    want = run.results[1]["paths"]["seam"]["cycle_s"]
    assert f"cycle time {want:.3f} s" in said
    html = (tmp_path / "out" / "report.html").read_text()
    assert html.count("<tr class=") == 12 and "<svg" in html and "sort" in html
    rows = (tmp_path / "out" / "report.csv").read_text().splitlines()
    assert rows[0].startswith("name,status") and len(rows) == 13
    # a rerun does nothing: every item from the cache, the same figures
    again = run_study(study, tmp_path / "out", client=client)
    assert again.computed == () and [r["cycle_s"] for r in again.results] == [r["cycle_s"] for r in run.results]


def test_a_broken_variant_is_reported_and_the_rest_complete(client, tmp_path):
    rows = "name,part,part_dx_mm,robot\nfine,,,\nno-such-arm,,,ur42\nfar-away,workpiece,2000,\n"
    run = run_study(read_study(_study(tmp_path, rows)), tmp_path / "out", client=client)
    by = {r["name"]: r for r in run.results}
    assert by["fine"]["status"] == "ok" and by["fine"]["reachable_share"] == 1.0
    assert by["no-such-arm"]["status"] == "error" and "ur42" in by["no-such-arm"]["error"]
    assert "robot must be one of" in by["no-such-arm"]["error"]
    far = by["far-away"]  # out of reach: reported as such, not a crash
    assert far["status"] == "ok" and far["paths"]["seam"]["reachable"] == 0 and far["worst_reason"]
    assert far["reachable_share"] < 0.7  # the plate's edge did not move
    assert "timing_error" in far["paths"]["seam"]
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert [i["status"] for i in report["items"]] == ["ok", "error", "ok"]
    assert "ur42" in (tmp_path / "out" / "report.html").read_text()
    # the failure is not cached: fixed, it runs again; the others come from the cache
    again = run_study(read_study(_study(tmp_path, rows.replace("ur42", "ur10"))), tmp_path / "out", client=client)
    assert again.computed == ("no-such-arm",) and not again.failed


def test_a_killed_run_resumes_without_redoing_finished_items(tmp_path):
    rows = "name,part,part_dx_mm\n" + "".join(f"v{k},workpiece,{k}\n" for k in range(5))
    study = _study(tmp_path, rows, steps=("reach", "timing"))
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cadpath", "batch", str(study), "--out", str(out), "--workers", "1"],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        from .browser import wait_for

        def finished_two() -> bool:
            return (out / "cache").is_dir() and len(list((out / "cache").glob("*.json"))) >= 2

        wait_for(finished_two, what="two finished items")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finished = {json.loads(p.read_text())["name"] for p in (out / "cache").glob("*.json")}
    assert 2 <= len(finished) < 5  # killed part-way
    resumed = run_study(read_study(study), out, workers=1)
    assert set(resumed.computed) == {f"v{k}" for k in range(5)} - finished
    assert not resumed.failed and len(resumed.results) == 5


def test_the_distributed_base_search_equals_the_in_process_one(client):
    from cadpath.batch.items import placement_chunk
    from cadpath.optimize import optimize_base
    from cadpath.project import Project

    project_file = str(ROOT / "assets" / "demo" / "project.json")
    project = Project.open(project_file)
    robot = project.robot()
    paths = [project.targets(n) for n in ("seam", "plate_edge")]
    z = float(robot.base[2, 3])

    def on_cluster(where):
        chunks = [where[k : k + 5] for k in range(0, len(where), 5)]
        futures = [client.submit(placement_chunk, project_file, "{}", None, z, c, pure=False) for c in chunks]
        return [s for part in client.gather(futures) for s in part]

    kw = {"x": (-0.1, 0.2), "y": (-0.2, 0.1), "yaw_deg": (-90, 90), "grid": 4, "yaw_steps": 4, "collisions": False}
    here = optimize_base(robot, paths, **kw)
    there = optimize_base(robot, paths, score_many=on_cluster, **kw)
    assert (there.x, there.y, there.yaw_deg, there.evaluated) == (here.x, here.y, here.yaw_deg, here.evaluated)
    assert there.fraction == here.fraction
    np.testing.assert_array_equal(there.heat, here.heat)


def test_a_study_with_a_base_search_splits_it_over_the_cluster(client, tmp_path):
    rows = "name,base_dx_mm\nnear,0\n"
    path = _study(tmp_path, rows, steps=("optimize_base",))
    data = json.loads(path.read_text())
    data.update(base_grid=3, base_yaw_steps=3)
    path.write_text(json.dumps(data))
    run = run_study(read_study(path), tmp_path / "out", client=client)
    base = run.results[0]["base"]
    assert not run.failed and base["evaluated"] >= 27 and 0.0 <= base["fraction"] <= 1.0


def test_an_unreachable_scheduler_is_named(tmp_path):
    study = read_study(_study(tmp_path, "name\nonly\n", steps=("reach",)))
    with pytest.raises(StudyError, match=r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:9'"):
        run_study(study, tmp_path / "out", scheduler="tcp://127.0.0.1:9", timeout=2.0)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"steps": ["reach", "fly"]}, "steps must be some of"),
        ({"formats": ["gcode"]}, "formats must be some of"),
        ({"speed_mm_s": "fast"}, "speed_mm_s must be a number"),
        ({"colour": "red"}, "unknown settings colour"),
        ({"projects": ["a.json"]}, "either project"),
    ],
)
def test_a_bad_study_is_refused_by_name(tmp_path, change, message):
    path = _study(tmp_path, "name\nonly\n")
    data = json.loads(path.read_text())
    data.update(change)
    path.write_text(json.dumps(data))
    with pytest.raises(StudyError, match=message):
        read_study(path)


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("name,colour\na,red\n", "unknown: colour"),
        ("name\na\na\n", "a name of its own"),
        ("part\nworkpiece\n", "no name column"),
    ],
)
def test_a_bad_variants_table_is_refused_by_name(tmp_path, rows, message):
    with pytest.raises(StudyError, match=message):
        read_study(_study(tmp_path, rows))


def test_the_example_study_is_valid_and_copies(tmp_path):
    shutil.copytree(EXAMPLE, tmp_path / "study")
    study = read_study(EXAMPLE / "study.json")
    assert [i.name for i in study.items][:3] == ["as-designed", "part+x20", "part-x20"]
