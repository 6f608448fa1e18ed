import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.cell import Cell, CellError, Part, load_mesh


def placed(mesh, t):
    pose = np.eye(4)
    pose[:3, 3] = t
    return pose


@pytest.fixture(scope="module")
def cell():
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    return Cell([Part("box", box, np.eye(4)), Part("sphere", sphere, placed(sphere, [3.0, 0.0, 0.0]))])


def test_pick_box_face_exact(cell):
    hit = cell.pick([0.2, -0.1, 5.0], [0.0, 0.0, -2.0])
    assert hit.part == "box"
    np.testing.assert_allclose(hit.point, [0.2, -0.1, 0.5], atol=1e-12)
    np.testing.assert_allclose(hit.normal, [0.0, 0.0, 1.0], atol=1e-12)
    assert hit.distance == pytest.approx(4.5)
    assert np.allclose(cell.parts["box"].mesh.face_normals[hit.face], [0, 0, 1])


@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
@settings(max_examples=30, deadline=None)
def test_pick_sphere_point_on_surface_and_normal_radial(cell, y, z):
    hit = cell.pick([6.0, y, z], [-1.0, 0.0, 0.0])
    assert hit.part == "sphere"
    rel = hit.point - [3.0, 0.0, 0.0]
    assert np.linalg.norm(rel) == pytest.approx(0.5, abs=2e-3)  # on the tessellated sphere
    assert hit.normal @ (rel / np.linalg.norm(rel)) > 0.99
    tri = cell.parts["sphere"].mesh.triangles[hit.face] + [3.0, 0.0, 0.0]
    bary = trimesh.triangles.points_to_barycentric(tri[None], hit.point[None])[0]
    assert np.all(bary > -1e-6)  # the hit lies in the reported face (edges within float32 round-off)
    assert abs((hit.point - tri[0]) @ hit.normal) < 1e-12  # exactly on its plane
    np.testing.assert_allclose(hit.point[1:], [y, z], atol=1e-12)  # exactly on the ray


def test_pick_nearest_of_overlapping_parts():
    a = trimesh.creation.box(extents=[1, 1, 1])
    cell = Cell([Part("far", a, placed(a, [0, 0, 0])), Part("near", a, placed(a, [0, 0, 0.6]))])
    hit = cell.pick([0, 0, 10], [0, 0, -1])
    assert hit.part == "near" and hit.point[2] == pytest.approx(1.1)
    hit = cell.pick([0, 0, -10], [0, 0, 1])
    assert hit.part == "far" and hit.point[2] == pytest.approx(-0.5)


def test_pick_miss_and_behind(cell):
    assert cell.pick([0, 10, 0], [0, 1, 0]) is None
    assert cell.pick([0, 0, 5], [0, 0, 1]) is None


def test_pick_zero_direction(cell):
    with pytest.raises(CellError, match="ray_direction must be non-zero"):
        cell.pick([0, 0, 0], [0, 0, 0])


def test_surface_normals_flat_face_exact_and_sphere_smooth(cell):
    closest, normals, names = cell.closest([[0.2, 0.1, 3.0], [3.3, 0.3, 0.4]])
    np.testing.assert_allclose(normals[0], [0, 0, 1], atol=1e-12)  # a sharp-edged face is not smoothed
    np.testing.assert_allclose(closest[0], [0.2, 0.1, 0.5], atol=1e-12)
    radial = (closest[1] - [3, 0, 0]) / np.linalg.norm(closest[1] - [3, 0, 0])
    assert normals[1] @ radial > 0.9999
    assert names == ["box", "sphere"]


def test_stl_in_millimetres_loads_in_metres(tmp_path):
    box = trimesh.creation.box(extents=[100.0, 200.0, 300.0])
    box.export(tmp_path / "box.stl")
    mesh = load_mesh(tmp_path / "box.stl", "mm")
    np.testing.assert_allclose(mesh.extents, [0.1, 0.2, 0.3], atol=1e-9)
    np.testing.assert_allclose(load_mesh(tmp_path / "box.stl", "m").extents, [100, 200, 300])


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb", ".off"])
def test_other_formats(tmp_path, suffix):
    trimesh.creation.box(extents=[1, 2, 3]).export(tmp_path / f"b{suffix}")
    np.testing.assert_allclose(load_mesh(tmp_path / f"b{suffix}").extents, [1, 2, 3], atol=1e-6)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("broken.stl", b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0", "broken.stl"),
        ("empty.stl", b"", "empty.stl"),
        ("notes.txt", b"hello", "unknown mesh type '.txt'"),
        ("part.step", b"ISO-10303-21;", "part.step"),
    ],
)
def test_bad_mesh_files_name_the_file(tmp_path, name, content, message):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(CellError, match=message):
        load_mesh(tmp_path / name)


def test_missing_file_and_bad_units(tmp_path):
    with pytest.raises(CellError, match="no such mesh file"):
        load_mesh(tmp_path / "nope.stl")
    trimesh.creation.box().export(tmp_path / "b.stl")
    with pytest.raises(CellError, match="units must be one of m, mm, cm, in, got 'ft'"):
        load_mesh(tmp_path / "b.stl", "ft")


def test_duplicate_part_name():
    box = trimesh.creation.box()
    with pytest.raises(CellError, match="already in the cell"):
        Cell([Part("a", box, np.eye(4)), Part("a", box, np.eye(4))])
