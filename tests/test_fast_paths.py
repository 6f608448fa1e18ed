"""The faster code paths give the results of the plain ones they replace: discretizing in place,
the contact loop in plain floats, the scalar Fuzzy inference, exporters formatting from Python
floats, the streamed JSON table. Each reference below is the earlier code path, written out."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath import ArcSegment, LinearSegment, NagataSegment, Path
from cadpath.control.contact import ContactSettings, Gains, simulate, surface_height
from cadpath.control.fuzzy import PI, FuzzyPI, infer
from cadpath.export.job import ExportJob
from cadpath.export.rotations import euler_zyx_deg
from cadpath.export.tables import table_csv, table_json
from cadpath.path.orientation import poses_from
from cadpath.path.targets import orient

# the modules (the package exports functions of the same names)
krl, rapid, urscript = (importlib.import_module(f"cadpath.export.{m}") for m in ("krl", "rapid", "urscript"))


def _old_discretize(path: Path):
    """The earlier Path.discretize: per-segment arrays, concatenated at the end."""
    positions, quats, s_all, seg_ids, chords = [], [], [], [], []
    offset = 0.0
    for i, seg in enumerate(path.segments):
        sample = seg.sample()
        q = orient(seg.orientations, sample.key_s, sample.s)
        first = 0 if i == 0 else 1
        positions.append(sample.positions[first:])
        quats.append(q[first:])
        s_all.append(offset + sample.s[first:])
        seg_ids.append(np.full(len(sample.s) - first, i, dtype=np.int64))
        chords.append(sample.chord_error)
        offset += float(sample.s[-1])
    poses = poses_from(np.concatenate(positions), np.concatenate(quats))
    return poses, np.concatenate(s_all), np.concatenate(seg_ids), np.concatenate(chords)


def _random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _random_path(seed: int, n: int) -> Path:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.3, 0.3, 3)
    segs = []
    for _ in range(n):
        kind = rng.integers(3)
        step = float(rng.uniform(0.002, 0.02))
        d1, d2 = rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.05
        if kind == 0:
            segs.append(LinearSegment([p, p + d1], orientations=[_random_quat(rng), _random_quat(rng)], step=step))
            p = p + d1
        else:
            mid, end = p + d1, p + d1 + d2
            if np.linalg.norm(np.cross(d1, d1 + d2)) < 1e-4 * np.linalg.norm(d1) * np.linalg.norm(d1 + d2):
                continue
            cls = ArcSegment if kind == 1 else NagataSegment
            quats = [_random_quat(rng) for _ in range(3)]
            try:
                seg = cls([p, mid, end], orientations=quats, step=step)
                seg.sample()
            except ValueError:
                continue
            segs.append(seg)
            p = end
    if not segs:
        segs.append(LinearSegment([p, p + 0.1], step=0.01))
    return Path(segs)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 8))
def test_discretizing_in_place_gives_the_same_targets(seed, n):
    path = _random_path(seed, n)
    new = path.discretize(process=False)
    poses, s, seg, chord = _old_discretize(path)
    np.testing.assert_array_equal(new.poses, poses)  # the same operations: the same bits
    np.testing.assert_array_equal(new.s, s)
    np.testing.assert_array_equal(new.segment, seg)
    np.testing.assert_array_equal(new.chord, chord)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 8))
def test_joining_each_segments_kept_piece_gives_the_paths_targets(seed, n):
    """What a project keeps per segment (its oriented piece), joined, is the path's discretization
    to the bit."""
    from cadpath.path.targets import join_pieces, piece_of

    path = _random_path(seed, n)
    new = join_pieces([piece_of(seg) for seg in path.segments])
    old = path.discretize(process=False)
    for a, b in ((new.poses, old.poses), (new.s, old.s), (new.segment, old.segment), (new.chord, old.chord)):
        np.testing.assert_array_equal(a, b)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000))
def test_poses_written_in_one_compiled_pass_are_the_blockwise_ones(seed):
    from cadpath.path import orientation

    rng = np.random.default_rng(seed)
    n = orientation.COMPILED_FROM + int(rng.integers(0, 5000))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.uniform(-1, 1, (n, 3))
    compiled = orientation.poses_from(p, q)
    saved = orientation.COMPILED_FROM
    orientation.COMPILED_FROM = 10**12
    try:
        blockwise = orientation.poses_from(p, q)
    finally:
        orientation.COMPILED_FROM = saved
    np.testing.assert_array_equal(compiled, blockwise)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_poses_slerped_and_written_in_one_compiled_pass_are_the_blockwise_ones(seed, nearly_same):
    """The compiled Slerp-and-matrix pass (from COMPILED_FROM targets on) gives the numbers of
    orient + poses_from in blocks, to the bit; also for key orientations a hair apart (the
    normalised linear branch)."""
    from cadpath.path import orientation

    rng = np.random.default_rng(seed)
    quats = [_random_quat(rng) for _ in range(3)]
    if nearly_same:
        quats[1] = quats[0] + 1e-9 * rng.normal(size=4)
        quats[1] /= np.linalg.norm(quats[1])
    a, mid, b = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.2, 0.0]), np.array([0.6, 0.0, 0.1])
    path = Path([ArcSegment([a, mid, b], orientations=quats, step=float(rng.uniform(5e-6, 8e-6)))])
    compiled = path.discretize(process=False)
    assert len(compiled) > orientation.COMPILED_FROM
    saved = orientation.COMPILED_FROM
    orientation.COMPILED_FROM = 10**12
    try:
        blockwise = path.discretize(process=False)
    finally:
        orientation.COMPILED_FROM = saved
    np.testing.assert_array_equal(compiled.poses, blockwise.poses)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["paper", "uniform"]))
def test_long_arcs_and_nagata_curves_are_sampled_as_by_the_array_form(seed, spacing):
    """Line points (eq. 5), circle points (eq. 10), Nagata points (eq. 16) and arc lengths in one
    compiled pass from FROM targets on: the array form's numbers."""
    from cadpath import compiled
    from cadpath.path import arc, linear, nagata

    rng = np.random.default_rng(seed)
    bend = float(rng.uniform(0.02, 0.1))
    points = [[0.0, 0.0, 0.0], [0.2, bend, 0.01], [0.4, 0.0, 0.0]]
    step = float(rng.uniform(2e-6, 3e-6))  # each Nagata phase over FROM targets
    for seg in (
        LinearSegment([points[0], points[2]], step=step, spacing=spacing),
        ArcSegment(points, step=step, spacing=spacing),
        NagataSegment(points, step=step, spacing=spacing),
    ):
        fast = seg.sample()
        assert len(fast.s) > compiled.FROM
        arc.COMPILED_FROM = nagata.COMPILED_FROM = linear.COMPILED_FROM = 10**12
        try:
            plain = seg.sample()
        finally:
            arc.COMPILED_FROM = nagata.COMPILED_FROM = linear.COMPILED_FROM = compiled.FROM
        np.testing.assert_array_equal(fast.positions, plain.positions)
        np.testing.assert_array_equal(fast.s, plain.s)
        np.testing.assert_array_equal(fast.chord_error, plain.chord_error)


