"""Reading URScript back: a grammar (lark) for the statements and expressions programs hold, and a
small interpreter for the motion: ``def`` programs and the procedures they call, variables,
``p[...]`` poses and joint lists, ``pose_trans``, ``pose_inv``, arithmetic, ``set_tcp``, and the
moves ``movej``, ``movel``, ``movep`` and ``movec`` with their ``a``, ``v``, ``r`` arguments.

Every pose is the TCP in the controller's Base frame. Control flow (``if``, ``while``, threads)
is parsed but not run: its lines are named as not carried over.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from cadpath.errors import ProgramError
from cadpath.programs.moves import Program, ProgramMove, Unsupported, finite

GRAMMAR = r"""
start: _lines? (_item _lines)* _item?
_item: funcdef | stmt
funcdef: "def" NAME "(" [params] ")" ":" _lines body "end"
params: NAME ("," NAME)*
body: (stmt _lines | block _lines)*
block: BLOCK_KW _block_head ":" _lines body _tail? "end"
_block_head: /[^:\n]+/
_tail: ("elif" _block_head ":" _lines body)* ("else" ":" _lines body)?
BLOCK_KW: "if" | "while" | "thread"
?stmt: assign | call | other
assign: SCOPE? NAME "=" expr
SCOPE: "global" | "local"
call: NAME "(" [args] ")"
other: OTHER_KW REST?
REST: /[^\n]+/
OTHER_KW: "return" | "pass" | "break" | "continue" | "halt" | "run" | "join" | "kill"
args: arg ("," arg)*
?arg: kwarg | expr
kwarg: NAME "=" expr
?expr: sum
?sum: product | sum "+" product -> add | sum "-" product -> sub
?product: unary | product "*" unary -> mul | product "/" unary -> div
?unary: atom | "-" unary -> neg
?atom: NUMBER -> number
     | POSE args? "]" -> pose
     | "[" [args] "]" -> vector
     | call
     | STRING -> string
     | "True" -> true
     | "False" -> false
     | NAME -> var
     | "(" expr ")"
