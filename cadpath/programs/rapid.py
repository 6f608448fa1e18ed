"""Reading ABB RAPID back: a grammar (lark) for modules (declarations, procedures, instructions,
assignments, aggregates; keywords in any case, ``!`` comments) and the motion it commands:
``MoveL``, ``MoveJ``, ``MoveC``, ``MoveAbsJ`` (and their ``\\WObj``), robtarget, jointtarget,
tooldata, wobjdata, speeddata and zonedata declarations (CONST, PERS, VAR), procedure calls into
the same module.

Poses are composed as the controller does: the TCP in the work object's user frame (wobjdata's
uframe and oframe), in the robot's base frame. Blocks (IF, WHILE, FOR, TEST) are parsed but not
run; their lines are named as not carried over.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import numpy as np
from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from cadpath.errors import ProgramError
from cadpath.programs.moves import NOT_A_NUMBER, Program, ProgramMove, Unsupported, finite

GRAMMAR = r"""
start: _MODULE NAME modattr? item* _ENDMODULE
modattr: "(" NAME ("," NAME)* ")"
?item: decl | proc
decl: _LOCAL? storage NAME NAME dims? (":=" value)? ";"
storage: _TASK? STORAGE
dims: "{" value ("," value)* "}"
proc: _LOCAL? _PROC NAME "(" params? ")" stmt* _ENDPROC
params: /[^)]+/
?stmt: instr | assign | block
instr: NAME [arg (","? arg)*] ";"
?arg: value | switch
switch: "\\" NAME (":=" value)?
assign: NAME ":=" value ";"
block: BLOCK_OPEN CONDITION BLOCK_THEN stmt* (_ELSE stmt*)? BLOCK_CLOSE
CONDITION: /[^;\n]+?(?=\s(?i:THEN|DO)\b)/
BLOCK_OPEN: /(?i:IF|WHILE|FOR)\b/
BLOCK_THEN: /(?i:THEN|DO)\b/
BLOCK_CLOSE: /(?i:ENDIF|ENDWHILE|ENDFOR)\b/
_ELSE: /(?i:ELSE)\b/
?value: aggregate | NUMBER -> number | "-" value -> neg | STRING -> string | func | NAME -> name
aggregate: "[" [value ("," value)*] "]"
func: NAME "(" [value ("," value)*] ")"
_MODULE: /(?i:MODULE)\b/
_ENDMODULE: /(?i:ENDMODULE)\b/
_PROC: /(?i:PROC)\b/
_ENDPROC: /(?i:ENDPROC)\b/
_LOCAL: /(?i:LOCAL)\b/
_TASK: /(?i:TASK)\b/
STORAGE: /(?i:CONST|PERS|VAR)\b/
NAME: /(?!(?i:MODULE|ENDMODULE|PROC|ENDPROC|LOCAL|TASK|CONST|PERS|VAR|IF|WHILE|FOR|THEN|DO|ELSE|ENDIF|ENDWHILE|ENDFOR)\b)[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /\d+(\.\d*)?([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?/
STRING: /"[^"]*"/
COMMENT: /![^\n]*/
%ignore /\s+/
%ignore COMMENT
"""


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR, parser="lalr", propagate_positions=True, maybe_placeholders=False)


def _quat(w: float, x: float, y: float, z: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat([x, y, z, w]).as_matrix()


def _pose(pos: Any, quat: Any) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = _quat(*(float(v) for v in quat))
    out[:3, 3] = np.asarray(pos, dtype=np.float64) / 1000.0
    return out


_QUIET = {"confj", "confl", "singarea", "accset", "velset", "tpwrite", "tperase", "waittime", "stop", "set", "reset"}


class _Run:
    def __init__(self, decls: dict[str, tuple[str, Any]], procs: dict[str, Tree]) -> None:
        self.decls, self.procs = decls, procs
        self.moves: list[ProgramMove] = []
        self.unsupported: list[Unsupported] = []
        self.tool = np.eye(4)
        self.frame = np.eye(4)
        self.depth = 0
        self.bulk: dict[str, list[tuple[int, re.Match[str]]]] = {}
        self.comments: dict[int, str] = {}

    def note(self, node: Tree, text: str) -> None:
        self.unsupported.append(Unsupported(node.meta.line, node.meta.column, text))

    def lookup(self, node: Any) -> tuple[str, Any]:
        """(type, value) of an argument: a declared name or an inline aggregate."""
        if isinstance(node, Tree) and node.data == "name":
            return self.lookup_name(str(node.children[0]), node.meta.line, node.meta.column)
        return "", _value(node)

    def lookup_name(self, name: str, line: int, column: int) -> tuple[str, Any]:
        key = name.lower()
        if key in self.decls:
            return self.decls[key]
        if key in ("fine", "z0"):
            return "zonedata", None if key == "fine" else 0.0
        if key.startswith("z") and key[1:].isdigit():
            return "zonedata", float(key[1:]) / 1000.0
        if key.startswith("v") and key[1:].isdigit():
            return "speeddata", float(key[1:]) / 1000.0
        if key == "tool0":
            return "tooldata", np.eye(4)
        if key == "wobj0":
            return "wobjdata", np.eye(4)
        raise ProgramError(f"RAPID line {line}, column {column}: {name!r} is not declared", line=line, column=column)

    def instr(self, node: Tree) -> None:
        name = str(node.children[0])
        key = name.lower()
        args = node.children[1:]
        plain = [a for a in args if not (isinstance(a, Tree) and a.data == "switch")]
        switches = {
            str(a.children[0]).lower(): (a.children[1] if len(a.children) > 1 else None)
            for a in args
            if isinstance(a, Tree) and a.data == "switch"
        }
        line = node.meta.line
        if key in ("movel", "movej", "movec", "moveabsj"):
            n_points = 2 if key == "movec" else 1
            points = [self.lookup(a)[1] for a in plain[:n_points]]
            speed = self.lookup(plain[n_points])[1] if len(plain) > n_points else None
            zone = self.lookup(plain[n_points + 1])[1] if len(plain) > n_points + 1 else None
            tool = self.lookup(plain[n_points + 2])[1] if len(plain) > n_points + 2 else np.eye(4)
            wobj = (
                self.lookup(switches["wobj"])[1] if "wobj" in switches and switches["wobj"] is not None else np.eye(4)
            )
            self.move(key, line, points, speed, zone, tool, wobj)
            return
        if key in self.bulk:
            known: dict[tuple, tuple] = {}  # speed, zone, tool and work object of this run, looked up once
            identity = np.eye(4)
            for at, m in self.bulk[key]:
                groups = m.groups()
                try:
                    points = [self._bulk_point(g) for g in groups[2:4] if g]
                    rest = groups[4:8]
                    if rest not in known:
                        w = rest[3]
                        known[rest] = (
                            *(self.lookup_name(g, 0, 0)[1] for g in rest[:3]),
                            identity if w is None else self.lookup_name(w, 0, 0)[1],
                        )
                except ProgramError:  # name where: the column from the line, in the grammar's order
                    for g in range(3, 9):
                        if m.group(g):
                            self.lookup_name(m.group(g), at, m.start(g) + 1)
                    raise
                speed, zone, tool, wobj = known[rest]
                self.move(groups[1].lower(), at, points, speed, zone, tool, wobj)
            return
        if key in self.procs:
            if self.depth > 20:
                raise ProgramError(f"RAPID line {line}: {name!r} calls itself too deep", line=line)
            self.depth += 1
            self.body(self.procs[key])
            self.depth -= 1
            return
        if key in _QUIET:
            return
        self.note(node, name)

    def _bulk_point(self, name: str) -> Any:
        found = self.decls.get(name.lower())
        return found[1] if found is not None and found[0] == "robtarget" else self.lookup_name(name, 0, 0)[1]

    def move(self, key: str, line: int, points: list, speed: Any, zone: Any, tool: Any, wobj: Any) -> None:
        """One motion instruction with its arguments looked up (the grammar's and the bulk lines')."""
        self.tool = tool
        self.frame = wobj
        zone_m = 0.0 if zone is None else float(zone)
        label = self.comments.get(line, "")
        if key == "moveabsj":
            self.moves.append(ProgramMove("joint", line, joints=np.radians(points[0]), blend=zone_m, label=label))
            return
        (end_pose, conf) = points[-1]
        pose = wobj @ end_pose
        if key == "movec":
            via = wobj @ points[0][0]
            self.moves.append(
                ProgramMove("circular", line, pose=pose, via=via, blend=zone_m, speed=speed, config=conf, label=label)
            )
        else:
            kind = "joint" if key == "movej" else "linear"
            speed = speed if kind == "linear" else None
            self.moves.append(ProgramMove(kind, line, pose=pose, blend=zone_m, speed=speed, config=conf, label=label))

    def body(self, proc: Tree) -> None:
        for stmt in proc.children[1:]:
            if isinstance(stmt, Token):
                continue
            if stmt.data == "instr":
                self.instr(stmt)
            elif stmt.data == "params":
                continue
            else:
                self.note(stmt, "a block" if stmt.data == "block" else stmt.data)


def _value(node: Any) -> Any:
    if isinstance(node, Token):
        return str(node)
    kind = node.data
    if kind == "number":
        return float(node.children[0])
    if kind == "neg":
        value = _value(node.children[0])
        if not isinstance(value, float):
            line, column = getattr(node.meta, "line", 0), getattr(node.meta, "column", 0)
            raise ProgramError(
                f"RAPID line {line}, column {column}: a minus sign before a value that is not a number",
                line=line,
                column=column,
            )
        return -value
    if kind == "string":
        return str(node.children[0])[1:-1]
    if kind == "aggregate":
        return [_value(c) for c in node.children]
    if kind == "name":
        return str(node.children[0])
    if kind == "func":
        return [_value(c) for c in node.children[1:]]
    raise ValueError(kind)


def _typed(kind: str, value: Any, line: int) -> Any:
    """A declaration's value in the reader's terms."""
    try:
        if kind == "robtarget":
            trans, rot, conf = value[0], value[1], value[2]
            return _pose(trans, rot), tuple(int(v) for v in conf)
        if kind == "jointtarget":
            return [float(v) for v in value[0]]
        if kind == "tooldata":
            return _pose(value[1][0], value[1][1])
        if kind == "wobjdata":
            return _pose(value[3][0], value[3][1]) @ _pose(value[4][0], value[4][1])
        if kind == "speeddata":
            return float(value[0]) / 1000.0
        if kind == "zonedata":
            return float(value[1]) / 1000.0 if str(value[0]).upper() == "FALSE" else 0.0
    except (IndexError, TypeError, ValueError) as err:
        raise ProgramError(f"RAPID line {line}: a {kind} value this reader cannot read ({err})", line=line) from None
    return value


_N = r"-?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_KEYWORDS = frozenset(
    [
        "MODULE",
        "ENDMODULE",
        "PROC",
        "ENDPROC",
        "LOCAL",
        "TASK",
        "CONST",
        "PERS",
        "VAR",
        "IF",
        "WHILE",
        "FOR",
        "THEN",
        "DO",
        "ELSE",
        "ENDIF",
        "ENDWHILE",
        "ENDFOR",
    ]
)
_W = r"[A-Za-z_][A-Za-z0-9_]*"
_ROBTARGET = re.compile(
    rf"[ \t]*(?:LOCAL[ \t]+)?(?:TASK[ \t]+)?(?:CONST|PERS|VAR)[ \t]+robtarget[ \t]+({_W})[ \t]*:=[ \t]*\[[ \t]*"
    r"\[([^\[\]]*)\][ \t]*,[ \t]*\[([^\[\]]*)\][ \t]*,[ \t]*\[([^\[\]]*)\][ \t]*,[ \t]*\[([^\[\]]*)\][ \t]*\][ \t]*;"
    r"[ \t]*(?:!.*)?$",
    re.IGNORECASE,
)
_MOVE = re.compile(
    rf"([ \t]*)(MoveL|MoveJ)[ \t]+({_W})[ \t]*,[ \t]*()({_W})[ \t]*,[ \t]*({_W})[ \t]*,[ \t]*({_W})"
    rf"[ \t]*(?:\\[ \t]*WObj[ \t]*:=[ \t]*({_W}))?[ \t]*;[ \t]*(?:!.*)?$",
    re.IGNORECASE,
)
_MOVEC = re.compile(
    rf"([ \t]*)(MoveC)[ \t]+({_W})[ \t]*,[ \t]*({_W})[ \t]*,[ \t]*({_W})[ \t]*,[ \t]*({_W})[ \t]*,[ \t]*({_W})"
    rf"[ \t]*(?:\\[ \t]*WObj[ \t]*:=[ \t]*({_W}))?[ \t]*;[ \t]*(?:!.*)?$",
    re.IGNORECASE,
)
_STRING = re.compile(r'"[^"]*"')
_MODULE_LINE = re.compile(r"\s*MODULE\b", re.IGNORECASE)
_PROC_LINE = re.compile(r"^[ \t]*(?:LOCAL\s+)?PROC\b", re.IGNORECASE | re.MULTILINE)


def _ends(line: str, closed: bool) -> bool:
    """Whether the statements end with this line ("!" comments and strings aside), given whether
    they ended before it."""
    code = _STRING.sub('""', line).split("!", 1)[0].rstrip() if '"' in line else line.split("!", 1)[0].rstrip()
    return closed if not code else code.endswith(";")


def _bulk(text: str) -> tuple[str, dict[str, tuple[str, Any]], dict[str, list]] | None:
    """The text with its plainest lines taken out (robtarget declarations between MODULE and the
    first PROC; MoveL, MoveJ and MoveC on declared names), their values and moves, or None when
    nothing could be taken out. Each run of move lines becomes one placeholder instruction in the
    same place, so the grammar still checks where it stands; lines keep their numbers. The
    interpretation is the grammar's own (:meth:`_Run.move`), so the result is the same.
    """
    lines = text.split("\n")
    if any(ln.count('"') % 2 for ln in lines):  # a string across lines: leave it all to the grammar
        return None
    start = next((i for i, ln in enumerate(lines) if _MODULE_LINE.match(ln)), None)
    if start is None:
        return None
    at = _PROC_LINE.search(text)
    first_proc = len(lines) if at is None else text.count("\n", 0, at.start())
    names: list[str] = []
    rows: list[tuple[str, ...]] = []
    closed = False  # the statement before this line ended with ";" (a bulk line must start a statement)
    for i in range(start + 1, first_proc):
        m = _ROBTARGET.match(lines[i]) if closed else None
        if m is not None:
            names.append(m.group(1))
            rows.append(m.groups()[1:5])
            lines[i] = ""
        else:
            closed = _ends(lines[i], closed)
    decls: dict[str, tuple[str, Any]] = {}
    if rows:
        trans, quat, conf, extax = (",".join(col) for col in zip(*rows, strict=True))
        shapes = all(r[0].count(",") == 2 and r[1].count(",") == 3 and r[2].count(",") == 3 for r in rows) and all(
            r[3].count(",") == 5 for r in rows
        )
        if not shapes or NOT_A_NUMBER.search(trans + quat + conf + extax):
            return None
        from scipy.spatial.transform import Rotation

        try:
            xyz = np.array(trans.split(","), dtype=np.float64).reshape(-1, 3)
            wxyz = np.array(quat.split(","), dtype=np.float64).reshape(-1, 4)
            np.array(extax.split(","), dtype=np.float64)
            confs = [tuple(c) for c in np.array(conf.split(","), dtype=np.int64).reshape(-1, 4).tolist()]
        except ValueError:  # "1e", "--5", "1.0" as an integer: the grammar says what it makes of it
            return None
        poses = np.tile(np.eye(4), (len(rows), 1, 1))
        poses[:, :3, :3] = Rotation.from_quat(wxyz[:, [1, 2, 3, 0]]).as_matrix()
        poses[:, :3, 3] = xyz / 1000.0
        keys = [n.lower() for n in names]
        if len(set(keys)) != len(keys) or not _KEYWORDS.isdisjoint(n.upper() for n in names):
            return None
        decls = {key: ("robtarget", (poses[k], confs[k])) for k, key in enumerate(keys)}
    runs: dict[str, list] = {}
    used: set[str | None] = set()
    current: list | None = None
    closed = False
    for i in range(first_proc, len(lines)):
        ln = lines[i]
        m = (_MOVE.match(ln) or _MOVEC.match(ln)) if closed else None
        if m is None:
            current = None
            closed = _ends(ln, closed)
            continue
        used.update(m.groups()[2:8])
        if current is None:
            key = f"__bulk{len(runs)}__"
            current = runs[key] = []
            lines[i] = m.group(1) + key + ";"
        else:
            lines[i] = ""
        current.append((i + 1, m))
    if not _KEYWORDS.isdisjoint(n.upper() for n in used if n):
        return None
    if not decls and not runs:
        return None
    return "\n".join(lines), decls, runs


def read_rapid(text: str, bulk: bool = True) -> Program:
    """A RAPID module's moves: the first procedure's (``main`` if there is one), calls followed.
    ``bulk``: take the plainest lines out of the grammar's way first (:func:`_bulk`); the same result.

    Raises:
        ProgramError: a syntax error (line and column), an undeclared name, a value of the wrong shape.
    """
    found = _bulk(text) if bulk else None
    parsed, bulk_decls, runs = found if found is not None else (text, {}, {})
    try:
        tree: Any = _parser().parse(parsed)
    except UnexpectedInput as err:
        line, col = getattr(err, "line", None), getattr(err, "column", None)
        raise ProgramError(f"RAPID line {line}, column {col}: syntax error", line=line, column=col) from None
    decls: dict[str, tuple[str, Any]] = dict(bulk_decls)
    procs: dict[str, Tree] = {}
    for item in tree.children[1:]:
        if not isinstance(item, Tree):
            continue
        if item.data == "decl":
            names = [c for c in item.children if isinstance(c, Token) and c.type == "NAME"]
            kind, name = str(names[0]).lower(), str(names[1])
            values = [c for c in item.children if isinstance(c, Tree) and c.data not in ("storage", "dims")]
            value = _value(values[0]) if values else None
            if name.lower() in bulk_decls:  # declared twice: the grammar's order decides
                return read_rapid(text, bulk=False)
            decls[name.lower()] = (kind, _typed(kind, value, item.meta.line) if value is not None else None)
        elif item.data == "proc":
            procs[str(item.children[0]).lower()] = item
    run = _Run(decls, procs)
    run.bulk = runs
    run.comments = {i + 1: ln.split("!", 1)[1].strip() for i, ln in enumerate(text.split("\n")) if "!" in ln}
    main = "main" if "main" in procs else next(iter(procs), None)
    if main is not None:
        run.body(procs[main])
    return finite(
        Program("rapid", str(tree.children[0]), tuple(run.moves), run.tool, run.frame, tuple(run.unsupported))
    )


__all__ = ["GRAMMAR", "read_rapid"]