def test_a_long_segment_is_oriented_in_blocks_with_the_same_result():
    seg = ArcSegment(
        [[0.0, 0.0, 0.0], [0.3, 0.3, 0.0], [0.6, 0.0, 0.1]],
        orientations=[_random_quat(np.random.default_rng(k)) for k in range(3)],
        step=3e-6,  # some 200,000 targets: several orientation blocks
    )
    path = Path([LinearSegment([[-0.1, 0.0, 0.0], [0.0, 0.0, 0.0]], step=1e-5), seg])
    new = path.discretize(process=False)
    assert len(new) > 150_000
    np.testing.assert_array_equal(new.poses, _old_discretize(path)[0])


def _old_simulate_forces(length, controller, st_, g):
    """The earlier contact loop, numpy scalars included (alpha from np.exp)."""
    m = int(np.ceil(length / (st_.speed * st_.period))) + 1
    t = np.arange(m, dtype=np.float64) * st_.period
    s = np.minimum(t * st_.speed, length)
    h = surface_height(s, st_)
    noise = np.random.default_rng(st_.seed + 1_000_003).normal(0.0, st_.noise, m) if st_.noise > 0 else np.zeros(m)
    ctrl = None
    if controller == "fuzzy-pi":
        ctrl = FuzzyPI(g.k_p, g.k_i, g.k_x, g.rules, g.method, -st_.correction_limit, st_.correction_limit)
    elif controller == "pi":
        ctrl = PI(g.k_p, g.k_i, g.k_x, -st_.correction_limit, st_.correction_limit)
    preload = st_.force_setpoint / st_.stiffness
    alpha = 1.0 - np.exp(-st_.period / st_.lag)
    k, c, fd, dt = st_.stiffness, st_.damping, st_.force_setpoint, st_.period
    f_true, f_meas, u_log = np.zeros(m), np.zeros(m), np.zeros(m)
    x, u = preload, 0.0
    delta_prev = x + h[0]
    in_stop = False
    hl, nl = h.tolist(), noise.tolist()
    for i in range(m):
        if in_stop:
            if k * (preload + hl[i]) < st_.restart_force:
                in_stop = False
                x, u = preload, 0.0
                if ctrl is not None:
                    ctrl.reset(0.0)
                delta_prev = x + hl[i]
            continue
        x += alpha * (preload + u - x)
        delta = x + hl[i]
        f = k * delta + c * (delta - delta_prev) / dt if delta > 0 else 0.0
        f = f if f > 0.0 else 0.0
        delta_prev = delta
        f_true[i] = f
        fm = f + nl[i]
        f_meas[i] = fm
        if f > st_.max_force:
            in_stop = True
            u_log[i] = u
            continue
        if ctrl is not None:
            u = ctrl.step(fd, fm)
        u_log[i] = u
    return f_true, f_meas, u_log


