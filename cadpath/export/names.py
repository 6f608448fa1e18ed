"""Valid identifiers for each robot language, made from a path's and a frame's names.

Every generated name is ASCII letters, digits and ``_``, starts with a letter, fits the language's
length limit, is no reserved word or built-in of the language (compared case-insensitively for
RAPID and KRL, which ignore case), and no two generated names of one program collide.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

#: Longest identifier each language accepts.
MAX_LENGTH = {"urscript": 63, "rapid": 32, "krl": 24}

_URSCRIPT_WORDS = [
    "def",
    "end",
    "if",
    "elif",
    "else",
    "while",
    "for",
    "in",
    "return",
    "thread",
    "run",
    "join",
    "kill",
    "halt",
    "sec",
    "global",
    "local",
    "and",
    "or",
    "not",
    "xor",
    "True",
    "False",
    "None",
    "break",
    "continue",
    "pass",
    "enter_critical",
    "exit_critical",
    "movej",
    "movel",
    "movep",
    "movec",
    "servoj",
    "servoc",
    "speedj",
    "speedl",
    "stopj",
    "stopl",
    "sleep",
    "sync",
    "textmsg",
    "popup",
    "set_tcp",
    "get_tcp_offset",
    "set_payload",
    "set_payload_mass",
    "set_payload_cog",
    "set_tool_voltage",
    "set_gravity",
    "pose_trans",
    "pose_inv",
    "pose_add",
    "pose_sub",
    "pose_dist",
    "pose_interpolate",
    "get_actual_tcp_pose",
    "get_actual_joint_positions",
    "get_target_tcp_pose",
    "get_forward_kin",
    "get_inverse_kin",
    "is_within_safety_limits",
    "p",
    "interpolate_pose",
    "point_dist",
    "norm",
    "sqrt",
    "sin",
    "cos",
    "tan",
    "atan2",
    "pow",
    "floor",
    "ceil",
    "d2r",
    "r2d",
    "length",
    "to_num",
    "to_str",
    "rpy2rotvec",
    "rotvec2rpy",
    "set_digital_out",
    "get_digital_in",
    "set_standard_digital_out",
    "force_mode",
    "end_force_mode",
    "zero_ftsensor",
    "freedrive_mode",
    "end_freedrive_mode",
    "teach_mode",
    "end_teach_mode",
    "frame",
    "tcp",
    "home",
]

_RAPID_WORDS = [
    "ALIAS",
    "AND",
    "BACKWARD",
    "CASE",
    "CONNECT",
    "CONST",
    "DEFAULT",
    "DIV",
    "DO",
    "ELSE",
    "ELSEIF",
    "ENDFOR",
    "ENDFUNC",
    "ENDIF",
    "ENDMODULE",
    "ENDPROC",
    "ENDRECORD",
    "ENDTEST",
    "ENDTRAP",
    "ENDWHILE",
    "ERROR",
    "EXIT",
    "FALSE",
    "FOR",
    "FROM",
    "FUNC",
    "GOTO",
    "IF",
    "INOUT",
    "LOCAL",
    "MOD",
    "MODULE",
    "NOSTEPIN",
    "NOT",
    "NOVIEW",
    "OR",
    "PERS",
    "PROC",
    "RAISE",
    "READONLY",
    "RECORD",
    "RETRY",
    "RETURN",
    "STEP",
    "SYSMODULE",
    "TEST",
    "THEN",
    "TO",
    "TRAP",
    "TRUE",
    "TRYNEXT",
    "UNDO",
    "VAR",
    "VIEWONLY",
    "WHILE",
    "WITH",
    "XOR",
    "main",
    "MoveL",
    "MoveJ",
    "MoveC",
    "MoveAbsJ",
    "MoveLDO",
    "MoveJDO",
    "ConfL",
    "ConfJ",
    "SingArea",
    "AccSet",
    "VelSet",
    "WaitTime",
    "Stop",
    "robtarget",
    "jointtarget",
    "tooldata",
    "wobjdata",
    "speeddata",
    "zonedata",
    "loaddata",
    "confdata",
    "pose",
    "pos",
    "orient",
    "num",
    "bool",
    "string",
    "fine",
    "tool0",
    "wobj0",
    "load0",
    "z0",
    "z1",
    "z5",
    "z10",
    "z20",
    "v5",
    "v10",
    "v20",
    "v50",
    "v100",
    "v200",
    "v500",
    "v1000",
    "vmax",
    "Offs",
    "RelTool",
    "CRobT",
    "CJointT",
    "TPWrite",
    "TPErase",
]

_KRL_WORDS = [
    "DEF",
    "END",
    "DEFDAT",
    "ENDDAT",
    "DEFFCT",
    "ENDFCT",
    "IF",
    "THEN",
    "ELSE",
    "ENDIF",
    "FOR",
    "TO",
    "STEP",
    "ENDFOR",
    "WHILE",
    "ENDWHILE",
    "REPEAT",
    "UNTIL",
    "LOOP",
    "ENDLOOP",
    "SWITCH",
    "CASE",
    "DEFAULT",
    "ENDSWITCH",
    "GOTO",
    "HALT",
    "WAIT",
    "SEC",
    "INTERRUPT",
    "TRIGGER",
    "WHEN",
    "DISTANCE",
    "DELAY",
    "DO",
    "DECL",
    "GLOBAL",
    "PUBLIC",
    "CONST",
    "STRUC",
    "ENUM",
    "SIGNAL",
    "CHANNEL",
    "EXT",
    "EXTFCT",
    "RETURN",
    "CONTINUE",
    "EXIT",
    "BRAKE",
    "RESUME",
    "TRUE",
    "FALSE",
    "AND",
    "OR",
    "NOT",
    "EXOR",
    "B_AND",
    "B_OR",
    "B_NOT",
    "B_EXOR",
    "IN",
    "OUT",
    "LIN",
    "PTP",
    "CIRC",
    "LIN_REL",
    "PTP_REL",
    "CIRC_REL",
    "SPLINE",
    "SPL",
    "SLIN",
    "SCIRC",
    "SPTP",
    "ENDSPLINE",
    "BAS",
    "INI",
    "INT",
    "REAL",
    "BOOL",
    "CHAR",
    "FRAME",
    "POS",
    "E6POS",
    "AXIS",
    "E6AXIS",
    "HOME",
    "XHOME",
    "C_DIS",
    "C_PTP",
    "C_ORI",
    "C_VEL",
    "ON",
    "ERROR",
]

RESERVED = {
    "urscript": frozenset(_URSCRIPT_WORDS),
    "rapid": frozenset(w.lower() for w in _RAPID_WORDS),
    "krl": frozenset(w.lower() for w in _KRL_WORDS),
}
_CASE_SENSITIVE = {"urscript": True, "rapid": False, "krl": False}


def ascii_identifier(text: str, fallback: str) -> str:
    """``text`` as ASCII letters, digits and single ``_`` (accents dropped, ß as ss), or ``fallback``."""
    text = text.replace("ß", "ss").replace("ẞ", "SS")
    plain = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    out = "".join(c if c.isalnum() else "_" for c in plain)
    while "__" in out:
        out = out.replace("__", "_")
    out = out.strip("_")
    if not out:
        return fallback
    return out if out[0].isalpha() else f"{fallback}_{out}"


@dataclass
class Namer:
    """Hands out unique valid identifiers for one program in one language."""

    language: str

    def __post_init__(self) -> None:
        if self.language not in MAX_LENGTH:
            raise ValueError(f"language must be one of {', '.join(MAX_LENGTH)}, got {self.language!r}")
        self.taken: set[str] = set()
        self.origin: dict[str, str] = {}
        """Generated name -> the name it was made from (for the file's header)."""

    def _key(self, name: str) -> str:
        return name if _CASE_SENSITIVE[self.language] else name.lower()

    def free(self, name: str) -> bool:
        """Whether ``name`` is neither reserved nor already handed out."""
        key = self._key(name)
        return key not in RESERVED[self.language] and key not in self.taken

    def reserve(self, name: str) -> None:
        """Mark a fixed name of the generated code (e.g. a point-name pattern) as taken."""
        self.taken.add(self._key(name))

    def name(self, source: str, fallback: str, *, suffix: str = "") -> str:
        """A unique valid identifier from ``source`` (with ``suffix`` appended, kept whole)."""
        limit = MAX_LENGTH[self.language] - len(suffix)
        base = ascii_identifier(source, fallback)[:limit].rstrip("_") or fallback
        candidate = base + suffix
        i = 2
        while not self.free(candidate):
            tag = f"_{i}"
            candidate = base[: limit - len(tag)].rstrip("_") + tag + suffix
            i += 1
        self.taken.add(self._key(candidate))
        if candidate != source:
            self.origin[candidate] = source
        return candidate

    def header(self) -> list[str]:
        """Lines saying which generated name came from which original name."""
        return [f"name {new} is from {old!a}" for new, old in self.origin.items()]


def point_prefix(names: Namer, options: tuple[str, ...] = ("p", "pt", "cp", "xp")) -> str:
    """A prefix whose ``prefix<digits>`` names collide with no name handed out or reserved."""
    for prefix in options:
        pattern = re.compile(rf"{prefix}(\d+v?|c\d+_\d+v?|app|ret|home)", re.IGNORECASE)
        if not any(pattern.fullmatch(t) for t in names.taken) and names.free(f"{prefix}0"):
            return prefix
    raise AssertionError("no free point prefix")  # the names handed out before are few
