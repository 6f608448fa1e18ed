"""A corpus of hostile files and documents, made here: each answers with a named error (or, for
the large-but-fair ones, a result) within 10 s, and the foreign readers run within 1 GB."""

from __future__ import annotations

import json
import os
import time
import tracemalloc
from pathlib import Path

import pytest

from cadpath.errors import CadpathError

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "assets" / "demo" / "project.json"
SECONDS = 10.0


def _answer(call):  # type: ignore[no-untyped-def]
    """``(the error's type name and message, or "ok", seconds, peak MB)``: the peak of the Python
    allocations here, or the reader worker's own peak resident memory where one answered."""
    import cadpath.isolation as isolation

    isolation.last_peak_mb = None
    tracemalloc.start()
    t = time.perf_counter()
    try:
        call()
        what = "ok"
    except CadpathError as err:
        what = f"{type(err).__name__}: {err}"
    took = time.perf_counter() - t
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return what, took, max(peak / 2**20, isolation.last_peak_mb or 0.0)


def _step(shape, path):  # type: ignore[no-untyped-def]
    from tests.occ_parts import write_step

    return write_step(shape, path)


def _files(tmp: Path) -> dict[str, tuple[Path, str]]:
    """name -> (file, the expected answer's pattern)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeSphere, BRepPrimAPI_MakeTorus
    from OCP.gp import gp_Pnt

    out: dict[str, tuple[Path, str]] = {}
    plate = (ROOT / "assets" / "demo" / "meshes" / "plate.step").read_text()
    at = plate.index("DATA;") + len("DATA;\n")
    nested = tmp / "nested.step"
    nested.write_text(plate[:at] + "#999999=CARTESIAN_POINT(''," + "(" * 200_000 + ")" * 200_000 + ");\n" + plate[at:])
    out["nested parentheses (STEP)"] = (nested, "crashed \\(signal SIG")
    out["sphere 1 km (STEP)"] = (
        _step(BRepPrimAPI_MakeSphere(1e6).Shape(), tmp / "sphere_1km.step"),
        "(across|from its origin), more than",
    )
    out["torus 200 m (STEP)"] = (
        _step(BRepPrimAPI_MakeTorus(1e5, 2e4).Shape(), tmp / "torus.step"),
        "(across|from its origin), more than",
    )
    out["sphere 5 m (STEP)"] = (_step(BRepPrimAPI_MakeSphere(5e3).Shape(), tmp / "sphere_5m.step"), "ok")
    far = BRepPrimAPI_MakeBox(gp_Pnt(1e30, 0, 0), 10.0, 10.0, 10.0).Shape()
    out["1e30 coordinates (STEP)"] = (_step(far, tmp / "far.step"), "from its origin, more than|not a readable")
    fifo = tmp / "pipe.mtl"
    os.mkfifo(fifo)
    obj = tmp / "fifo.obj"
    obj.write_text("mtllib pipe.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out["OBJ naming a FIFO"] = (obj, "not a regular file")
    buffer = tmp / "pipe.bin"
    os.mkfifo(buffer)
    gltf = tmp / "fifo.gltf"
    gltf.write_text(json.dumps({"asset": {"version": "2.0"}, "buffers": [{"uri": "pipe.bin", "byteLength": 36}]}))
    out["glTF naming a FIFO"] = (gltf, "not a regular file")
    outside = tmp / "outside.gltf"
    outside.write_text(json.dumps({"asset": {"version": "2.0"}, "buffers": [{"uri": "../../etc/passwd"}]}))
    out["glTF naming a file outside"] = (outside, "outside its folder")
    late = tmp / "late.off"
    with late.open("w") as f:
        f.write("OFF\n" + "# padding\n" * 400_000 + "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    out["OFF with a late header"] = (late, "counts must follow its OFF line")
    ply = tmp / "big.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                   "element face 1000000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n")  # fmt: skip
    out["PLY declaring 10^12 faces"] = (ply, "more than the limit")
    stl = tmp / "lies.stl"
    stl.write_bytes(b"\0" * 80 + (10**9).to_bytes(4, "little") + b"\0" * 100)
    out["binary STL declaring 10^9 triangles"] = (stl, "not a readable mesh|empty|degenerate")
    return out


def test_hostile_files_answer_with_named_errors_quickly(tmp_path, capsys):
    from cadpath.cell.meshes import load_mesh

    rows = []
    for name, (path, expected) in _files(tmp_path).items():
        what, took, peak = _answer(lambda path=path: load_mesh(path))
        rows.append((name, what, took, peak))
        import re

        assert re.search(expected, what), (name, what)
        assert took <= SECONDS, (name, took, what)
        assert peak <= 1024, (name, peak)
    with capsys.disabled():
        for name, what, took, peak in rows:
            print(f"\n  {name:<38} {took:6.2f} s  {peak:7.1f} MB  {what[:110]}", end="")
        print()


def test_a_reader_past_its_time_or_memory_is_stopped_by_name(tmp_path, monkeypatch):
    import trimesh

    import cadpath.isolation as isolation
    from cadpath.cell.meshes import load_mesh

    mesh = tmp_path / "sphere.stl"
    trimesh.creation.icosphere(subdivisions=6).export(mesh)
    monkeypatch.setattr(isolation, "READ_SECONDS", 0.05)
    what, took, _ = _answer(lambda: load_mesh(mesh))
    assert "took longer than 0.05 s and was stopped" in what and took < SECONDS
    monkeypatch.setattr(isolation, "READ_SECONDS", 10.0)
    monkeypatch.setattr(isolation, "READ_MEMORY_MB", 200)
    what, took, _ = _answer(lambda: load_mesh(mesh))
    assert what.startswith("IsolationError: sphere.stl:"), what
    assert took < SECONDS


def _doc_with(change):  # type: ignore[no-untyped-def]
    data = json.loads(DEMO.read_text())
    change(data)
    return data


def _edge_seg(data):  # type: ignore[no-untyped-def]
    return next(p for p in data["paths"] if p["name"] == "plate_edge")["segments"][0]


def _many_paths(data):  # type: ignore[no-untyped-def]
    line = {"kind": "linear", "points": [[0.3, 0.0, 0.1], [0.5, 0.0, 0.1]], "step": 2e-7}
    data["paths"] = [{"name": f"p{i}", "segments": [line]} for i in range(6)]


DOCUMENTS = {
    "edge step 1e-7 m": (lambda d: _edge_seg(d).update(step=1e-7), "step must be at least 0.01 mm"),
    "edge tolerance 1e-9 m": (lambda d: _edge_seg(d).update(tolerance=1e-9), "tolerance must be at least 0.001 mm"),
    "six paths of a million targets": (_many_paths, "targets together, more than the limit of 4,000,000"),
    "a line of 1e300 m": (
        lambda d: d["paths"][0]["segments"][0].update(points=[[0, 0, 0], [1e300, 0, 0]]),
        "more than the limit of 2,000,000",
    ),
    "a TCP 1000 km long": (lambda d: d["robot"]["tcp"][2].__setitem__(3, 1e6), "TCP must lie within 2000 mm"),
    "a base 1e9 m away": (lambda d: d["robot"]["base"][0].__setitem__(3, 1e9), "base must lie within 20 m"),
    "a face index of 10^30": (lambda d: _edge_seg(d).update(face=10**30), "is not a face of edge"),
    "an edge index of 10^30": (lambda d: _edge_seg(d).update(edge=10**30), "has edges 0 to"),
}


@pytest.mark.parametrize("name", list(DOCUMENTS))
def test_hostile_documents_answer_with_named_errors_quickly(tmp_path, name):
    import shutil

    from cadpath.project import Project, parse_project

    change, expected = DOCUMENTS[name]
    shutil.copytree(ROOT / "assets" / "demo", tmp_path / "demo")
    data = _doc_with(change)

    def run():  # type: ignore[no-untyped-def]
        project = Project(parse_project(data, "hostile"), tmp_path / "demo")
        for p in project.doc.paths:
            project.targets(p.name)

    what, took, peak = _answer(run)
    assert expected in what, what
    assert took <= SECONDS and peak <= 1024, (took, peak)


def test_a_step_too_fine_for_timing_is_refused_before_the_work(tmp_path):
    import subprocess
    import sys

    data = _doc_with(lambda d: d["paths"][0]["segments"][0].update(step=2e-7))  # 48 mm: some 240,000 targets
    import shutil

    shutil.copytree(ROOT / "assets" / "demo", tmp_path / "demo")
    (tmp_path / "demo" / "fine.json").write_text(json.dumps(data))
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "cadpath", "time", str(tmp_path / "demo" / "fine.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    import re

    assert re.search(r"targets to time: about 240,\d{3}, more than the limit of 200,000", last), last
    assert time.perf_counter() - t < 60