@pytest.mark.parametrize("controller", ["none", "pi", "fuzzy-pi"])
@pytest.mark.parametrize("seed", [0, 7])
def test_the_contact_loop_in_plain_floats_traces_the_same_run(controller, seed):
    settings_ = ContactSettings(seed=seed, max_force=14.0, restart_force=9.0, roughness=0.0006)  # with safety stops
    gains = Gains()
    run = simulate(0.05, controller, settings_, gains)
    f_true, f_meas, u_log = _old_simulate_forces(0.05, controller, settings_, gains)
    np.testing.assert_array_equal(run.force_true, f_true)
    np.testing.assert_array_equal(run.force, f_meas)
    np.testing.assert_array_equal(run.u, u_log)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-1.5, 1.5, allow_nan=False),
    st.floats(-1.5, 1.5, allow_nan=False),
    st.sampled_from(["max-min", "sum-product"]),
    st.sampled_from(["paper", "macvicar-whelan"]),
)
def test_scalar_inference_matches_the_array_path(e, de, method, rules):
    scalar = infer(e, de, rules, method=method)
    array = infer(np.array([e]), np.array([de]), rules, method=method)[0]
    assert isinstance(scalar, float) and scalar == pytest.approx(array, abs=1e-12)


def test_scalar_inference_refuses_what_the_array_path_refuses():
    with pytest.raises(ValueError, match="e and de must be finite"):
        infer(float("nan"), 0.0)
    with pytest.raises(ValueError, match="method must be one of"):
        infer(0.1, 0.2, method="mean")


