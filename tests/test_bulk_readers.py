"""The readers' bulk pass (plain lines read by patterns and converted in one batch, the rest by the
grammar) gives exactly what the grammar alone gives: on every program cadpath writes, on random
jobs, and on programs mutated line by line (lines dropped, doubled, swapped, re-spaced, re-cased,
a character inserted), where both either read the same moves or refuse with the same message."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.errors import ProgramError
from cadpath.programs.fanuc import read_fanuc
from cadpath.programs.krl import read_krl
from cadpath.programs.rapid import read_rapid

from .test_programs import ROOT, VARIANT


def _texts(fmt: str, arcs: str = "circular") -> list[str]:
    from cadpath.export import ExportOptions, export_path
    from cadpath.project import Project

    project = Project.open(ROOT / "assets" / "demo" / VARIANT[fmt])
    home = project.robot().spec.home_deg
    result = export_path(project, ExportOptions(fmt, arcs=arcs, home_deg=home))
    return [t for _, t in result.files]


def _read(fmt: str, texts: list[str], bulk: bool):
    try:
        if fmt == "rapid":
            return read_rapid(texts[0], bulk=bulk)
        if fmt == "krl":
            return read_krl(texts[0], texts[1], bulk=bulk)
        return read_fanuc(texts[0], bulk=bulk)
    except ProgramError as err:
        return f"refused: {err}"


def _same(a, b) -> None:
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    assert a.name == b.name and len(a.moves) == len(b.moves)
    np.testing.assert_array_equal(a.tool, b.tool)
    np.testing.assert_array_equal(a.frame, b.frame)
    assert [(u.line, u.column, u.text) for u in a.unsupported] == [(u.line, u.column, u.text) for u in b.unsupported]
    for x, y in zip(a.moves, b.moves, strict=True):
        assert (x.kind, x.line, x.blend, x.speed, x.label, tuple(x.config)) == (
            y.kind, y.line, y.blend, y.speed, y.label, tuple(y.config),
        )  # fmt: skip
        for f in ("pose", "via", "joints"):
            u, v = getattr(x, f), getattr(y, f)
            assert (u is None) == (v is None) and (u is None or np.array_equal(u, v)), (f, x.line)


FORMATS = ["rapid", "krl", "fanuc"]


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("arcs", ["circular", "linear"])
def test_the_bulk_pass_reads_the_demo_exactly_as_the_grammar(fmt, arcs):
    texts = _texts(fmt, arcs)
    bulk = _read(fmt, texts, True)
    assert not isinstance(bulk, str) and len(bulk.moves) > 70
    _same(bulk, _read(fmt, texts, False))
    if fmt == "fanuc":  # CNT is read (a grammar bug once read every CNT as FINE)
        assert {m.blend for m in bulk.moves} >= {0.0, 0.2}


@given(seed=st.integers(0, 2**31 - 1), blend=st.floats(0.0, 0.005), home=st.booleans())
@settings(max_examples=10, deadline=None)
def test_the_bulk_pass_reads_random_jobs_exactly_as_the_grammar(seed, blend, home):
    from scipy.spatial.transform import Rotation

    from cadpath.export import ExportJob, export
    from cadpath.export.krl import split_krl

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 50))
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=seed % 2**32).as_matrix()
    poses[:, :3, 3] = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0) + [0.4, 0.0, 0.2]
    job = ExportJob(
        "bulk", poses, blend=blend, speed=float(rng.uniform(0.01, 0.5)), home=rng.uniform(-3, 3, 6) if home else None,
        q_approach=rng.uniform(-3, 3, 6) if home else None,
    )  # fmt: skip
    for fmt in FORMATS:
        text = export(job, fmt)
        texts = list(split_krl(text)) if fmt == "krl" else [text]
        bulk = _read(fmt, texts, True)
        assert not isinstance(bulk, str), bulk
        _same(bulk, _read(fmt, texts, False))


_DEMO: dict[str, list[str]] = {}


def _demo(fmt: str) -> list[str]:
    if fmt not in _DEMO:
        _DEMO[fmt] = _texts(fmt)
    return _DEMO[fmt]


_CHARS = list(" \t;!,[]{}()\"'-.9xE:=\\#$")


@st.composite
def _mutations(draw):
    fmt = draw(st.sampled_from(FORMATS))
    which = draw(st.integers(0, 1)) if fmt == "krl" else 0
    edits = draw(
        st.lists(
            st.tuples(
                st.sampled_from(["drop", "double", "swap", "space", "upper", "lower", "insert", "indent"]),
                st.integers(0, 10**6),
                st.integers(0, 10**6),
                st.sampled_from(_CHARS),
            ),
            min_size=1,
            max_size=4,
        )
    )
    return fmt, which, edits


def _mutate(text: str, edits) -> str:
    lines = text.split("\n")
    for op, i, j, ch in edits:
        i, j = i % len(lines), j % len(lines)
        if op == "drop" and len(lines) > 1:
            del lines[i]
        elif op == "double":
            lines.insert(i, lines[i])
        elif op == "swap":
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "space":
            lines[i] = lines[i].replace(" ", "  ").replace(",", " , ", 1)
        elif op == "upper":
            lines[i] = lines[i].upper()
        elif op == "lower":
            lines[i] = lines[i].lower()
        elif op == "insert":
            k = j % (len(lines[i]) + 1)
            lines[i] = lines[i][:k] + ch + lines[i][k:]
        elif op == "indent":
            lines[i] = "\t" + lines[i]
    return "\n".join(lines)


@given(_mutations())
@settings(max_examples=int(__import__("os").environ.get("MUTATIONS", "150")), deadline=None)
def test_the_bulk_pass_and_the_grammar_agree_on_mutated_programs(case):
    fmt, which, edits = case
    texts = list(_demo(fmt))
    texts[which] = _mutate(texts[which], edits)
    _same(_read(fmt, texts, True), _read(fmt, texts, False))


def test_a_minus_sign_before_an_aggregate_is_refused_by_line_and_column():
    """A '-' typed before a robtarget's brackets (found by the mutation test: it crashed the grammar
    reader with a TypeError) is refused by name, the same way with and without the bulk pass."""
    text = _texts("rapid")[0]
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if "robtarget" in line.lower() and ":=[[" in line.replace(" ", ""))
    column = lines[at].index("[[") + 1
    lines[at] = lines[at].replace("[[", "-[[", 1)
    bad = "\n".join(lines) + "\n"
    refused = _read("rapid", [bad], True)
    assert refused == _read("rapid", [bad], False)
    assert refused == f"refused: RAPID line {at + 1}, column {column}: a minus sign before a value that is not a number"