POSE.2: "p["
NAME: /(?!(def|end|if|elif|else|while|thread|global|local|True|False)\b)[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /\d+(\.\d*)?([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?/
STRING: /"[^"\n]*"|'[^'\n]*'/
COMMENT: /#[^\n]*/
_lines: (_NL)+
_NL: /\r?\n/
%ignore /[ \t]+/
%ignore COMMENT
%ignore /\\\r?\n/
"""


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR, parser="lalr", propagate_positions=True, maybe_placeholders=False)


def _rotvec(rv: Any) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(rv, dtype=np.float64)).as_matrix()


def _pose(values: Any) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (6,):
        raise ValueError(f"a pose takes 6 numbers, got {len(v)}")
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = _rotvec(v[3:]), v[:3]
    return out


def _inv(t: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


#: Calls that change nothing the motion depends on.
_QUIET = {
    "set_payload", "set_payload_mass", "set_payload_cog", "textmsg", "popup", "sleep", "sync",
    "set_gravity", "set_tool_voltage", "set_digital_out", "set_standard_digital_out", "set_tool_digital_out",
    "set_analog_out", "set_standard_analog_out", "set_configurable_digital_out", "zero_ftsensor",
}  # fmt: skip


class _Run:
    def __init__(self, defs: dict[str, Tree]) -> None:
        self.defs = defs
        self.env: dict[str, Any] = {}
        self.moves: list[ProgramMove] = []
        self.unsupported: list[Unsupported] = []
        self.tool = np.eye(4)
        self.frame: np.ndarray | None = None
        self.depth = 0
        self.comments: dict[int, str] = {}

    def note(self, node: Any, text: str) -> None:
        meta = getattr(node, "meta", None)
        line, col = (meta.line, meta.column) if meta is not None and not meta.empty else (0, 0)
        self.unsupported.append(Unsupported(line, col, text))

    # -- expressions ---------------------------------------------------------------------------

    def value(self, node: Any) -> Any:
        if isinstance(node, Token):
            return float(node) if node.type == "NUMBER" else self.env.get(str(node))
        kind = node.data
        if kind == "number":
            return float(node.children[0])
        if kind == "string":
            return str(node.children[0])[1:-1]
        if kind == "true":
            return True
        if kind == "false":
            return False
        if kind == "var":
            name = str(node.children[0])
            if name not in self.env:
                raise ProgramError(
                    f"line {node.meta.line}: {name!r} is used before it is set",
                    line=node.meta.line,
                    column=node.meta.column,
                )
            return self.env[name]
        if kind == "neg":
            return -self.value(node.children[0])
        if kind in ("add", "sub", "mul", "div"):
            a, b = (self.value(c) for c in node.children)
            return {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide}[kind](a, b)
        if kind == "vector":
            items = self.args(node.children[0]) if node.children else ([], {})
            return np.asarray(items[0], dtype=np.float64)
        if kind == "pose":
            values = self.args(node.children[1])[0] if len(node.children) > 1 else []
            try:
                return _pose(values)
            except ValueError as err:
                raise ProgramError(
                    f"line {node.meta.line}, column {node.meta.column}: {err}",
                    line=node.meta.line,
                    column=node.meta.column,
                ) from None
        if kind == "call":
            return self.call(node, expression=True)
        raise ProgramError(f"line {node.meta.line}: an expression this reader does not evaluate", line=node.meta.line)

    def args(self, node: Any) -> tuple[list[Any], dict[str, Any]]:
        pos: list[Any] = []
        kw: dict[str, Any] = {}
        children = node.children if isinstance(node, Tree) and node.data == "args" else [node]
        for c in children:
            if isinstance(c, Tree) and c.data == "kwarg":
                kw[str(c.children[0])] = self.value(c.children[1])
            else:
                pos.append(self.value(c))
        return pos, kw

    # -- statements ------------------------------------------------------------------------------

    def call(self, node: Tree, expression: bool = False) -> Any:
        name = str(node.children[0])
        pos, kw = self.args(node.children[1]) if len(node.children) > 1 else ([], {})
        line = node.meta.line
        if name == "pose_trans":
            return pos[0] @ pos[1]
        if name == "pose_inv":
            return _inv(pos[0])
        if name in ("d2r", "r2d"):
            return np.radians(pos[0]) if name == "d2r" else np.degrees(pos[0])
        if name == "set_tcp":
            self.tool = pos[0]
            return None
        if name in ("movej", "movel", "movep"):
            target = pos[0]
            blend = float(kw.get("r", pos[4] if len(pos) > 4 else 0.0))
            speed = kw.get("v", pos[2] if len(pos) > 2 else None)
            if name == "movej":
                joints = np.asarray(target, dtype=np.float64) if np.shape(target) == (6,) else None
                pose = target if np.shape(target) == (4, 4) else None
                self.moves.append(
                    ProgramMove("joint", line, pose=pose, joints=joints, blend=blend, label=self.comment(line))
                )
            else:
                self.moves.append(
                    ProgramMove(
                        "linear",
                        line,
                        pose=target,
                        blend=blend,
                        speed=None if speed is None else float(speed),
                        label=self.comment(line),
                    )
                )
            return None
        if name == "movec":
            speed = kw.get("v", pos[3] if len(pos) > 3 else None)
            self.moves.append(
                ProgramMove(
                    "circular", line, pose=pos[1], via=pos[0], blend=float(kw.get("r", 0.0)),
                    speed=None if speed is None else float(speed), label=self.comment(line),
                )
            )  # fmt: skip
            return None
        if name in self.defs:
            if self.depth > 20:
                raise ProgramError(f"line {line}: procedure {name!r} calls itself too deep", line=line)
            self.depth += 1
            self.body(self.defs[name].children[-1])
            self.depth -= 1
            return None
        if name in _QUIET:
            return None
        self.note(node, f"{name}(...)")
        return None

    def comment(self, line: int) -> str:
        return self.comments.get(line, "")

    def stmt(self, node: Tree) -> None:
        if node.data == "assign":
            name = next(c for c in node.children if isinstance(c, Token) and c.type == "NAME")
            self.env[str(name)] = self.value(node.children[-1])
            if self.frame is None and np.shape(self.env[str(name)]) == (4, 4):
                self.frame = self.env[str(name)]
        elif node.data == "call":
            self.call(node)
        elif node.data == "block":
            self.note(node, f"{node.children[0]} block")
        else:
            self.note(node, " ".join(str(c) for c in node.children).strip())

    def body(self, node: Tree) -> None:
        for child in node.children:
            self.stmt(child)


def read_urscript(text: str) -> Program:
    """A URScript program's moves (see the module's docstring); the plainest programs take the
    fast reader (:mod:`cadpath.programs.fast`), which gives the same.

    Raises:
        ProgramError: a syntax error (with its line and column) or a variable used before it is set.
    """
    from cadpath.programs.fast import fast_urscript

    found = fast_urscript(text)
    return finite(found) if found is not None else read_urscript_grammar(text)


def read_urscript_grammar(text: str) -> Program:
    """:func:`read_urscript` by the grammar alone."""
    try:
        tree: Any = _parser().parse(text if text.endswith("\n") else text + "\n")
    except (UnexpectedCharacters, UnexpectedToken, UnexpectedEOF, UnexpectedInput) as err:
        line, col = getattr(err, "line", None), getattr(err, "column", None)
        got = getattr(err, "token", None) or getattr(err, "char", None)
        raise ProgramError(
            f"URScript line {line}, column {col}: syntax error" + (f" at {str(got)!r}" if got else ""),
            line=line,
            column=col,
        ) from None
    defs = {str(d.children[0]): d for d in tree.children if isinstance(d, Tree) and d.data == "funcdef"}
    run = _Run(defs)
    top = Tree("body", [c for c in tree.children if isinstance(c, Tree) and c.data != "funcdef"])
    run.comments = {i + 1: ln.split("#", 1)[1].strip() for i, ln in enumerate(text.splitlines()) if "#" in ln}
    run.body(top)
    # the program: "main" if there is one, else the last def (helpers usually come first)
    main = "main" if "main" in defs else next(reversed(defs), None)
    if main is not None and not run.moves:
        run.body(defs[main].children[-1])
    return finite(
        Program(
            "urscript",
            main or "",
            tuple(run.moves),
            run.tool,
            run.frame if run.frame is not None else np.eye(4),
            tuple(run.unsupported),
        )
    )


__all__ = ["GRAMMAR", "read_urscript", "read_urscript_grammar"]
