import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cadpath.export import ExportError, ExportJob, calibrate, export, formats, split_krl
from cadpath.export.rotations import ROTATIONS, convert, euler_xyz_deg, euler_zyx_deg, matrices, quaternions
from cadpath.export.tables import read_table_csv
from cadpath.path.frames import frame_from_points
from cadpath.project import Project

from .helpers import random_rotation, seeds

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "assets" / "demo" / "project.json"
NUM = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"


def pose(rot, pos):
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, pos
    return t


def random_job(seed, n=25, blend=0.002):
    rng = np.random.default_rng(seed)
    poses = np.stack([pose(random_rotation(rng), rng.uniform(-0.5, 0.5, 3)) for _ in range(n)])
    frame = pose(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))
    tcp = pose(np.eye(3), [0.0, 0.0, 0.12])
    return ExportJob(
        "prog",
        poses,
        "wobj1",
        frame,
        tcp,
        q=rng.uniform(-3, 3, (n, 6)),
        branch=np.zeros(n, dtype=np.int64),
        blend=blend,
    )


def base_poses(job):
    return job.frame @ job.poses


# -- parsers, written from the formats' documentation --------------------------------------------


def parse_urscript(text):
    frame = [float(v) for v in re.search(rf"frame = p\[({NUM}(?:, {NUM}){{5}})\]", text).group(1).split(", ")]
    f = pose(Rotation.from_rotvec(frame[3:]).as_matrix(), frame[:3])
    poses, radii = [], []
    for m in re.finditer(rf"movel\(pose_trans\(frame, p\[([^\]]+)\]\), a=({NUM}), v=({NUM}), r=({NUM})\)", text):
        v = [float(x) for x in m.group(1).split(", ")]
        poses.append(f @ pose(Rotation.from_rotvec(v[3:]).as_matrix(), v[:3]))
        radii.append(float(m.group(4)))
    assert text.rstrip().endswith("prog()")  # the program is called
    return np.array(poses), np.array(radii)


def parse_rapid(text):
    uf = re.search(r"wobjdata wobj1 := \[FALSE,TRUE,\"\",\[\[([^\]]+)\],\[([^\]]+)\]\]", text)
    f = pose(
        Rotation.from_quat([float(v) for v in uf.group(2).split(",")], scalar_first=True).as_matrix(),
        np.array([float(v) for v in uf.group(1).split(",")]) / 1000,
    )
    poses, confs = [], []
    for m in re.finditer(
        r"CONST robtarget p\d+ := \[\[([^\]]+)\],\[([^\]]+)\],\[([^\]]+)\],\[9E9,9E9,9E9,9E9,9E9,9E9\]\];", text
    ):
        q = [float(v) for v in m.group(2).split(",")]
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-8  # w first, w >= 0
        poses.append(
            f
            @ pose(
                Rotation.from_quat(q, scalar_first=True).as_matrix(),
                np.array([float(v) for v in m.group(1).split(",")]) / 1000,
            )
        )
        confs.append([int(v) for v in m.group(3).split(",")])
    zones = {
        m.group(1): float(m.group(2)) / 1000 for m in re.finditer(rf"CONST zonedata (\w+) := \[FALSE,({NUM}),", text)
    }
    moves = re.findall(r"MoveL p(\d+), vcadpath, (\w+), tcadpath \\WObj:=wobj1;", text)
    radii = np.array([zones.get(z, 0.0) for _, z in moves])
    return np.array(poses), radii, confs


def parse_frame(text):
    m = re.search(rf"X ({NUM}),Y ({NUM}),Z ({NUM}),A ({NUM}),B ({NUM}),C ({NUM})", text)
    x, y, z, a, b, c = (float(v) for v in m.groups())
    return pose(Rotation.from_euler("ZYX", [a, b, c], degrees=True).as_matrix(), np.array([x, y, z]) / 1000)


def parse_krl(text):
    src, dat = split_krl(text)
    base = parse_frame(re.search(r"\$BASE = (\{[^}]+\})", src).group(1))
    poses = [base @ parse_frame(m.group(0)) for m in re.finditer(r"DECL E6POS XP\d+=\{[^}]+\}", dat)]
    assert src.startswith("DEF prog()") and src.rstrip().endswith("END") and dat.rstrip().endswith("ENDDAT")
    return np.array(poses)


def assert_poses_close(got, want, pos_tol=1e-6, rot_tol=1e-6):
    assert got.shape == want.shape
    np.testing.assert_allclose(got[:, :3, 3], want[:, :3, 3], atol=pos_tol)
    rel = np.einsum("nji,njk->nik", got[:, :3, :3], want[:, :3, :3])
    angle = np.linalg.norm(Rotation.from_matrix(rel).as_rotvec(), axis=1)
    assert angle.max() < rot_tol


