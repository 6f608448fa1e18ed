"""Reading KUKA KRL back: grammars (lark) for the ``.src`` (DEF programs and the procedures they
call, assignments of system variables, PTP/LIN/CIRC with point names or inline structures and
their approximation, ``;`` comments and folds) and the ``.dat`` (DEFDAT with DECL of E6POS, POS,
FRAME, E6AXIS, AXIS), keywords in any case.

Poses are composed as the controller does: ``$BASE`` (in $ROBROOT) times the point; ``$TOOL`` is
the TCP in the flange frame. ``C_DIS`` takes the ``$APO.CDIS`` set last [mm]; other
approximations and control flow are named as not carried over.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any, NamedTuple

import numpy as np
from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from cadpath.errors import ProgramError
from cadpath.programs.moves import NOT_A_NUMBER, Program, ProgramMove, Unsupported, finite

_VALUES = r"""
?value: struct | NUMBER -> number | "-" value -> neg | ENUM -> enum | STRING -> string | NAME -> name
struct: "{" [field ("," field)*] "}"
field: NAME value?
ENUM: /#[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /\d+(\.\d*)?([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?/
STRING: /"[^"\n]*"/
COMMENT: /;[^\n]*/
_NL: /(\r?\n[ \t]*)+/
%ignore /[ \t]+/
%ignore COMMENT
"""

SRC = (
    r"""
start: _NL* (procedure _NL*)+
procedure: _DEF NAME "(" [PARAMS] ")" _NL+ (line _NL+)* _END
PARAMS: /[^)\n]+/
?line: assign | motion | call | other
assign: VAR "=" value
motion: MOTION value ("," value)? APPROX?
call: NAME "(" [value ("," value)*] ")"
other: OTHER REST?
REST: /[^\n]+/
OTHER: /(?i:IF|ELSE|ENDIF|FOR|ENDFOR|WHILE|ENDWHILE|LOOP|ENDLOOP|WAIT|HALT|RETURN|SWITCH|CASE|ENDSWITCH|GOTO|INTERRUPT|TRIGGER|EXIT|CONTINUE)\b/
MOTION: /(?i:PTP_REL|LIN_REL|PTP|LIN|CIRC)\b/
APPROX: /(?i:C_DIS|C_PTP|C_ORI|C_VEL)\b/
VAR: /\$[A-Za-z_][A-Za-z0-9_.\[\]]*/
_DEF: /(?i:GLOBAL\s+)?(?i:DEF)\b/
_END: /(?i:END)\b/
NAME: /(?!(?i:END|DEF|IF|FOR|WHILE|LOOP|WAIT|HALT|RETURN|PTP|LIN|CIRC|C_DIS|C_PTP|C_ORI|C_VEL)\b)[A-Za-z_][A-Za-z0-9_]*/
"""
    + _VALUES
)

DAT = (
    r"""
