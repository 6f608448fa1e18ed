"""Tool x along the travel, lead, tilt and spin: angles measured back from the resulting tool axes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.errors import GeometryError
from cadpath.path.segments import ArcSegment, LinearSegment
from cadpath.path.targets import Path

DOWN = (0.0, 1.0, 0.0, 0.0)  # tool z = world -z, tool x = world +x
angles = st.floats(-1.2, 1.2)


@given(angles, angles, st.floats(-3.0, 3.0))
@settings(max_examples=40, deadline=None)
def test_straight_line_angles_read_back(lead, tilt, spin):
    seg = LinearSegment(
        [[0, 0.1, 0], [0, 0.3, 0]], orientations=DOWN, step=0.02, tool_x="tangent", lead=lead, tilt=tilt, spin=spin
    )
    t = Path([seg]).discretize()
    travel = np.array([0.0, 1.0, 0.0])
    down = np.array([0.0, 0.0, -1.0])
    side = np.cross(down, travel)  # tool y before the angles
    for pose in t.poses:
        x, z = pose[:3, 0], pose[:3, 2]
        # the tool axis: lead within the travel-down plane, tilt out of it
        assert math.asin(np.clip(-z @ side, -1, 1)) == pytest.approx(tilt, abs=1e-9)
        assert math.atan2(z @ travel, z @ down) == pytest.approx(lead, abs=1e-9)
        # spin: tool x about the final z, from where lead and tilt alone put it
        x0 = np.array([math.cos(lead), 0.0, -math.sin(lead)])  # Ry(lead) then Rx(tilt) of (1, 0, 0): x stays
        x_ref = np.column_stack([travel, side, down]) @ x0
        y_ref = np.cross(z, x_ref)
        assert math.atan2(x @ y_ref, x @ x_ref) == pytest.approx(spin, abs=1e-9)


def test_tool_x_follows_the_tangent_of_an_arc():
    r = 0.05
    pts = [[r * math.cos(a), r * math.sin(a), 0.0] for a in (0.0, 1.0, 2.0)]
    t = Path([ArcSegment(pts, orientations=DOWN, step=0.002, tool_x="tangent")]).discretize()
    phi = np.arctan2(t.positions[:, 1], t.positions[:, 0])
    tangent = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])
    inner = np.einsum("ij,ij->i", t.poses[1:-1, :3, 0], tangent[1:-1])
    assert inner.min() > math.cos(math.radians(2.5))  # central differences of the targets
    np.testing.assert_allclose(t.poses[:, :3, 2], np.tile([0, 0, -1.0], (len(t), 1)), atol=1e-12)  # z kept


def test_bad_process_angles_are_refused():
    with pytest.raises(GeometryError, match="lead must be an angle in radians"):
        LinearSegment([[0, 0, 0], [0.1, 0, 0]], lead=2.0)
    with pytest.raises(GeometryError, match="tool_x must be 'keys' or 'tangent'"):
        LinearSegment([[0, 0, 0], [0.1, 0, 0]], tool_x="normal")
    along = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # tool z along +x: the travel itself
    with pytest.raises(GeometryError, match="the tool axis is along the direction of travel"):
        Path([LinearSegment([[0, 0, 0], [0.1, 0, 0]], orientations=along, tool_x="tangent")]).discretize()


@pytest.mark.parametrize(("lead", "tilt"), [(0.3, 0.0), (0.0, -0.4), (0.2, 0.25)])
def test_lead_and_tilt_read_back_on_an_arc(lead, tilt):
    r = 0.05
    pts = [[r * math.cos(a), r * math.sin(a), 0.0] for a in (0.0, 1.0, 2.0)]
    seg = ArcSegment(pts, orientations=DOWN, step=0.001, tool_x="tangent", lead=lead, tilt=tilt)
    t = Path([seg]).discretize()
    phi = np.arctan2(t.positions[:, 1], t.positions[:, 0])
    travel = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])  # the circle's tangent
    down = np.array([0.0, 0.0, -1.0])
    z = t.poses[1:-1, :3, 2]
    side = np.cross(down, travel[1:-1])
    np.testing.assert_allclose(np.arcsin(np.clip(-np.einsum("ij,ij->i", z, side), -1, 1)), tilt, atol=2e-4)
    np.testing.assert_allclose(np.arctan2(np.einsum("ij,ij->i", z, travel[1:-1]), z @ down), lead, atol=2e-4)
