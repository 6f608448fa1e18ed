"""The contract every registered segment kind keeps, tested by being registered
(:data:`cadpath.path.segments.SEGMENT_KINDS`): from a document segment its targets start and end
exactly on its end key points, no step is longer than k, the chord errors have one value per
move and none is negative, it reverses to the same curve run backwards (twice: itself), and its
document survives JSON. A new kind without an example here fails."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cadpath.path.kinds import BY_MODE, DOCUMENT_KINDS, KINDS
from cadpath.path.segments import SEGMENT_KINDS
from cadpath.project.derive import segment_from_doc
from cadpath.project.schema import SegmentDoc
from cadpath.tolerances import absorb_fraction


def _linear(r):
    a = r.uniform(-0.3, 0.3, 3)
    return {"points": [a.tolist(), (a + r.uniform(0.02, 0.2) * _unit(r)).tolist()]}


def _unit(r):
    v = r.normal(size=3)
    return v / np.linalg.norm(v)


def _arc(r, most=2 * np.pi - 0.2):
    """Three points on a random circle, each of the two turns between 0.4 rad and ``most`` / 2."""
    centre, radius = r.uniform(-0.2, 0.2, 3), r.uniform(0.03, 0.3)
    u = _unit(r)
    w = np.cross(u, _unit(r))
    w /= np.linalg.norm(w)
    first = r.uniform(0.4, most / 2)
    angles = [first, first + r.uniform(0.4, most / 2)]
    pts = [centre + radius * u, *(centre + radius * (np.cos(a) * u + np.sin(a) * w) for a in angles)]
    return {"points": [p.tolist() for p in pts]}


def _nagata(r, normals):
    if not normals:  # each phase turns under 180 deg (the method's limit, eq. 7)
        return _arc(r, most=4.0)
    # two points on a convex surface (a cylinder of radius R), with its outward normals
    centre, radius, half = r.uniform(-0.2, 0.2, 3), r.uniform(0.05, 0.5), r.uniform(0.05, 0.6)
    n = [np.array([np.sin(a), 0.0, np.cos(a)]) for a in (-half, half)]
    return {"points": [(centre + radius * v).tolist() for v in n], "normals": [v.tolist() for v in n]}


#: A random valid document segment per build mode of every registered kind (edge: the cad tests).
EXAMPLES = {
    "linear": _linear,
    "circular": _arc,
    "nagata3": lambda r: _nagata(r, False),
    "nagata_normals": lambda r: _nagata(r, True),
}


def test_every_registered_kind_has_an_example_here_and_one_vocabulary():
    modes = {k.mode for k in KINDS if k.kind in SEGMENT_KINDS}
    assert modes == set(EXAMPLES), f"add an example for {sorted(modes - set(EXAMPLES))}"
    assert (
        set(DOCUMENT_KINDS)
        == {*SEGMENT_KINDS, "edge"}
        == set(SegmentDoc.model_json_schema()["properties"]["kind"]["enum"])
    )
    for k in KINDS:
        assert k.kind in DOCUMENT_KINDS and BY_MODE[k.mode] is k


@pytest.mark.parametrize("mode", sorted(EXAMPLES))
@given(seed=st.integers(0, 2**31 - 1), step_mm=st.floats(0.5, 20.0), spacing=st.sampled_from(["paper", "uniform"]))
def test_a_registered_kind_keeps_the_contract(mode, seed, step_mm, spacing):
    kind = BY_MODE[mode]
    r = np.random.default_rng(seed)
    doc = SegmentDoc(kind=kind.kind, step=step_mm / 1e3, spacing=spacing, **EXAMPLES[mode](r))
    assert len(doc.points) == kind.key_points and (doc.normals is not None) == kind.normals
    seg = segment_from_doc(doc)
    sample = seg.sample()
    pts = sample.positions
    np.testing.assert_allclose(pts[0], doc.points[0], atol=1e-12)
    np.testing.assert_allclose(pts[-1], doc.points[-1], atol=1e-12)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # the paper's Nagata rule (equal parameter increments, eq. 20, their count from the phase's
    # circle) is the paper's own and can step past k where P2 is far from the middle; every other
    # kind and spacing keeps k
    # (a last remainder under the absorbed length, 1 um, is merged into the last step)
    if spacing == "uniform" or kind.kind != "nagata":
        most = doc.step * (1 + absorb_fraction(doc.step)) + 1e-12
        assert np.all(steps <= most), f"a step of {steps.max() * 1e3:.6f} mm over k"
    assert np.all(steps > 0)
    assert sample.chord_error.shape == (len(pts) - 1,) and np.all(sample.chord_error >= -1e-15)
    # reversed: the same curve the other way (its targets lie on the original's polyline)
    back = segment_from_doc(doc.reversed()).sample().positions
    np.testing.assert_allclose(back[0], pts[-1], atol=1e-12)
    np.testing.assert_allclose(back[-1], pts[0], atol=1e-12)
    assert doc.reversed().reversed() == doc
    # the document survives JSON, and gives the same targets
    again = SegmentDoc.model_validate_json(doc.model_dump_json())
    assert again == doc
    np.testing.assert_array_equal(segment_from_doc(again).sample().positions, pts)