# -- round trips -------------------------------------------------------------------------------------


@given(seeds)
@settings(max_examples=15, deadline=None)
def test_urscript_round_trip(seed):
    job = random_job(seed)
    got, _ = parse_urscript(export(job, "urscript"))
    assert_poses_close(got, base_poses(job), 1e-8, 1e-8)  # printed to 1e-9 m / rad


@given(seeds)
@settings(max_examples=15, deadline=None)
def test_rapid_round_trip(seed):
    job = random_job(seed)
    got, _, confs = parse_rapid(export(job, "rapid"))
    assert_poses_close(got, base_poses(job), 2e-9, 1e-8)  # mm to 6 decimals, quaternions to 9
    assert confs[0][:3] == np.floor(job.q[0][[0, 3, 5]] / (np.pi / 2)).astype(int).tolist()


@given(seeds)
@settings(max_examples=15, deadline=None)
def test_krl_round_trip(seed):
    job = random_job(seed)
    assert_poses_close(parse_krl(export(job, "krl")), base_poses(job), 2e-9, 1e-8)


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("rotation", ROTATIONS)
def test_tables_round_trip(units, rotation):
    job = random_job(3)
    cols = read_table_csv(export(job, "csv", units=units, rotation=rotation))
    scale = 1000.0 if units == "mm" else 1.0
    pos = np.column_stack([cols[f"x_{units}"], cols[f"y_{units}"], cols[f"z_{units}"]]) / scale
    names = [n for n in cols if n not in ("index", "segment", f"s_{units}", f"x_{units}", f"y_{units}", f"z_{units}")]
    rot = matrices(np.column_stack([cols[n] for n in names]), rotation)
    assert_poses_close(np.stack([pose(r, p) for r, p in zip(rot, pos, strict=True)]), job.poses, 1e-9, 1e-8)
    doc = json.loads(export(job, "json", units=units, rotation=rotation))
    assert doc["frame"] == "wobj1" and doc["units"] == units and doc["rotation"] == rotation
    jpos = np.array([t["position"] for t in doc["targets"]]) / scale
    jrot = matrices(np.array([t["orientation"] for t in doc["targets"]]), rotation)
    assert_poses_close(np.stack([pose(r, p) for r, p in zip(jrot, jpos, strict=True)]), job.poses, 1e-12, 1e-9)


# -- conventions -------------------------------------------------------------------------------------


@given(seeds)
def test_euler_angles_match_scipy_and_reproduce_the_rotation(seed):
    rng = np.random.default_rng(seed)
    rot = np.stack([random_rotation(rng) for _ in range(20)])
    zyx = euler_zyx_deg(rot)
    np.testing.assert_allclose(zyx, Rotation.from_matrix(rot).as_euler("ZYX", degrees=True))
    a, b, c = np.radians(zyx).T
    rz = (
        Rotation.from_euler("z", a[:, None]).as_matrix()
        @ Rotation.from_euler("y", b[:, None]).as_matrix()
        @ Rotation.from_euler("x", c[:, None]).as_matrix()
    )
    np.testing.assert_allclose(rz, rot, atol=1e-12)  # R = Rz(A) Ry(B) Rx(C)
    np.testing.assert_allclose(matrices(euler_xyz_deg(rot), "euler_xyz"), rot, atol=1e-12)


@pytest.mark.parametrize("b_deg", [90.0, -90.0, 89.9999999])
@given(st.floats(-180, 180), st.floats(-180, 180))
@settings(max_examples=20)
def test_euler_at_gimbal_lock_still_reproduces_the_rotation(b_deg, a_deg, c_deg):
    rot = Rotation.from_euler("ZYX", [a_deg, b_deg, c_deg], degrees=True).as_matrix()[None]
    np.testing.assert_allclose(matrices(euler_zyx_deg(rot), "euler_zyx"), rot, atol=1e-7)
    rot2 = Rotation.from_euler("xyz", [a_deg, b_deg, c_deg], degrees=True).as_matrix()[None]
    np.testing.assert_allclose(matrices(euler_xyz_deg(rot2), "euler_xyz"), rot2, atol=1e-7)


def test_quaternion_order_and_sign():
    half_turn_x = np.diag([1.0, -1.0, -1.0])[None]
    np.testing.assert_allclose(quaternions(half_turn_x), [[0.0, 1.0, 0.0, 0.0]], atol=1e-15)
    about_z = Rotation.from_euler("z", 90, degrees=True).as_matrix()[None]
    np.testing.assert_allclose(quaternions(about_z), [[np.sqrt(0.5), 0, 0, np.sqrt(0.5)]], atol=1e-15)  # w first
    about_z_neg = Rotation.from_euler("z", 270, degrees=True).as_matrix()[None]
    assert quaternions(about_z_neg)[0, 0] >= 0
    with pytest.raises(ValueError, match="rotation must be one of"):
        convert(about_z, "euler_zxz")


