"""Chord error (the error the robot makes between targets) and tolerance-driven discretization,
against closed forms and a dense, independent evaluation of the Nagata quadratic."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings

from cadpath.errors import GeometryError
from cadpath.path.segments import ArcSegment, LinearSegment, NagataSegment
from cadpath.path.targets import Path

from .helpers import random_arc, seeds


def _segment_distance(points, a, b):
    """Distance of points (M, 3) from the segment a-b (3,)."""
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


@given(seeds)
@settings(max_examples=40, deadline=None)
def test_arc_chord_error_is_the_sagitta_and_the_count_is_the_fewest(seed):
    rng = np.random.default_rng(seed)
    _centre, r, _, p1, p2, p3, angles = random_arc(rng)
    r = float(r)
    sweep = float(angles[2])
    tol = r * rng.uniform(1e-5, 1e-2)
    step = r * sweep / rng.uniform(2, 20)
    seg = ArcSegment([p1, p2, p3], step=step, tolerance=tol)
    sample = seg.sample()
    chords = np.linalg.norm(np.diff(sample.positions, axis=0), axis=1)
    np.testing.assert_allclose(sample.chord_error, r - np.sqrt(r**2 - chords**2 / 4), rtol=1e-6, atol=1e-12)
    assert sample.chord_error.max() <= tol * (1 + 1e-9)
    theta = 2 * math.acos(1 - tol / r)
    fewest = max(math.ceil(sweep / theta - 1e-9), 1)
    n = len(sample.s) - 1
    plain = ArcSegment([p1, p2, p3], step=step).sample()
    if plain.chord_error.max() <= tol:
        assert n == len(plain.s) - 1  # k alone meets it: nothing changes
    else:
        assert n == max(fewest, math.ceil(r * sweep / step - 1e-9))  # the fewest equal steps within both
    assert np.max(np.diff(sample.s)) <= step * (1 + 1e-9)  # k stays the upper bound


def _nagata_dense_errors(seg, positions):
    """Chord error per stretch from 200,001 points of the quadratic, assigned to stretches by the
    targets' positions along the curve (independent of cadpath's closed form)."""
    from cadpath.path.nagata import nagata_coefficient  # the curve (eq. 15, tested on its own)

    p1, p2 = seg.points[0], seg.points[-1]
    d = p2 - p1
    c = nagata_coefficient(p1, p2, *seg.normals)
    eta = np.linspace(0.0, 1.0, 200_001)
    curve = p1 + np.outer(eta, d - c) + np.outer(eta**2, c)
    # the targets lie on the curve: each one's eta is that of its nearest dense point
    idx = np.array([int(np.argmin(np.linalg.norm(curve - p, axis=1))) for p in positions])
    return np.array([_segment_distance(curve[i : j + 1], curve[i], curve[j]).max() for i, j in itertools.pairwise(idx)])


@given(seeds)
@settings(max_examples=15, deadline=None)
def test_nagata_chord_error_matches_a_dense_evaluation(seed):
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0.2, 1.6)
    n1 = np.array([-np.sin(angle / 2), 0.0, np.cos(angle / 2)])
    n2 = np.array([np.sin(angle / 2), rng.uniform(-0.2, 0.2), np.cos(angle / 2)])
    n2 /= np.linalg.norm(n2)
    seg = NagataSegment([[0, 0, 0], [0.1, 0, 0.0]], normals=[n1, n2], step=rng.uniform(0.005, 0.03))
    sample = seg.sample()
    dense = _nagata_dense_errors(seg, sample.positions)
    np.testing.assert_allclose(sample.chord_error, dense, rtol=1e-3, atol=2e-9)


@pytest.mark.parametrize("tol", [1e-4, 2e-5, 5e-6])
def test_nagata_tolerance_bounds_every_chord_and_adapts_to_the_bend(tol):
    normals = [[-0.5, 0.0, math.sqrt(0.75)], [0.17, 0.0, math.sqrt(1 - 0.17**2)]]  # bends more at the start
    seg = NagataSegment([[0, 0, 0], [0.1, 0, 0.0]], normals=normals, step=0.01, spacing="uniform", tolerance=tol)
    sample = seg.sample()
    assert sample.chord_error.max() <= tol * (1 + 1e-9)
    dense = _nagata_dense_errors(seg, sample.positions)
    assert dense.max() <= tol * (1 + 1e-3)
    steps = np.diff(sample.s)
    assert steps.max() <= 0.01 * 1.01  # k still bounds the steps
    # no more targets than a constant eta step sized for the sharpest bend
    from cadpath.path.nagata import NagataCurve

    curve = NagataCurve(np.zeros(3), np.array([0.1, 0, 0]), *(np.array(n) / np.linalg.norm(n) for n in normals))
    sharpest = math.ceil(1 / (2 * math.sqrt(tol / np.linalg.norm(curve.c))))
    assert len(steps) <= max(sharpest, math.ceil(curve.length / 0.01)) + 1
    assert steps[0] < steps[-1]  # shorter where it bends more


def test_a_loose_tolerance_changes_nothing_and_lines_have_no_chord_error():
    pts = [[0, 0, 0], [0.05, 0.03, 0], [0.1, 0, 0]]
    for cls in (ArcSegment, NagataSegment):
        a, b = cls(pts, step=0.005).sample(), cls(pts, step=0.005, tolerance=1.0).sample()
        np.testing.assert_array_equal(a.positions, b.positions)
    line = Path([LinearSegment([[0, 0, 0], [0.1, 0, 0]], step=0.003)]).discretize()
    assert line.chord_error.shape == (len(line) - 1,) and not line.chord_error.any()
    with pytest.raises(GeometryError, match="tolerance must be a finite number > 0"):
        ArcSegment(pts, tolerance=-1.0)


def test_angle_tolerance_bounds_the_tool_turn_between_neighbours():
    q0 = [0.0, 1.0, 0.0, 0.0]
    q1 = [0.0, 0.9659258, 0.0, 0.2588190]  # 30 degrees about z from q0
    seg = LinearSegment([[0, 0, 0], [0.1, 0, 0]], orientations=[q0, q1], step=0.02, angle_tolerance=math.radians(2))
    t = Path([seg]).discretize()
    rot = t.poses[:, :3, :3]
    turn = np.degrees(np.arccos(np.clip((np.einsum("nij,nij->n", rot[:-1], rot[1:]) - 1) / 2, -1, 1)))
    assert turn.max() <= 2.0 + 1e-6 and len(t) >= 16


def test_old_documents_still_load():
    from pathlib import Path as FilePath

    from cadpath.project import Project

    project = Project.open(FilePath(__file__).resolve().parents[1] / "assets" / "demo" / "project.json")
    assert project.doc.version == 3
    data = project.doc.model_dump(mode="json")
    data["paths"][0]["segments"][3]["tolerance"] = 2e-5
    from cadpath.project import parse_project

    doc = parse_project(data)
    arc = Project(doc, project.folder).targets("seam")
    assert arc.chord_error.max() <= 2e-5 * (1 + 1e-9)
