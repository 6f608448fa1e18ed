"""KUKA KRL programs: a ``.src`` with the BASE and TOOL frames, PTP, LIN and CIRC moves, a ``.dat`` of E6POS."""

from __future__ import annotations

import numpy as np

from cadpath.export.format import Format
from cadpath.export.job import ExportJob
from cadpath.export.motion import Move, blend_radii, named_points
from cadpath.export.names import Language, Namer, point_prefix
from cadpath.export.program import ProgramWriter
from cadpath.export.rotations import euler_zyx_deg

SEPARATOR = ";=== cadpath: end of .src, start of .dat ===\n"
_MM = 1000.0
_DIGITS = 6  # positions [mm]
_APO_QUANTUM = 1e-3  # approximation distances [mm], printed with 3 decimals


_WORDS = [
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
#: The language's rules for identifiers.
LANGUAGE = Language.of("krl", 24, _WORDS, case_sensitive=False)


def _frames(poses: np.ndarray) -> list[str]:
    """``{X,Y,Z,A,B,C}`` of poses (N, 4, 4): mm and degrees, converted in one batch and formatted
    from Python floats."""
    abc = euler_zyx_deg(poses[:, :3, :3]).tolist()
    xyz = (poses[:, :3, 3] * _MM).tolist()
    return [
        f"{{X {x:.6f},Y {y:.6f},Z {z:.6f},A {a:.9f},B {b:.9f},C {c:.9f}}}"
        for (x, y, z), (a, b, c) in zip(xyz, abc, strict=True)
    ]


def _frame(pose: np.ndarray) -> str:
    return _frames(pose[None])[0]


_E6 = ",E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}"


class _Src(ProgramWriter):
    """The ``.src``: ``$BASE`` (the work frame relative to the robot's base frame), ``$TOOL``, a
    ``PTP`` to the approach point, ``LIN`` and ``CIRC`` moves with ``C_DIS``.

    Checked on a KUKA arm (:attr:`ExportJob.arm`), every E6POS carries the Status and Turn of its
    checked joints (:func:`cadpath.robot.configuration.kuka_status_turn`) and ``$TOOL`` is given in
    KUKA's flange frame; without an arm, no Status and Turn (the controller keeps its configuration).
    ``$APO.CDIS`` (mm) is set before each move whose approximation distance changes; it is rounded
    down at the printed precision and at most half the distance to each neighbouring move's end,
    and the approach point, the first and last target and the retract point are reached exactly.
    """

    comment = ";"

    def __init__(self, job: ExportJob) -> None:
        super().__init__(job, Namer(LANGUAGE))
        self.prog = self.names.name(job.name, "path")
        self.pp = point_prefix(self.names, ("XP", "XPT", "XCP"))
        ends = np.round(np.stack([m.pose[:3, 3] for m in self.moves]) * _MM, _DIGITS)
        self.radii = blend_radii(ends, [m.exact for m in self.moves], job.blend * _MM, _APO_QUANTUM)
        self.checked = job.arm is not None and job.arm.vendor == "kuka"
        """Checked on this KUKA arm: Status and Turn from the checked joints, $TOOL in its flange frame."""
        self.status: dict[str, str] = {}
        if self.checked:
            from cadpath.robot.configuration import kuka_status_turn

            for m, q in zip(self.moves, job.move_joints(self.moves), strict=True):
                if q is not None:
                    st, tu = kuka_status_turn(job.arm, q)
                    self.status[m.tag] = self.status[m.tag + "V"] = f",S {st},T {tu}"
        self.current: float | None = None  # the approximation distance set last
        self.vel = round(job.speed, 6)  # the path speed set last

    def opening(self) -> list[str]:
        return [f"DEF {self.prog}()"]

    def about(self) -> list[str]:
        return [
            f"{len(self.moves)} moves; mm, A B C = Z-Y-X Euler degrees; $BASE relative to the robot's base frame",
            f"PTP with Status and Turn of the joint solution checked on the {self.job.arm.label}"
            if self.checked
            else "PTP without Status and Turn: no arm's joint solution was checked for this program",
            self.job.arm_line(),
        ]

    def declarations(self) -> list[str]:
        job = self.job
        cx, cy, cz = job.cog * _MM
        ptp_pct = max(1, min(100, round(100 * job.joint_speed / np.pi)))
        return [
            "  BAS(#INITMOV, 0)",
            f"  $BASE = {_frame(job.frame)}",
            f"  $TOOL = {_frame(job.tcp if not self.checked else np.linalg.inv(job.arm.flange_in_model) @ job.tcp)}",
            f"  $LOAD.M = {job.payload:.3f}",
            f"  $LOAD.CM = {{X {cx:.3f},Y {cy:.3f},Z {cz:.3f},A 0,B 0,C 0}}",
            f"  $VEL.CP = {job.speed:.6f}",
            f"  $ACC.CP = {job.acceleration:.6f}",
            "  $ORI_TYPE = #VAR",
            "  $CIRC_TYPE = #BASE",
            f"  BAS(#VEL_PTP, {ptp_pct})",
        ]

    def home(self) -> str:
        return f"  PTP {self.pp}HOME"

    def move(self, index: int, move: Move) -> list[str]:
        m, pp, lines = move, self.pp, []
        want = round(self.job.speed if m.speed is None else m.speed, 6)
        if m.kind != "joint" and want != self.vel:  # a timed move's own speed
            lines.append(f"  $VEL.CP = {want:.6f}")
            self.vel = want
        r = self.radii[index]
        if r > 0 and r != self.current:
            lines.append(f"  $APO.CDIS = {r:.3f}")
            self.current = r
        cdis = " C_DIS" if r > 0 else ""
        if m.kind == "joint":
            lines.append(f"  PTP {pp}{m.tag} ; {m.label}")
        elif m.kind == "circular":
            lines.append(f"  CIRC {pp}{m.tag}V, {pp}{m.tag}{cdis} ; {m.label}")
        else:
            lines.append(f"  LIN {pp}{m.tag}{cdis} ; {m.label}")
        return lines

    def closing(self) -> list[str]:
        return ["END"]


def axes(q: np.ndarray) -> str:
    """Joints (6,) [rad] as KRL axis fields, ``A1 ...,A6 ...`` [deg]."""
    return ",".join(f"A{k + 1} {v:.6f}" for k, v in enumerate(np.degrees(q)))


def _dat(job: ExportJob, moves: list[Move], prog: str, pp: str, status: dict[str, str] | None = None) -> str:
    """The ``.dat``: one ``DECL E6POS`` per move end and via point (mm, degrees), external axes 0."""
    lines = [f"DEFDAT {prog}"]
    if job.home is not None:
        lines.append(f"  DECL E6AXIS {pp}HOME={{{axes(job.home)},E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}}")
    tags, poses = named_points(moves, "V")
    for tag, text in zip(tags, _frames(poses), strict=True):
        lines.append(f"  DECL E6POS {pp}{tag}={text[:-1]}{(status or {}).get(tag, '')}{_E6}")
    lines.append("ENDDAT")
    return "\n".join(lines) + "\n"


def krl(job: ExportJob) -> str:
    """Both files in one text, ``.src`` first, split at :data:`SEPARATOR` (see :func:`split_krl`)."""
    src = _Src(job)
    return src.text() + SEPARATOR + _dat(job, src.moves, src.prog, src.pp, src.status)


def split_krl(text: str) -> tuple[str, str]:
    """The ``.src`` and ``.dat`` parts of :func:`krl` output."""
    src, dat = text.split(SEPARATOR)
    return src, dat


FORMAT = Format(
    "krl", "KUKA KRL program (.src and .dat)", krl, (".src", ".dat"), LANGUAGE, split=split_krl, vendor="kuka"
)