def test_blends_never_overlap_on_a_dense_path():
    rng = np.random.default_rng(1)
    steps = rng.uniform(0.0002, 0.01, 400)
    pts = np.cumsum(np.column_stack([steps, np.zeros(400), np.zeros(400)]), axis=0)
    job = ExportJob("prog", np.stack([pose(np.eye(3), p) for p in pts]), blend=0.005)
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    _, r_ur = parse_urscript(export(job, "urscript"))
    _, r_abb, _ = parse_rapid(export(job, "rapid").replace("wobj1", "wobj1"))
    for r in (r_ur, r_abb):
        assert np.all(r[:-1] + r[1:] <= gaps + 2e-6)
        assert r[0] == 0 and r[-1] == 0 and r.max() <= 0.005
    src, _ = split_krl(export(job, "krl"))
    cdis = [float(v) / 1000 for v in re.findall(rf"\$APO.CDIS = ({NUM})", src)]
    assert max(cdis) <= 0.005 and src.rstrip().splitlines()[-2].strip() == "LIN XP399"  # the last move stops


def test_registry_and_bad_options():
    assert set(formats()) == {"csv", "json", "urscript", "rapid", "krl"}
    job = random_job(0)
    with pytest.raises(ExportError, match="unknown export format 'gcode'; formats: csv, json"):
        export(job, "gcode")
    with pytest.raises(ExportError, match="units must be 'm' or 'mm'"):
        export(job, "csv", units="inch")
    with pytest.raises(ExportError, match="program name must start with a letter"):
        ExportJob("1prog", job.poses)
    with pytest.raises(ExportError, match="speed must be > 0"):
        ExportJob("prog", job.poses, speed=0)


# -- calibration and the project ----------------------------------------------------------------------


@given(seeds)
@settings(max_examples=10, deadline=None)
def test_calibration_moves_every_target_by_the_taught_motion(seed):
    project = Project.open(DEMO)
    rng = np.random.default_rng(seed)
    motion = pose(Rotation.from_rotvec(rng.normal(size=3) * 0.05).as_matrix(), rng.normal(size=3) * 0.02)
    cad = np.array(project.doc.frames[0].points)
    taught_mm = (cad @ motion[:3, :3].T + motion[:3, 3]) * 1000.0  # robot base = world here
    cal = calibrate(cad, taught_mm)
    assert cal.ok and cal.max_error < 1e-9
    cad_job = project.export_job("seam")
    real_job = project.export_job("seam", real_frame=cal.frame)
    got, _ = parse_urscript(export(real_job, "urscript").replace("def seam", "def prog").replace("seam()", "prog()"))
    assert_poses_close(got, motion @ base_poses(cad_job), 1e-8, 1e-8)
    np.testing.assert_allclose(cal.frame, motion @ frame_from_points(*cad), atol=1e-12)


def test_mistyped_taught_point_is_reported():
    cad = np.array([[0.3, -0.12, 0.055], [0.62, -0.12, 0.055], [0.3, 0.08, 0.055]])
    taught = cad * 1000.0
    taught[1, 0] += 10.0  # 10 mm typo in B's x
    cal = calibrate(cad, taught)
    assert not cal.ok and cal.max_error == pytest.approx(0.010, abs=1e-3)
    assert "side AB is off: check for a mistyped or mistaught point" in cal.report()


def test_unreachable_targets_are_refused_unless_forced():
    from cadpath.reach import check_reachability

    project = Project.open(DEMO)
    project.doc.robot.base[0][3] = -0.45  # the far end of the seam is now out of reach
    robot = project.robot()
    report = check_reachability(robot, project.targets("seam"), collisions=False)
    bad = np.flatnonzero(~report.ok)
    assert bad.size
    with pytest.raises(ExportError, match=rf"{bad.size} targets fail the reachability check \(targets {bad[0]}, "):
        project.export_job("seam", report=report)
    job = project.export_job("seam", report=report, force=True)
    for fmt in ("urscript", "rapid", "krl", "csv"):
        assert f"WARNING: exported although targets {bad[0]}," in export(job, fmt)


def test_parse_taught_points():
    from cadpath.export.calibration import parse_taught

    np.testing.assert_array_equal(parse_taught("1,2,3; 4,5,6;7,8,9"), [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    for bad in ("1,2,3;4,5,6", "1,2;3,4;5,6", "a,b,c;1,2,3;4,5,6", "nan,1,2;1,2,3;4,5,6"):
        with pytest.raises(ExportError, match="taught points must be three"):
            parse_taught(bad)