def _job(n=40, seed=3):
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (n, 1, 1))
    from scipy.spatial.transform import Rotation

    poses[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    poses[:, :3, 3] = rng.uniform(-0.6, 0.6, (n, 3))
    poses[0, :3, 3] = [-0.0, 1e-12, 123.456789]  # negative zero, tiny and large numbers
    return ExportJob("p", poses, "wobj1", s=np.cumsum(rng.uniform(0, 0.01, n)), segment=np.arange(n) // 7)


def _old_csv_rows(job):
    from cadpath.export.rotations import convert

    pos, rot = job.positions * 1000.0, convert(job.poses[:, :3, :3], "euler_zyx")
    out = []
    for i in range(len(pos)):
        vals = ",".join(f"{v:.9f}" for v in (job.s[i] * 1000.0, *pos[i], *rot[i]))
        out.append(f"{i},{int(job.segment[i])},{vals}")
    return out


def test_exporters_format_the_same_bytes_from_python_floats():
    job = _job()
    rows = [ln for ln in table_csv(job, units="mm", rotation="euler_zyx").splitlines() if ln[:1].isdigit()]
    assert rows == _old_csv_rows(job)
    poses = job.poses

    def old_frame(pose):  # the earlier KRL frame: one pose at a time, numpy scalars
        a, b, c = euler_zyx_deg(pose[None, :3, :3])[0]
        x, y, z = pose[:3, 3] * 1000.0
        return f"{{X {x:.6f},Y {y:.6f},Z {z:.6f},A {a:.9f},B {b:.9f},C {c:.9f}}}"

    assert krl._frames(poses) == [old_frame(p) for p in poses]
    values = poses[:, :3, 3].reshape(-1)
    assert urscript._pose(values) == "p[" + ", ".join(f"{v:.{urscript._DIGITS}f}" for v in values) + "]"
    assert rapid._vec(values) == "[" + ",".join(f"{v:.6f}" for v in values) + "]"


def test_the_json_table_streams_rows_and_parses_to_the_same_document():
    job = _job()
    text = table_json(job, units="mm")
    doc = json.loads(text)
    assert doc["format"] == "cadpath-targets" and doc["frame"] == "wobj1" and len(doc["targets"]) == len(job.poses)
    np.testing.assert_array_equal([t["position"] for t in doc["targets"]], job.positions * 1000.0)
    assert [t["index"] for t in doc["targets"]] == list(range(len(job.poses)))
    assert text.count("\n") < 60 + len(job.poses)  # a line a target, not one a number
    rows = [ln.strip().rstrip(",") for ln in text.splitlines() if ln.strip().startswith('{"index"')]
    assert rows == [json.dumps(t) for t in doc["targets"]]  # each row as json.dumps writes it
    one = json.loads(table_json(_job(n=1)))
    assert len(one["targets"]) == 1 and one["targets"][0]["index"] == 0


def _old_run(chooser, q_start):
    """The earlier chooser's run: each branch run unwrapped in one pass."""
    from cadpath.reach.check import _nearest_within
    from cadpath.robot import ur_ik

    self = chooser
    n = len(self.q)
    lower, upper = self.robot.lower, self.robot.upper
    out = np.zeros((n, 6))
    branch = np.full(n, -1, dtype=np.int64)
    prev, cur, i = q_start, -1, 0
    while i < n:
        if cur < 0 or not self.valid[i, cur]:
            cur = self._pick(i, prev)
        if cur < 0:
            out[i] = prev if prev is not None else 0.0
            i += 1
            continue
        j = self._first_invalid(i, cur)
        run = self.q[i:j, cur]
        start = run[0] if prev is None else _nearest_within(run[0], prev, lower, upper)
        diffs = ur_ik.wrap(np.diff(run, axis=0))
        qrun = start + np.concatenate([np.zeros((1, 6)), np.cumsum(diffs, axis=0)])
        big = np.flatnonzero(np.max(np.abs(diffs), axis=1) > self.options.max_joint_step)
        switch = -1
        if big.size:
            t = i + int(big[0]) + 1
            other = self._pick(t, qrun[t - i - 1], exclude=cur)
            if other >= 0 and np.max(np.abs(ur_ik.wrap(self.q[t, other] - qrun[t - i - 1]))) < np.max(
                np.abs(diffs[big[0]])
            ):
                j, switch = t, other
        out[i:j] = qrun[: j - i]
        branch[i:j] = cur
        prev = out[j - 1]
        i = j
        if switch >= 0:
            cur = switch
    return out, branch


@pytest.fixture(scope="module")
def ur5():
    from cadpath.robot import load_robot

    return load_robot("ur5")


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([None, {"elbow": 1}, {"wrist": -1}]))
def test_the_blockwise_chooser_and_ik_give_the_earlier_verdicts(ur5, seed, config):
    from scipy.spatial.transform import Rotation

    import cadpath.reach.check as check
    import cadpath.robot.robot as robot_module
    from cadpath.reach import check_reachability
    from cadpath.reach.check import _Chooser, allowed_branches
    from cadpath.reach.report import ReachOptions

    rng = np.random.default_rng(seed)
    n = 3000
    # a wandering tool path: mostly reachable, with jumps, wrist flips and some out of reach
    pos = np.cumsum(rng.normal(0, 0.004, (n, 3)), axis=0) + [0.4, 0.0, 0.3]
    pos[rng.integers(0, n, 20)] = [1.5, 0.0, 0.2]
    rot = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.03, (n, 3)), axis=0)) * Rotation.from_euler(
        "x", 180, degrees=True
    )
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3], poses[:, :3, 3] = rot.as_matrix(), pos
    sol = ur5.solve_ik(poses)
    valid = sol.valid & allowed_branches(config)
    old_q, old_branch = _old_run(_Chooser(sol.q, valid, ur5, ReachOptions()), None)
    new_q, new_branch = _Chooser(sol.q, valid, ur5, ReachOptions()).run(None)
    np.testing.assert_array_equal(new_branch, old_branch)
    np.testing.assert_array_equal(new_q, old_q)
    # small blocks everywhere: the same report
    whole = check_reachability(ur5, poses, collisions=False, config=config)
    keep = check._RUN_BLOCK, robot_module._IK_BLOCK, robot_module._MIN_CHUNK
    check._RUN_BLOCK, robot_module._IK_BLOCK, robot_module._MIN_CHUNK = 7, 100, 50
    try:
        small = check_reachability(ur5, poses, collisions=False, config=config)
    finally:
        check._RUN_BLOCK, robot_module._IK_BLOCK, robot_module._MIN_CHUNK = keep
    np.testing.assert_array_equal(small.q, whole.q)
    assert list(small.reason) == list(whole.reason) and list(small.detail) == list(whole.detail)
    assert 0 < whole.ok.mean() < 1