start: _NL* _DEFDAT NAME PUBLIC? _NL+ (decl _NL+)* _ENDDAT _NL*
decl: _DECL? GLOBAL? TYPE NAME "=" value
_DEFDAT: /(?i:DEFDAT)\b/
_ENDDAT: /(?i:ENDDAT)\b/
_DECL: /(?i:DECL)\b/
PUBLIC: /(?i:PUBLIC)\b/
GLOBAL: /(?i:GLOBAL)\b/
TYPE: /(?i:E6POS|POS|FRAME|E6AXIS|AXIS|INT|REAL|BOOL)\b/
NAME: /(?!(?i:DEFDAT|ENDDAT|DECL|PUBLIC|GLOBAL|E6POS|POS|FRAME|E6AXIS|AXIS|INT|REAL|BOOL)\b)[A-Za-z_][A-Za-z0-9_]*/
"""
    + _VALUES
)


@cache
def _parsers() -> tuple[Lark, Lark]:
    make = lambda g: Lark(g, parser="lalr", propagate_positions=True, maybe_placeholders=False)  # noqa: E731
    return make(SRC), make(DAT)


def _abc(a: float, b: float, c: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", [a, b, c], degrees=True).as_matrix()


def _value(node: Any) -> Any:
    if isinstance(node, Token):
        return str(node)
    kind = node.data
    if kind == "number":
        return float(node.children[0])
    if kind == "neg":
        return -_value(node.children[0])
    if kind in ("enum", "string", "name"):
        return str(node.children[0])
    if kind == "struct":
        out = {}
        for f in node.children:
            out[str(f.children[0]).upper()] = _value(f.children[1]) if len(f.children) > 1 else None
        return out
    raise ValueError(kind)


def _frame(fields: dict[str, Any]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = _abc(*(float(fields.get(k) or 0.0) for k in "ABC"))
    out[:3, 3] = np.array([float(fields.get(k) or 0.0) for k in "XYZ"]) / 1000.0
    return out


def _parse(parser: Lark, text: str, what: str) -> Tree:
    try:
        return parser.parse(text if text.endswith("\n") else text + "\n")
    except UnexpectedInput as err:
        line, col = getattr(err, "line", None), getattr(err, "column", None)
        raise ProgramError(f"KRL {what} line {line}, column {col}: syntax error", line=line, column=col) from None


_W = r"[A-Za-z_][A-Za-z0-9_]*"
_F = r"[ \t]+([^,{}]*)"
_E6POS = re.compile(
    rf"[ \t]*(?:DECL[ \t]+)?(?:GLOBAL[ \t]+)?(?:E6POS|POS|FRAME)[ \t]+({_W})[ \t]*=[ \t]*\{{[ \t]*"
    rf"X{_F},[ \t]*Y{_F},[ \t]*Z{_F},[ \t]*A{_F},[ \t]*B{_F},[ \t]*C{_F}(?:,[ \t]*S{_F},[ \t]*T{_F})?"
    r"((?:,[ \t]*E[1-6][ \t]+[^,{}]*)*)\}[ \t]*(?:;.*)?$",
    re.IGNORECASE,
)
_MOTION = re.compile(
    rf"([ \t]*)(PTP|LIN|CIRC)[ \t]+({_W})(?:[ \t]*,[ \t]*({_W}))?(?:[ \t]+(C_DIS|C_PTP|C_ORI|C_VEL))?[ \t]*(?:;.*)?$",
    re.IGNORECASE,
)
_SET = re.compile(
    r"([ \t]*)(\$APO\.CDIS|\$VEL\.CP)[ \t]*=[ \t]*(-?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)[ \t]*(?:;.*)?$",
    re.IGNORECASE,
)
_KEYWORDS = frozenset(
    [
        "END",
        "DEF",
        "IF",
        "FOR",
        "WHILE",
        "LOOP",
        "WAIT",
        "HALT",
        "RETURN",
        "PTP",
        "LIN",
        "CIRC",
        "C_DIS",
        "C_PTP",
        "C_ORI",
        "C_VEL",
        "DEFDAT",
        "ENDDAT",
        "DECL",
        "PUBLIC",
        "GLOBAL",
        "E6POS",
        "POS",
        "FRAME",
        "E6AXIS",
        "AXIS",
        "INT",
        "REAL",
        "BOOL",
    ]
)
_KEYWORD = re.compile(r"\b(?:" + "|".join(_KEYWORDS) + r")\b", re.IGNORECASE)
_DEFDAT_LINE = re.compile(r"^[ \t]*DEFDAT\b", re.IGNORECASE | re.MULTILINE)
_ENDDAT_LINE = re.compile(r"^[ \t]*ENDDAT\b", re.IGNORECASE | re.MULTILINE)


class _Known(NamedTuple):
    """A point the bulk pass read: its frame and configuration, converted with all the others."""

    frame: np.ndarray
    config: tuple


def _bulk_dat(dat: str) -> tuple[str, dict[str, _Known]] | None:
    """The .dat with its plain Cartesian point declarations taken out (lines keep their numbers),
    the points, or None (then the grammar reads it all)."""
    lines = dat.split("\n")
    head, tail = _DEFDAT_LINE.search(dat), _ENDDAT_LINE.search(dat)
    if head is None or tail is None:
        return None
    first, last = dat.count("\n", 0, head.start()) + 1, dat.count("\n", 0, tail.start())
    names: list[str] = []
    rows: list[tuple[str, ...]] = []
    for i in range(first, last):
        m = _E6POS.match(lines[i])
        if m is not None:
            names.append(m.group(1))
            rows.append(m.groups()[1:])
            lines[i] = ""
    if not rows:
        return None
    keys = [n.upper() for n in names]
    if len(set(keys)) != len(keys) or not _KEYWORDS.isdisjoint(keys):
        return None
    xyzabc = ",".join(",".join(r[:6]) for r in rows)
    st = [r for r in rows if r[6] is not None]
    extra = "".join(r[8] for r in rows)
    if NOT_A_NUMBER.search(xyzabc) or NOT_A_NUMBER.search(re.sub(r"(?i)E[1-6][ \t]", "", extra)):
        return None
    from scipy.spatial.transform import Rotation

    try:
        values = np.array(xyzabc.split(","), dtype=np.float64).reshape(-1, 6)
        conf = np.array([v for r in st for v in r[6:8]], dtype=np.float64).reshape(-1, 2).astype(int).tolist()
        if extra:
            np.array(re.split(r"(?i),[ \t]*E[1-6][ \t]+", extra)[1:], dtype=np.float64)
    except ValueError:
        return None
    frames = np.tile(np.eye(4), (len(rows), 1, 1))
    frames[:, :3, :3] = Rotation.from_euler("ZYX", values[:, 3:], degrees=True).as_matrix()
    frames[:, :3, 3] = values[:, :3] / 1000.0
    confs = iter(conf)
    return "\n".join(lines), {
        key: _Known(frames[k], tuple(next(confs)) if rows[k][6] is not None else ()) for k, key in enumerate(keys)
    }


def _bulk_src(src: str) -> tuple[str, dict[str, list]] | None:
    """The .src with its runs of plain PTP/LIN/CIRC lines on point names (and the $APO.CDIS and
    $VEL.CP settings between them) each made one placeholder call in the same place, so the grammar
    still checks where it stands; the runs' lines, or None."""
    lines = src.split("\n")
    runs: dict[str, list] = {}
    used: list[str | None] = []
    current: list | None = None
    for i, ln in enumerate(lines):
        m = _MOTION.match(ln)
        if m is not None:
            used.extend(m.groups()[2:4])
            op: tuple = ("motion", i + 1, m)
        else:
            m = _SET.match(ln)
            if m is None:
                current = None
                continue
            op = ("assign", m.group(2).upper(), float(m.group(3)))
        if current is None:
            key = f"__BULK{len(runs)}__"
            current = runs[key] = []
            lines[i] = m.group(1) + key + "()"
        else:
            lines[i] = ""
        current.append(op)
    if not runs or _KEYWORD.search(" ".join(u for u in used if u)):
        return None
    return "\n".join(lines), runs


