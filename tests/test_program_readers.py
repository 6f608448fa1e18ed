"""Robot programs read back (cadpath.programs): every program cadpath writes reads back to the
same moves, targets, blends and speeds, on every format and arm, checked against the test's own
parsers and the CAD targets; hand-written programs in other styles read; broken programs are
refused with their line and column, and nothing crashes."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadpath.errors import ProgramError
from cadpath.export import ExportOptions, export_path
from cadpath.programs import read_text

from .program_parsers import parse_fanuc, parse_krl, parse_rapid, parse_urscript
from .test_programs import ROOT, VARIANT, controller_in_world

PARSERS = {"urscript": parse_urscript, "rapid": parse_rapid, "krl": parse_krl, "fanuc": parse_fanuc}


def _read(result, fmt):
    texts = [t for _, t in result.files]
    return read_text(texts[0], fmt, texts[1] if len(texts) > 1 else "")


@pytest.mark.parametrize("fmt", sorted(VARIANT))
@pytest.mark.parametrize("arcs", ["circular", "linear"])
def test_every_exported_program_reads_back_to_its_moves(fmt, arcs):
    from cadpath.project import Project

    project = Project.open(ROOT / "assets" / "demo" / VARIANT[fmt])
    home = project.robot().spec.home_deg
    result = export_path(project, ExportOptions(fmt, arcs=arcs, home_deg=home, timed_speeds=True, speed=0.3))
    prog = _read(result, fmt)
    theirs = PARSERS[fmt](*[t for _, t in result.files])  # the test's own parser, no reader code
    assert not prog.unsupported
    kinds = ["joint" if m.kind in ("joint", "home", "absj") else m.kind for m in theirs.moves]
    assert [m.kind for m in prog.moves] == kinds
    for ours, ref in zip(prog.moves, theirs.moves, strict=True):
        if ref.pose is not None:
            np.testing.assert_allclose(ours.pose, ref.pose, atol=1e-9)
        if ref.via is not None:
            np.testing.assert_allclose(ours.via, ref.via, atol=1e-9)
        if ours.kind != "joint":
            assert ours.speed == pytest.approx(ref.speed, abs=1e-9)
            # Fanuc's CNT is a fraction, not a distance (see cadpath.programs.motion): the parser's too
            assert ours.blend == pytest.approx(ref.radius, abs=1e-12)
        if ref.config:
            assert tuple(ours.config) == tuple(ref.config) or ours.config == (
                f"{ref.config[0]}, {ref.config[1]}, {ref.config[2]}, {ref.config[3]}",
            )
    np.testing.assert_allclose(prog.tool, theirs.tcp, atol=1e-9)
    # the targets are the CAD targets, composed in the controller's frame
    world = project.targets("seam").poses
    want = np.linalg.inv(controller_in_world(project)) @ world
    if arcs == "linear":
        got = np.stack([m.pose for m in prog.moves if m.kind == "linear"][:-1])  # the path, not the retract
        assert np.max(np.linalg.norm(got[:, :3, 3] - want[:, :3, 3], axis=1)) < 2e-9


@given(seed=st.integers(0, 2**31 - 1))
@settings(max_examples=6, deadline=None)
def test_random_programs_read_back(seed):
    """Random straight-line programs (a job written directly) read back in every language."""
    from cadpath.export import ExportJob, export
    from cadpath.export.krl import split_krl

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 30))
    pts = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0) + [0.4, 0.0, 0.2]
    rot = np.diag([1.0, -1.0, -1.0])
    poses = np.stack([np.block([[rot, p[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]) for p in pts])
    job = ExportJob("random", poses, blend=float(rng.uniform(0, 0.004)), speed=float(rng.uniform(0.01, 0.5)))
    moves = job.moves()
    for fmt in ("urscript", "rapid", "krl", "fanuc"):
        text = export(job, fmt)
        if fmt == "krl":
            src, dat = split_krl(text)
            prog = read_text(src, "krl", dat)
        else:
            prog = read_text(text, fmt)
        assert len(prog.moves) == len(moves)
        for m, r in zip(moves, prog.moves, strict=True):
            if r.pose is not None:
                np.testing.assert_allclose(r.pose[:3, 3], (job.frame @ m.pose)[:3, 3], atol=2e-9)


HAND_URSCRIPT = """
# a hand-written program: variables first, two procedures
global speed = 0.25
def approach():
  movej([0, -1.57, 1.57, -1.57, -1.57, 0], a=1.4, v=1.05)
