"""Bad and hostile input: every case ends in a clear error (CLI exit 2, one line), never a traceback,
a hang, a crash or changed files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from cadpath.studio.cli import main

from cadpath.errors import CadpathError

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "assets" / "demo" / "project.json"


def demo_data():
    return json.loads(DEMO.read_text())


def write(tmp_path, data, name="p.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def error_lines(capsys):
    err = capsys.readouterr().err
    return [ln for ln in err.splitlines() if not ln.startswith("cadpath: opening") and ln.strip()]


def _fan(tmp_path, n=2000):
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = np.vstack([[0, 0, 0], np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)]) * 0.1])
    f = np.column_stack([np.zeros(n, int), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n])
    path = tmp_path / "fan.stl"
    trimesh.Trimesh(v, f, process=False).export(path)
    return path


def _project_with_mesh(tmp_path, mesh_name):
    data = demo_data()
    data["cell"] = [{"name": "part", "mesh": mesh_name, "units": "m"}]
    for p in data["paths"]:
        for s in p["segments"]:
            s.pop("orientation", None)
    return write(tmp_path, data)


def cases(tmp_path):
    """(name, argv) of inputs that must be refused with exit 2."""
    out = []
    out.append(("deeply nested JSON", ["reach", str(write(tmp_path, "[" * 100_000 + "]" * 100_000, "deep.json"))]))
    text = DEMO.read_text().replace('"version": 1', '"version": ' + "9" * 5000)
    out.append(("5000-digit integer", ["discretize", str(write(tmp_path, text, "digits.json"))]))
    v0 = demo_data()
    v0["version"] = 0
    v0["paths"] = 5
    out.append(("version 0, paths not a list", ["discretize", str(write(tmp_path, v0, "v0a.json"))]))
    v0b = demo_data()
    v0b["version"] = 0
    v0b["paths"][0]["segments"] = ["x", {"type": "circular", "step_mm": "abc", "points": [[0, 0, 0]] * 3}]
    out.append(("version 0, bad segments", ["discretize", str(write(tmp_path, v0b, "v0b.json"))]))
    loop = tmp_path / "loop.stl"
    os.symlink(loop, loop)
    out.append(("mesh symlink loop", ["reach", str(_project_with_mesh(tmp_path, "loop.stl"))]))
    out.append(("NUL byte in a path", ["discretize", str(tmp_path / "a\x00b.json")]))
    out.append(("negative seed", ["simulate", str(DEMO), "--seed", "-1"]))
    out.append(("a project at /dev/zero", ["discretize", "/dev/zero"]))
    huge = demo_data()
    huge["paths"][0]["segments"][0]["points"][1] = [1e308, -1e308, 1e308]
    out.append(("points at 1e308", ["discretize", str(write(tmp_path, huge, "huge.json"))]))
    degenerate = tmp_path / "flat.stl"
    trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False).export(degenerate)
    out.append(("a mesh of degenerate triangles", ["reach", str(_project_with_mesh(tmp_path, "flat.stl"))]))
    out.append(("studio port 99999", ["studio", str(DEMO), "--port", "99999"]))
    out.append(("tune with no evaluations", ["simulate", str(DEMO), "--tune", "--max-evals", "0"]))
    return out


def test_every_bad_cli_input_ends_in_exit_2_and_one_line(tmp_path, capsys):
    for name, argv in cases(tmp_path):
        try:
            code = main(argv)
        except SystemExit as stop:  # argparse refusals
            code = stop.code
        lines = error_lines(capsys)
        assert code == 2, (name, code, lines)
        assert lines and not any("Traceback" in ln for ln in lines), (name, lines)
        assert len([ln for ln in lines if "error" in ln]) == 1, (name, lines)


def test_tune_shows_progress_and_honours_max_evals(capsys):
    assert main(["simulate", str(DEMO), "--tune", "--max-evals", "3"]) == 0
    err = capsys.readouterr().err
    assert "tuning: evaluation 1 of at most 4" in err and "evaluation 5" not in err


def test_fan_stl_smooths_in_bounded_memory(tmp_path):
    fan = _fan(tmp_path, 2000)
    code = (
        "import numpy as np\n"
        "from cadpath.cell import Cell, Part, load_mesh\n"
        f"c = Cell([Part('fan', load_mesh({str(fan)!r}), np.eye(4))])\n"
        "_, n, _ = c.closest(np.array([[0.01, 0.02, 0.05]]))\n"
        "assert abs(n[0, 2]) > 0.999\n"
        # the process's own high-water mark (ru_maxrss can carry the parent's across exec)
        "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]\n"
        "print(int(hwm.split()[1]) / 1024)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    peak_mb = float(run.stdout.strip())
    assert peak_mb < 300, peak_mb


def test_face_budget_is_checked_before_expansion(tmp_path, monkeypatch):
    from cadpath.cell import meshes

    monkeypatch.setattr(meshes, "MAX_FACES", 1000)
    fan = _fan(tmp_path, 2000)
    with pytest.raises(CadpathError, match="2,000 triangles is more than the limit of 1,000"):
        meshes.load_mesh(fan)
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    for i in range(100):  # 100 instances of one 12-triangle box
        scene.add_geometry(
            box, geom_name="box", node_name=f"n{i}", transform=trimesh.transformations.translation_matrix([i, 0, 0])
        )
    glb = tmp_path / "many.glb"
    scene.export(glb)
    with pytest.raises(CadpathError, match="1,200 triangles"):
        meshes.load_mesh(glb)


def test_nearly_parallel_nagata_normals_are_refused():
    from cadpath.path.nagata import discretize_nagata_normals

    n1 = np.array([0.0, 0.0, 1.0])
    n2 = np.array([1e-5, 0.0, 1.0]) / np.linalg.norm([1e-5, 0.0, 1.0])
    p2 = np.array([0.1, 0.0, 0.0001])
    with pytest.raises(CadpathError, match=r"would bulge .* add a key point"):
        discretize_nagata_normals([0, 0, 0], p2, n1, n2, 0.005)


def test_invert_pose_refuses_a_scaled_matrix():
    from cadpath.path.frames import invert_pose

    with pytest.raises(CadpathError, match="not a rigid pose"):
        invert_pose(np.diag([2.0, 2.0, 2.0, 1.0]))


def test_targets_per_path_are_limited(monkeypatch):
    from cadpath import tolerances
    from cadpath.path.segments import LinearSegment
    from cadpath.path.targets import Path as CPath

    monkeypatch.setattr(tolerances, "MAX_TARGETS_PER_PATH", 500)
    segs = [LinearSegment([[i * 0.1, 0, 0], [(i + 1) * 0.1, 0, 0]], step=0.001) for i in range(10)]
    with pytest.raises(CadpathError, match="more than 500 targets"):
        CPath(segs).discretize()


def test_saves_keep_the_mode_and_refuse_symlinks(tmp_path):
    from cadpath.project import write_atomic, write_files

    target = tmp_path / "out.txt"
    target.write_text("old")
    target.chmod(0o644)
    write_atomic(target, "new")
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o644
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    with pytest.raises(CadpathError, match="symbolic link"):
        write_atomic(link, "x")
    assert target.read_text() == "new"
    with pytest.raises(CadpathError, match="not a regular file"):
        write_files([(tmp_path / "a.src", "a"), (Path("/dev/null"), "b")])
    assert not (tmp_path / "a.src").exists()  # both or neither


def test_library_entry_points_raise_cadpath_errors_for_wrong_types():
    import cadpath

    for call in (
        lambda: cadpath.discretize_linear(None, [0, 0, 1], 0.01),
        lambda: cadpath.discretize_arc("abc", [0, 1, 0], [1, 1, 0], 0.01),
        lambda: cadpath.frame_from_points({}, [1, 0, 0], [0, 1, 0]),
        lambda: cadpath.discretize_linear([0, 0, 0], [0, 0, 1], "fast"),
        lambda: cadpath.invert_pose("pose"),
        lambda: cadpath.Path([1, 2]),
    ):
        with pytest.raises(CadpathError):
            call()
