"""Reading Fanuc TP programs (ASCII ``.ls``) back: a grammar (lark) for the /PROG, /ATTR, /MN and
/POS sections: numbered lines, remarks, ``UFRAME_NUM`` / ``UTOOL_NUM``, J, L and C moves with
their speed and FINE / CNT termination, P[] positions in X, Y, Z, W, P, R with CONFIG, or in
joints.

The user frame and tool are set on the pendant, not in the program: they are taken from the
remarks cadpath writes (``UFRAME 1 = ... in World: X Y Z ... W P R ...``, ``UTOOL 1 in the
faceplate: ...``) where present, else identity (the points then are in the World frame / the
faceplate, as the program says). Poses are in the controller's World frame.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any, NamedTuple

import numpy as np
from lark import Lark, Tree
from lark.exceptions import UnexpectedInput

from cadpath.errors import ProgramError
from cadpath.programs.moves import Program, ProgramMove, Unsupported, finite

GRAMMAR = r"""
start: _NL* prog attr? appl? mn pos? "/END" _NL*
prog: "/PROG" NAME REST? _NL+
attr: "/ATTR" _NL+ (ATTR_LINE _NL+)*
appl: "/APPL" _NL+ (ATTR_LINE _NL+)*
ATTR_LINE: /(?!P\[|GP\d|U[FT]\s*:|CONFIG|[XYZWPR]\s*=|[JE]\d\s*=)[A-Z_][^\n]*/
mn: "/MN" _NL+ (mnline _NL+)*
mnline: LINENO ":" instr? ";"? | ":" cont ";"
?instr: remark | motion | setting | other
cont: point speed term? extra?
remark: REMARK
REMARK: /![^;\n]*/
motion: MOVE point (speed term? extra?)?
MOVE: /[JLC](?=\s)/
point: "P" "[" INT (":" COMMENT_TEXT)? "]" | "PR" "[" INT "]" -> register
COMMENT_TEXT: /[^\]\n]+/
speed: NUMBER SPEED_UNIT
SPEED_UNIT: "%" | "mm/sec" | "cm/min" | "inch/min" | "deg/sec" | "sec" | "msec"
term: FINE | CNT
FINE: "FINE"
CNT: /CNT\d+/
extra: /(?!\s)(?!FINE\b|CNT\d)[^;\n]+/
setting: SETTING "=" INT
SETTING: "UFRAME_NUM" | "UTOOL_NUM"
other: OTHER OTHER_REST?
OTHER_REST: /[^;\n]+/
OTHER: /(?![JLC]\s)(?!UFRAME_NUM|UTOOL_NUM)[A-Z][A-Za-z_\[\]0-9]*/
pos: "/POS" _NL+ (posentry _NL*)*
posentry: "P" "[" INT (":" COMMENT_TEXT)? "]" "{" _NL* group+ "}" ";"
group: GROUP ":" _NL* posfield ("," _NL* posfield)* ","? _NL*
GROUP: /GP\d+/
?posfield: frame_no | config | coord
frame_no: FRAME_KEY ":" INT
FRAME_KEY: "UF" | "UT"
config: "CONFIG" ":" CONFIG_TEXT
CONFIG_TEXT: /'[^']*'/
coord: AXIS_NAME "=" NUMBER UNIT
AXIS_NAME: /[XYZWPR]|J\d|E\d/
UNIT: "mm" | "deg"
LINENO: /\d+(?=:)/
INT: /-?\d+/
NUMBER: /-?\d+\.\d*([eE][-+]?\d+)?|-?\d+(?=\s*(mm|deg|%|sec|msec|cm\/min|inch\/min|deg\/sec))/
NAME: /[A-Za-z_][A-Za-z0-9_]*/
REST: /[^\n]+/
_NL: /(\r?\n[ \t]*)+/
%ignore /[ \t]+/
"""


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR, parser="lalr", propagate_positions=True, maybe_placeholders=False)


def _wpr(x: float, y: float, z: float, w: float, p: float, r: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("xyz", [w, p, r], degrees=True).as_matrix()
    out[:3, 3] = np.array([x, y, z]) / 1000.0
    return out


def _remark_frame(remarks: str, head: str) -> np.ndarray | None:
    m = re.search(head + r"[^X]*X Y Z ([-\d., ]+) W P R ([-\d., ]+)", remarks)
    if m is None:
        return None
    try:
        xyz = [float(v) for v in m.group(1).replace(",", " ").split()][:3]
        wpr = [float(v) for v in m.group(2).replace(",", " ").split()][:3]
    except ValueError:
        xyz = wpr = []
    if len(xyz) != 3 or len(wpr) != 3:
        raise ProgramError(f"TP remark {m.group(0)!r}: a frame needs three numbers after X Y Z and three after W P R")
    return _wpr(*xyz, *wpr)


_NUM = r"(-?\d+\.\d*(?:[eE][-+]?\d+)?|-?\d+)"
_UNIT = r"(mm/sec|cm/min|inch/min|deg/sec|msec|sec|%)"
_TERM = r"(FINE|CNT\d+)"
_POINT = r"P\[(-?\d+)(?::[^\]\n]*)?\]"
_MOVE = re.compile(rf"[ \t]*(\d+):[ \t]*([JL])[ \t]+{_POINT}[ \t]+{_NUM}[ \t]*{_UNIT}[ \t]+{_TERM}[ \t]*;[ \t]*$")
_VIA = re.compile(rf"[ \t]*(\d+):[ \t]*(C)[ \t]+{_POINT}[ \t]*$")
_CONT = re.compile(rf"[ \t]*():[ \t]*(){_POINT}[ \t]+{_NUM}[ \t]*{_UNIT}[ \t]+{_TERM}[ \t]*;[ \t]*$")
_C = r"[ \t]*,[ \t]*"
_ENTRY = re.compile(
    rf"^[ \t]*{_POINT}[ \t]*\{{[ \t]*\n[ \t]*GP1[ \t]*:[ \t]*\n[ \t]*UF[ \t]*:[ \t]*-?\d+{_C}UT[ \t]*:[ \t]*-?\d+{_C}"
    rf"CONFIG[ \t]*:[ \t]*'([^'\n]*)'{_C}\n[ \t]*X[ \t]*=[ \t]*{_NUM}[ \t]*mm{_C}Y[ \t]*=[ \t]*{_NUM}[ \t]*mm{_C}"
    rf"Z[ \t]*=[ \t]*{_NUM}[ \t]*mm{_C}\n[ \t]*W[ \t]*=[ \t]*{_NUM}[ \t]*deg{_C}P[ \t]*=[ \t]*{_NUM}[ \t]*deg{_C}"
    rf"R[ \t]*=[ \t]*{_NUM}[ \t]*deg[ \t]*\n[ \t]*\}}[ \t]*;[ \t]*$",
    re.MULTILINE,
)
_ENTRY_END = re.compile(r"\}[ \t]*;[ \t]*\s*$")
_SECTION = re.compile(r"^[ \t]*/(MN|POS|END)\b", re.MULTILINE)


class _Known(NamedTuple):
    """A position the bulk pass read: its pose in the user frame and CONFIG, converted with the others."""

    pose: np.ndarray
    config: tuple


def _bulk(text: str) -> tuple[str, dict[int, _Known], list[tuple[int, re.Match[str]]]] | None:
    """The program with its plainest lines taken out (lines keep their numbers): J and L moves,
    C moves with their continuation lines, on P[] with a speed and FINE / CNT, and the /POS entries
    of one group in X Y Z W P R; those positions and moves, or None (the grammar reads it all)."""
    sections = {m.group(1): m for m in _SECTION.finditer(text)}
    if set(sections) != {"MN", "POS", "END"} or not (
        sections["MN"].start() < sections["POS"].start() < sections["END"].start()
    ):
        return None
    pos_at, end_at = sections["POS"].end(), sections["END"].start()
    body = text[pos_at:end_at]
    rows: list[tuple[str, ...]] = []
    parts: list[str] = []
    last = 0
    for m in _ENTRY.finditer(body):
        gap = body[last : m.start()]
        if gap.strip() and not _ENTRY_END.search(gap):  # an entry left open: the grammar reads on
            break
        parts += [gap, "\n" * m.group(0).count("\n")]
        rows.append(m.groups())
        last = m.end()
    body = "".join(parts) + body[last:]
    head = text[:pos_at].split("\n")
    first = text.count("\n", 0, sections["MN"].end()) + 1
    ops: list[tuple[int, re.Match[str]]] = []
    for i in range(first, len(head)):
        hit = _MOVE.match(head[i]) or _VIA.match(head[i]) or _CONT.match(head[i])
        if hit is not None:
            ops.append((i + 1, hit))
            head[i] = ""
    if not rows and not ops:
        return None
    keys = [int(r[0]) for r in rows]
    if len(set(keys)) != len(keys):
        return None
    from scipy.spatial.transform import Rotation

    values = np.array([r[2:8] for r in rows], dtype=np.float64).reshape(-1, 6)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :3] = Rotation.from_euler("xyz", values[:, 3:], degrees=True).as_matrix()
    poses[:, :3, 3] = values[:, :3] / 1000.0
    known = {k: _Known(poses[i], (rows[i][1],)) for i, k in enumerate(keys)}
    return "\n".join(head) + body + text[end_at:], known, ops


def read_fanuc(text: str, bulk: bool = True) -> Program:
    """A TP program's moves (see the module's docstring). ``bulk``: take the plainest lines out of
    the grammar's way first (:func:`_bulk`); the same result, read by the same code.

    Raises:
        ProgramError: a syntax error (line and column) or a position that is not in /POS.
    """
    found = _bulk(text) if bulk else None
    parsed, known, ops = found if found is not None else (text, {}, [])
    try:
        tree: Any = _parser().parse(parsed if parsed.endswith("\n") else parsed + "\n")
    except UnexpectedInput as err:
        line, col = getattr(err, "line", None), getattr(err, "column", None)
        raise ProgramError(f"TP line {line}, column {col}: syntax error", line=line, column=col) from None
    name = str(next(c for c in tree.children if isinstance(c, Tree) and c.data == "prog").children[0])
    mn = next(c for c in tree.children if isinstance(c, Tree) and c.data == "mn")
    positions: dict[int, Any] = dict(known)
    pos = next((c for c in tree.children if isinstance(c, Tree) and c.data == "pos"), None)
    for entry in pos.children if pos is not None else []:
        k = int(str(entry.children[0]))
        if k in known:  # given twice: the grammar's order decides
            return read_fanuc(text, bulk=False)
        fields: dict[str, Any] = {}
        for g in entry.children:
            if not isinstance(g, Tree) or g.data != "group":
                continue
            for f in g.children:
                if not isinstance(f, Tree):
                    continue
                if f.data == "coord":
                    fields[str(f.children[0])] = float(str(f.children[1]))
                elif f.data == "config":
                    fields["CONFIG"] = str(f.children[0]).strip("'")
        positions[k] = fields
    remarks = " ".join(
        str(i.children[0])[1:].strip()
        for line in mn.children
        if isinstance(line, Tree)
        for i in line.children
        if isinstance(i, Tree) and i.data == "remark"
    )
    remarks = " ".join(remarks.split())
    uframe = _remark_frame(remarks, r"UFRAME 1 =")
    utool = _remark_frame(remarks, r"UTOOL 1 in the faceplate:")
    frame = uframe if uframe is not None else np.eye(4)
    moves: list[ProgramMove] = []
    unsupported: list[Unsupported] = []
    pending_via: tuple[int, int, int] | None = None  # (P[] number, line, column)

    def where(k: int, line: int, column: int) -> Any:
        if k not in positions:
            raise ProgramError(f"TP line {line}: P[{k}] is not in /POS", line=line, column=column)
        return positions[k]

    def local_pose(found: Any, at: tuple[int, int, int]) -> np.ndarray:
        """A Cartesian position's pose in the user frame."""
        if isinstance(found, _Known):
            return found.pose
        missing = [a for a in "XYZWPR" if a not in found]
        if missing:
            k, line, column = at
            raise ProgramError(f"TP line {line}: P[{k}] has no {', '.join(missing)}", line=line, column=column)
        return _wpr(*(found[a] for a in "XYZWPR"))

    def step(
        kind: str, line: int, column: int, points: list[tuple[int, int, int]], speed_of: tuple[float, str] | None,
        term: str,
    ) -> None:  # fmt: skip
        """One J, L or C move (a C move's end on its continuation line): the grammar's and the bulk lines'."""
        nonlocal pending_via
        if kind == "C" and speed_of is None:  # the via on this line, the end on the next
            pending_via = points[0]
            return
        if speed_of is None:
            raise ProgramError(f"TP line {line}: a {kind} move without a speed", line=line, column=column)
        value, unit = speed_of
        speed = value / 1000.0 if unit == "mm/sec" else None
        blend = 0.0 if term == "FINE" else int(term[3:]) / 100.0
        if kind == "C":
            assert pending_via is not None
            points = [pending_via, *points]
        end = where(*points[-1])
        if isinstance(end, _Known):
            config = end.config
        else:
            config = (end["CONFIG"],) if "CONFIG" in end else ()
            if "X" not in end:
                joints = np.radians([end.get(f"J{i}", 0.0) for i in range(1, 7)])
                moves.append(ProgramMove("joint", line, joints=joints, blend=blend))
                pending_via = None
                return
        pose = frame @ local_pose(end, points[-1])
        if kind == "C" and len(points) == 2:
            via_pose = local_pose(where(*points[0]), points[0])
            moves.append(
                ProgramMove("circular", line, pose=pose, via=frame @ via_pose, blend=blend, speed=speed, config=config)
            )
        else:
            kind_name = "joint" if kind == "J" else "linear"
            moves.append(
                ProgramMove(
                    kind_name, line, pose=pose, blend=blend, speed=speed if kind == "L" else None, config=config
                )
            )
        pending_via = None

    def grammar_line(line: Tree) -> None:
        instr = next((c for c in line.children if isinstance(c, Tree)), None)
        if instr is None or instr.data in ("remark", "setting"):
            return
        if instr.data == "other":
            unsupported.append(Unsupported(instr.meta.line, instr.meta.column, str(instr.children[0])))
            return
        if instr.data == "cont":
            if pending_via is None:
                unsupported.append(
                    Unsupported(instr.meta.line, instr.meta.column, "a continuation line without a C move")
                )
                return
            kind = "C"
        elif instr.data != "motion":
            return
        else:
            kind = str(instr.children[0])
        points = [c for c in instr.children if isinstance(c, Tree) and c.data in ("point", "register")]
        if any(p.data == "register" for p in points):
            unsupported.append(Unsupported(instr.meta.line, instr.meta.column, "a PR[] position register"))
            return
        sp = next((c for c in instr.children if isinstance(c, Tree) and c.data == "speed"), None)
        term = next((str(c.children[0]) for c in instr.children if isinstance(c, Tree) and c.data == "term"), "FINE")
        step(
            kind, instr.meta.line, instr.meta.column,
            [(int(str(p.children[0])), p.meta.line, p.meta.column) for p in points],
            None if sp is None else (float(str(sp.children[0])), str(sp.children[1])), term,
        )  # fmt: skip

    def bulk_line(at: int, m: re.Match[str]) -> None:
        g = m.groups()
        point = [(int(g[2]), at, m.start(3) - 1)]  # the column of "P["
        if g[1] == "C":  # the via line
            step("C", at, m.start(2) + 1, point, None, "FINE")
        elif g[1] == "":  # a continuation line
            if pending_via is None:
                unsupported.append(Unsupported(at, m.start(3) - 1, "a continuation line without a C move"))
                return
            step("C", at, m.start(3) - 1, point, (float(g[3]), g[4]), g[5])
        else:
            step(g[1], at, m.start(2) + 1, point, (float(g[3]), g[4]), g[5])

    lines = [line for line in mn.children if isinstance(line, Tree)]
    k = 0
    for at, m in ops:  # the bulk lines and the grammar's in file order
        while k < len(lines) and lines[k].meta.line < at:
            grammar_line(lines[k])
            k += 1
        bulk_line(at, m)
    for line in lines[k:]:
        grammar_line(line)
    return finite(
        Program("fanuc", name, tuple(moves), utool if utool is not None else np.eye(4), frame, tuple(unsupported))
    )


__all__ = ["GRAMMAR", "read_fanuc"]
