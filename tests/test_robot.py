import numpy as np
import pinocchio as pin
import pytest

from cadpath import GeometryError
from cadpath.robot import ROBOTS, RobotModelError, branch_index, branch_signs, load_robot
from cadpath.robot.models import share_dir

from .helpers import random_rotation


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def random_pose(rng):
    pose = np.eye(4)
    pose[:3, :3] = random_rotation(rng)
    pose[:3, 3] = rng.normal(size=3) * 0.3
    return pose


def angle_diff(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b))))


def test_share_dir_found_from_installed_distribution():
    assert (share_dir() / ROBOTS["ur5"].urdf).is_file()


def test_unknown_robot_lists_known():
    with pytest.raises(RobotModelError, match="unknown robot 'kuka'; known robots: ur3, ur5, ur10"):
        load_robot("kuka")


@pytest.mark.parametrize("name", ["ur3", "ur5", "ur10"])
def test_batched_fk_equals_pinocchio(name):
    rng = np.random.default_rng(1)
    robot = load_robot(name, base=random_pose(rng), tcp=random_pose(rng))
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (200, 6))
    np.testing.assert_allclose(robot.fk(q), robot.fk_pinocchio(q), atol=1e-12)


@pytest.mark.parametrize("name", ["ur3", "ur5", "ur10"])
def test_ik_round_trip_finds_original_configuration(name):
    rng = np.random.default_rng(7)
    robot = load_robot(name, base=random_pose(rng), tcp=random_pose(rng))
    q_true = rng.uniform(robot.lower, robot.upper, (1000, 6))
    poses = robot.fk(q_true)
    q, valid = robot.ik(poses)
    assert q.shape == (1000, 8, 6) and valid.shape == (1000, 8)
    match = np.all(angle_diff(q, q_true[:, None]) < 1e-7, axis=2) & valid
    assert match.any(axis=1).all()
    ok = valid.reshape(-1)
    got = robot.fk(q.reshape(-1, 6)[ok])
    want = np.repeat(poses, 8, axis=0)[ok]
    assert np.max(np.abs(got - want)) < 2e-9
    assert np.all((q >= robot.lower) & (q <= robot.upper))


def test_ik_pinocchio_verification_agrees(ur5):
    rng = np.random.default_rng(3)
    poses = ur5.fk(rng.uniform(-np.pi, np.pi, (40, 6)))
    a, b = ur5.solve_ik(poses), ur5.solve_ik(poses, verify="pinocchio")
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(a.q, b.q)


def test_ik_proves_unreachable(ur5):
    far = np.eye(4)
    far[:3, 3] = [1.5, 0, 0.3]
    axis = np.eye(4)
    axis[:3, :3] = np.diag([1.0, -1.0, -1.0])
    axis[:3, 3] = [0.0, 0.0, 0.5]  # flange pointing down over the base: wrist centre on the base axis
    _, valid = ur5.ik(np.stack([far, axis]))
    assert not valid.any()


def test_manipulability_is_det_of_pinocchio_jacobian(ur5):
    rng = np.random.default_rng(5)
    data = ur5.model.createData()
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        jac = pin.computeFrameJacobian(ur5.model, data, q, ur5.flange_id, pin.LOCAL)
        assert ur5.manipulability(q) == pytest.approx(abs(np.linalg.det(jac)), rel=1e-9, abs=1e-15)


def test_refine_converges_from_nearby(ur5):
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.5, 0.2])
    q_found, converged = ur5.refine(ur5.fk(q), q + 0.05)
    assert converged
    np.testing.assert_allclose(q_found, q, atol=1e-8)


def test_branch_signs_round_trip():
    for b in range(8):
        assert branch_index(*branch_signs(b)) == b


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        (np.full((4, 4), np.nan), "must be finite"),
        (np.diag([2.0, 1, 1, 1]), r"T_world_tool\[0\] is not a rigid pose"),
        (np.diag([-1.0, 1, 1, 1]), r"det R = -1"),
        (np.eye(3), r"T_world_tool must have shape \(4, 4\)"),
    ],
)
def test_bad_poses(ur5, pose, message):
    with pytest.raises(GeometryError, match=message):
        ur5.ik(pose)


def test_bad_base_pose():
    with pytest.raises(GeometryError, match="base"):
        load_robot("ur5", base=np.zeros((4, 4)))


def test_threaded_batches_equal_one_batch(ur5):
    rng = np.random.default_rng(11)
    poses = ur5.fk(rng.uniform(-np.pi, np.pi, (5000, 6)))
    whole = ur5._solve_ik(poses, "batch")
    chunked = ur5.solve_ik(poses)
    np.testing.assert_array_equal(chunked.q, whole.q)
    np.testing.assert_array_equal(chunked.valid, whole.valid)


def test_joint_frames_match_pinocchio():
    import pinocchio as pin

    robot = load_robot("ur10")
    q = np.random.default_rng(3).uniform(-3, 3, (7, 6))
    frames = robot.chain.joint_frames(np.ascontiguousarray(q.T))
    data = robot.model.createData()
    for k in range(len(q)):
        pin.forwardKinematics(robot.model, data, q[k])
        for j, (rot, pos) in enumerate(frames):
            np.testing.assert_allclose(rot[:, :, k], data.oMi[j + 1].rotation, atol=1e-12)
            np.testing.assert_allclose(pos[:, k], data.oMi[j + 1].translation, atol=1e-12)
