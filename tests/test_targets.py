import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cadpath import ArcSegment, GeometryError, LinearSegment, NagataSegment, Path, Targets
from cadpath.demo import demo_path

DOWN = (0.0, 1.0, 0.0, 0.0)


def quat_about_z(angle):
    return (np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2))


def test_path_discretize_joins_without_duplicates():
    a, b, c = [0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]
    path = Path([LinearSegment([a, b], step=0.01), LinearSegment([b, c], step=0.01)])
    t = path.discretize()
    assert isinstance(t, Targets)
    assert len(t) == 21
    np.testing.assert_allclose(t.s, np.arange(21) * 0.01, atol=1e-15)
    np.testing.assert_array_equal(t.segment, [0] * 11 + [1] * 10)
    assert np.all(np.linalg.norm(np.diff(t.positions, axis=0), axis=1) > 0.009)
    assert not t.poses.flags.writeable


def test_orientation_follows_arc_length_fraction():
    # a 90 degree tool rotation about z over a linear segment: angle proportional to distance
    seg = LinearSegment([[0, 0, 0], [0.3, 0, 0]], orientations=[quat_about_z(0), quat_about_z(np.pi / 2)], step=0.0125)
    t = Path([seg]).discretize()
    yaw = Rotation.from_matrix(t.poses[:, :3, :3]).as_euler("zyx")[:, 0]
    np.testing.assert_allclose(yaw, t.s / 0.3 * np.pi / 2, atol=1e-12)


def test_arc_orientation_hits_key_orientation_at_p2():
    q_mid = quat_about_z(1.0)
    seg = ArcSegment(
        [[1, 0, 0], [0, 1, 0], [-1, 0, 0]], orientations=[quat_about_z(0), q_mid, quat_about_z(0)], step=np.pi / 8
    )
    t = Path([seg]).discretize()
    mid = np.argmin(np.linalg.norm(t.positions - [0, 1, 0], axis=1))
    np.testing.assert_allclose(t.quaternions[mid], q_mid, atol=1e-12)
    np.testing.assert_allclose(t.positions[mid], [0, 1, 0], atol=1e-15)


def test_demo_path_all_kinds():
    path = demo_path()
    t = path.discretize()
    assert [s.kind for s in path.segments] == ["linear", "arc", "nagata", "nagata"]
    np.testing.assert_allclose(np.linalg.det(t.poses[:, :3, :3]), 1.0, atol=1e-12)
    assert np.all(np.diff(t.s) > 0)
    assert t.steps.max() < 0.0051


def test_path_continuity_error():
    with pytest.raises(GeometryError, match=r"segment 0 ends at .* but segment 1 starts at .* \(0.001 m apart\)"):
        Path([LinearSegment([[0, 0, 0], [1, 0, 0]]), LinearSegment([[1.001, 0, 0], [2, 0, 0]])])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Path([]), "has no segments"),
        (lambda: LinearSegment([[0, 0, 0]]), "linear segment takes 2 key points, got 1"),
        (lambda: ArcSegment([[0, 0, 0], [1, 0, 0]]), "arc segment takes 3 key points, got 2"),
        (lambda: NagataSegment([[0, 0, 0], [1, 0, 0]]), "needs normals"),
        (
            lambda: NagataSegment([[0, 0, 0], [1, 0, 0], [2, 1, 0]], normals=[[0, 0, 1]] * 2),
            "takes its normals from the circle",
        ),
        (lambda: LinearSegment([[0, 0, 0], [1, 0, 0]], orientations=[DOWN] * 3), "takes 1 or 2 orientations, got 3"),
        (lambda: LinearSegment([[0, 0, 0], [1, 0, 0]], orientations=[2, 0, 0, 0]), "unit quaternions"),
        (lambda: LinearSegment([[0, 0, 0], [1, 0, 0]], step=0), "step must be"),
        (lambda: Path(["not a segment"]), "item 0 is str, not a segment"),
    ],
)
def test_segment_errors(make, message):
    with pytest.raises(GeometryError, match=message):
        make()