end
def main():
  set_tcp(p[0, 0, 0.15, 0, 0, 0])
  approach()
  base_frame = p[0.5, -0.2, 0.1, 0, 0, 1.5707963267948966]
  start = pose_trans(base_frame, p[0, 0, 0, 3.14159, 0, 0])
  movel(start, a=1.2, v=speed)   # first
  movel(pose_trans(base_frame, p[0.1, 0, 0, 3.14159, 0, 0]), 1.2, speed, 0, 0.005)
  movep(pose_trans(base_frame, p[0.1, 0.1, 0, 3.14159, 0, 0]), a=1.2, v=speed, r=0.005)
  movec(pose_trans(base_frame, p[0.05, 0.15, 0, 3.14159, 0, 0]), start, a=1.2, v=speed, r=0)
  if speed > 1:
    popup("fast")
  end
end
"""


def test_a_hand_written_urscript_program_reads_with_its_procedures():
    prog = read_text(HAND_URSCRIPT, "urscript")
    assert [m.kind for m in prog.moves] == ["joint", "linear", "linear", "linear", "circular"]
    assert prog.moves[0].joints is not None and prog.moves[1].speed == 0.25 and prog.moves[3].blend == 0.005
    assert prog.moves[2].blend == 0.005  # positional r
    np.testing.assert_allclose(prog.moves[1].pose[:3, 3], [0.5, -0.2, 0.1], atol=1e-12)
    np.testing.assert_allclose(prog.moves[2].pose[:3, 3], [0.5, -0.1, 0.1], atol=1e-9)  # turned 90 deg about z
    np.testing.assert_allclose(prog.tool[:3, 3], [0, 0, 0.15])
    assert [u.line for u in prog.unsupported] == [16]  # the if block, named with its line


HAND_RAPID = """MODULE Hand
  ! hand-written: lower-case keywords, VAR and PERS, a named zone, wobj0
  PERS tooldata gun := [TRUE,[[0,0,200],[1,0,0,0]],[2,[0,0,100],[1,0,0,0],0,0,0]];
  VAR robtarget a := [[500,0,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget b:=[[600,0,400],[0,0,1,0],[0,0,0,1],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST zonedata zcorner := [FALSE,5,5,5,0.8,5,0.8];
  proc main()
    moveJ a, v1000, fine, gun;
    MoveL b, v200, zcorner, gun\\WObj:=wobj0;
    MoveL a, v200, z10, gun;
    Side;
  endproc
  PROC Side()
    MoveL b, v50, fine, gun;
  ENDPROC
ENDMODULE
"""


def test_a_hand_written_rapid_module_reads():
    prog = read_text(HAND_RAPID, "rapid")
    assert [m.kind for m in prog.moves] == ["joint", "linear", "linear", "linear"]
    assert prog.moves[1].blend == 0.005 and prog.moves[2].blend == 0.010 and prog.moves[3].speed == 0.05
    np.testing.assert_allclose(prog.moves[1].pose[:3, 3], [0.6, 0.0, 0.4])
    assert prog.moves[1].config == (0, 0, 0, 1)
    np.testing.assert_allclose(prog.tool[:3, 3], [0.0, 0.0, 0.2])


HAND_KRL_SRC = """&ACCESS RVP
DEF hand( )
;FOLD INI
  BAS (#INITMOV,0 )
;ENDFOLD
$BASE = {X 100, Y 0, Z 0, A 0, B 0, C 0}
$TOOL = {X 0, Y 0, Z 150, A 0, B 0, C 0}
PTP {A1 0, A2 -90, A3 90, A4 0, A5 0, A6 0}
$VEL.CP = 0.2
$APO.CDIS = 3
LIN P1 C_DIS
lin P2
CIRC P3, P1
WAIT SEC 1
END
"""
HAND_KRL_DAT = """&ACCESS RVP
DEFDAT hand PUBLIC
DECL E6POS P1={X 500,Y 0,Z 300,A 0,B 90,C 0,S 2,T 35,E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}
DECL POS P2={X 500,Y 100,Z 300,A 0,B 90,C 0}
DECL E6POS P3={X 550,Y 50,Z 300,A 0,B 90,C 0}
ENDDAT
"""


def test_a_hand_written_krl_program_reads_with_its_dat():
    src = "\n".join(ln for ln in HAND_KRL_SRC.splitlines() if not ln.startswith("&"))
    dat = "\n".join(ln for ln in HAND_KRL_DAT.splitlines() if not ln.startswith("&"))
    prog = read_text(src, "krl", dat)
    assert [m.kind for m in prog.moves] == ["joint", "linear", "linear", "circular"]
    assert prog.moves[0].joints is not None and prog.moves[1].blend == 0.003 and prog.moves[2].blend == 0.0
    np.testing.assert_allclose(prog.moves[1].pose[:3, 3], [0.6, 0.0, 0.3])  # $BASE composed in
    assert prog.moves[1].config == (2, 35) and prog.moves[1].speed == 0.2
    assert [u.text for u in prog.unsupported] == ["WAIT"]


@pytest.mark.parametrize(
    ("fmt", "text", "line", "column"),
    [
        ("urscript", "def p():\n  movel(p[0, 0, 0, 0, 0, 0], a=1\nend\n", 2, 33),  # the line ends inside the call
        ("urscript", "def p():\n  movel(p[0, 0, 0, 0, 0], a=1)\nend\n", 2, 9),
        ("urscript", "def p():\n  movel(q, a=1)\nend\n", 2, 9),
        ("rapid", "MODULE m\n  PROC main()\n    MoveL p1 v100, fine, tool0;\n  ENDPROC\nENDMODULE\n", 3, None),
        ("rapid", "MODULE m\n  PROC main()\n    MoveL nowhere, v100, fine, tool0;\n  ENDPROC\nENDMODULE\n", 3, 11),
        ("rapid", "MODULE m\n  PROC main(\n", 3, None),
        ("krl", "DEF x()\n  LIN {X 1, Y 2\nEND\n", 3, None),
        ("krl", "DEF x()\n  LIN P9\nEND\n", 2, 7),
        ("fanuc", "/PROG X\n/MN\n   1:L P[1] 50mm/sec FINE ;\n/POS\n/END\n", 3, None),
        ("fanuc", "/PROG X\n/MN\n   1:L P[1 50mm/sec FINE ;\n/END\n", 3, None),
        ("urscript", "", 1, None),
        ("rapid", "\x00\x01", 1, 1),
    ],
)
def test_a_broken_program_is_refused_with_its_line_and_column(fmt, text, line, column):
    with pytest.raises(ProgramError) as err:
        read_text(text, fmt)
    assert err.value.line == line or (err.value.line is not None and abs(err.value.line - line) <= 1), str(err.value)
    if column is not None:
        assert err.value.column == column, str(err.value)
    assert "line" in str(err.value)


@given(st.text(max_size=300))
@settings(max_examples=60, deadline=None)
def test_no_text_crashes_a_reader(text):
    for fmt in ("urscript", "rapid", "krl", "fanuc"):
        with contextlib.suppress(ProgramError):  # refused by name: fine; anything else fails the test
            read_text(text, fmt)


def _same_program(a, b):
    assert a.name == b.name and len(a.moves) == len(b.moves)
    np.testing.assert_array_equal(a.tool, b.tool)
    np.testing.assert_array_equal(a.frame, b.frame)
    for x, y in zip(a.moves, b.moves, strict=True):
        assert (x.kind, x.line, x.blend, x.speed, x.label) == (y.kind, y.line, y.blend, y.speed, y.label)
        for f in ("pose", "via", "joints"):
            u, v = getattr(x, f), getattr(y, f)
            assert (u is None) == (v is None) and (u is None or np.array_equal(u, v)), f


@given(seed=st.integers(0, 2**31 - 1), home=st.booleans(), blend=st.floats(0.0, 0.005))
@settings(max_examples=8, deadline=None)
def test_the_fast_urscript_reader_gives_exactly_what_the_grammar_gives(seed, home, blend):
    from cadpath.export import ExportJob, export
    from cadpath.programs.fast import fast_urscript
    from cadpath.programs.urscript import read_urscript_grammar

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    pts = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0) + [0.4, 0.0, 0.2]
    from scipy.spatial.transform import Rotation

    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=seed % 2**32).as_matrix()
    poses[:, :3, 3] = pts
    job = ExportJob(
        "fast", poses, blend=blend, home=rng.uniform(-3, 3, 6) if home else None,
        q_approach=rng.uniform(-3, 3, 6) if home else None,
    )  # fmt: skip
    text = export(job, "urscript")
    fast = fast_urscript(text)
    assert fast is not None  # cadpath's own programs take the fast reader
    _same_program(fast, read_urscript_grammar(text))


@pytest.mark.parametrize("arcs", ["circular", "linear"])
def test_the_fast_reader_reads_the_demo_as_the_grammar_does_and_leaves_the_rest_to_it(arcs):
    from cadpath.programs.fast import fast_urscript
    from cadpath.programs.urscript import read_urscript_grammar
    from cadpath.project import Project

    project = Project.open(ROOT / "assets" / "demo" / "project.json")
    text = export_path(project, ExportOptions("urscript", arcs=arcs, home_deg=(0, -90, 90, -90, -90, 0))).files[0][1]
    _same_program(fast_urscript(text), read_urscript_grammar(text))
    assert fast_urscript(HAND_URSCRIPT) is None  # procedures, variables, blocks: the grammar's