def read_krl(src: str, dat: str = "", bulk: bool = True) -> Program:
    """A KRL program's moves from its ``.src`` (and ``.dat``): the first DEF's, calls followed.
    ``bulk``: take the plainest lines out of the grammar's way first (:func:`_bulk_dat`,
    :func:`_bulk_src`); the same result, read by the same code.

    Raises:
        ProgramError: a syntax error (file, line and column) or a point that is declared nowhere.
    """
    src_parser, dat_parser = _parsers()
    points: dict[str, Any] = {}
    found_dat = _bulk_dat(dat) if bulk and dat.strip() else None
    if found_dat is not None:
        points.update(found_dat[1])
    if dat.strip():
        for decl in _parse(dat_parser, found_dat[0] if found_dat else dat, ".dat").children[1:]:
            if isinstance(decl, Tree) and decl.data == "decl":
                names = [c for c in decl.children if isinstance(c, Token) and c.type == "NAME"]
                value = _value(decl.children[-1])
                if isinstance(value, dict):
                    if found_dat is not None and str(names[-1]).upper() in found_dat[1]:
                        return read_krl(src, dat, bulk=False)  # declared twice: the grammar's order decides
                    points[str(names[-1]).upper()] = value
    found_src = _bulk_src(src) if bulk else None
    runs = found_src[1] if found_src is not None else {}
    tree = _parse(src_parser, found_src[0] if found_src is not None else src, ".src")
    procs = {str(p.children[0]).upper(): p for p in tree.children if isinstance(p, Tree) and p.data == "procedure"}
    comments = {i + 1: ln.split(";", 1)[1].strip() for i, ln in enumerate(src.split("\n")) if ";" in ln}
    state: dict[str, Any] = {"base": np.eye(4), "tool": np.eye(4), "cdis": 0.0, "vel": None}
    moves: list[ProgramMove] = []
    unsupported: list[Unsupported] = []

    def point(name: str, line: int, column: int) -> Any:
        found = points.get(name.upper())
        if found is None:
            raise ProgramError(
                f"KRL .src line {line}, column {column}: point {name!r} is declared nowhere", line=line, column=column
            )
        return found

    def grammar_point(node: Any) -> Any:
        v = _value(node)
        return v if isinstance(v, dict) else point(str(v), node.meta.line, node.meta.column)

    def assign(var: str, value: Any) -> None:
        if var == "$BASE":
            state["base"] = _frame(value)
        elif var == "$TOOL":
            state["tool"] = _frame(value)
        elif var == "$APO.CDIS":
            state["cdis"] = float(value) / 1000.0
        elif var == "$VEL.CP":
            state["vel"] = float(value)

    def motion(kind: str, line: int, column: int, approx: str | None, resolve: Any, n_targets: int) -> None:
        """One PTP/LIN/CIRC; ``resolve(i)``: its i-th target (the grammar's and the bulk lines')."""
        if approx not in (None, "C_DIS"):
            unsupported.append(Unsupported(line, column, f"{approx} approximation (taken as exact)"))
        blend = state["cdis"] if approx == "C_DIS" else 0.0
        end = resolve(n_targets - 1)
        label = comments.get(line, "")
        if kind.endswith("_REL"):
            unsupported.append(Unsupported(line, column, f"{kind} (relative motion)"))
            return
        if isinstance(end, _Known):
            frame, config = end.frame, end.config
        else:
            if kind == "PTP" and "X" not in end:  # axes
                joints = np.radians([float(end.get(f"A{i}") or 0.0) for i in range(1, 7)])
                moves.append(ProgramMove("joint", line, joints=joints, blend=blend, label=label))
                return
            frame = _frame(end)
            config = (int(end["S"]), int(end["T"])) if end.get("S") is not None and end.get("T") is not None else ()
        pose = state["base"] @ frame
        if kind == "CIRC":
            via = resolve(0)
            via_frame = via.frame if isinstance(via, _Known) else _frame(via)
            moves.append(
                ProgramMove(
                    "circular", line, pose=pose, via=state["base"] @ via_frame, blend=blend,
                    speed=state["vel"], config=config, label=label,
                )
            )  # fmt: skip
        else:
            speed = state["vel"] if kind == "LIN" else None
            kind_name = "joint" if kind == "PTP" else "linear"
            moves.append(ProgramMove(kind_name, line, pose=pose, blend=blend, speed=speed, config=config, label=label))

    def run_bulk(ops: list) -> None:
        for op in ops:
            if op[0] == "assign":
                assign(op[1], op[2])
                continue
            _, at, m = op
            groups = m.groups()
            names = [(g, k) for k, g in ((3, groups[2]), (4, groups[3])) if g]
            approx = groups[4].upper() if groups[4] else None
            motion(
                groups[1].upper(), at, len(groups[0]) + 1, approx,
                lambda i, names=names, at=at, m=m: point(names[i][0], at, m.start(names[i][1]) + 1), len(names),
            )  # fmt: skip

    def run(proc: Tree, depth: int = 0) -> None:
        for line in proc.children[1:]:
            if not isinstance(line, Tree):
                continue
            if line.data == "assign":
                assign(str(line.children[0]).upper(), _value(line.children[1]))
            elif line.data == "motion":
                kind = str(line.children[0]).upper()
                targets = [c for c in line.children[1:] if not (isinstance(c, Token) and c.type == "APPROX")]
                approx = next(
                    (str(c).upper() for c in line.children if isinstance(c, Token) and c.type == "APPROX"), None
                )
                motion(
                    kind, line.meta.line, line.meta.column, approx,
                    lambda i, targets=targets: grammar_point(targets[i]), len(targets),
                )  # fmt: skip
            elif line.data == "call":
                name = str(line.children[0]).upper()
                if name in runs:
                    run_bulk(runs[name])
                elif name in procs and depth < 20:
                    run(procs[name], depth + 1)
                elif name != "BAS":
                    unsupported.append(Unsupported(line.meta.line, line.meta.column, f"{name}(...)"))
            else:
                unsupported.append(Unsupported(line.meta.line, line.meta.column, str(line.children[0])))

    name = next(iter(procs))
    run(procs[name])
    return finite(Program("krl", name, tuple(moves), state["tool"], state["base"], tuple(unsupported)))


__all__ = ["DAT", "SRC", "read_krl"]
