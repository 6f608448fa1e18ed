"""KUKA KRL programs: a ``.src`` with the BASE and TOOL frames, PTP, LIN and CIRC moves, a ``.dat`` of E6POS."""

from __future__ import annotations

import numpy as np

from cadpath.export.format import Format
from cadpath.export.job import ExportJob
from cadpath.export.motion import Move, blend_radii, named_points
from cadpath.export.names import Language, Namer, point_prefix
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


def _names(job: ExportJob) -> tuple[Namer, str, str]:
    names = Namer(LANGUAGE)
    prog = names.name(job.name, "path")
    return names, prog, point_prefix(names, ("XP", "XPT", "XCP"))


def _src(job: ExportJob, moves: list[Move], prog: str, pp: str, names: Namer) -> str:
    """The ``.src``: ``$BASE`` (the work frame relative to the robot's base frame), ``$TOOL``, a
    ``PTP`` to the approach point, ``LIN`` and ``CIRC`` moves with ``C_DIS``.

    The PTP target has no Status and Turn: the reachability check ran on a UR model, whose joint
    configuration means nothing to a KUKA arm, so the controller keeps the configuration it has.
    ``$APO.CDIS`` (mm) is set before each move whose approximation distance changes; it is rounded
    down at the printed precision and at most half the distance to each neighbouring move's end,
    and the approach point, the first and last target and the retract point are reached exactly.
    """
    ends = np.round(np.stack([m.pose[:3, 3] for m in moves]) * _MM, _DIGITS)
    radii = blend_radii(ends, [m.exact for m in moves], job.blend * _MM, _APO_QUANTUM)
    lines = [f"DEF {prog}()"]
    lines.append(f"  ; cadpath: path {job.name!a}, {len(job.poses)} targets in work frame {job.frame_name!a}")
    lines.append(f"  ; {len(moves)} moves; mm, A B C = Z-Y-X Euler degrees; $BASE relative to the robot's base frame")
    lines.append("  ; PTP without Status and Turn: the reachability check ran on a UR model, not on this arm")
    lines += [f"  ; {n}" for n in names.header()]
    lines += [f"  ; {n}" for n in job.notes]
    lines += [f"  ; {w}" for w in job.warning_lines()]
    lines.append("  BAS(#INITMOV, 0)")
    lines.append(f"  $BASE = {_frame(job.frame)}")
    lines.append(f"  $TOOL = {_frame(job.tcp)}")
    cx, cy, cz = job.cog * _MM
    lines.append(f"  $LOAD.M = {job.payload:.3f}")
    lines.append(f"  $LOAD.CM = {{X {cx:.3f},Y {cy:.3f},Z {cz:.3f},A 0,B 0,C 0}}")
    lines.append(f"  $VEL.CP = {job.speed:.6f}")
    lines.append(f"  $ACC.CP = {job.acceleration:.6f}")
    lines.append("  $ORI_TYPE = #VAR")
    lines.append("  $CIRC_TYPE = #BASE")
    ptp_pct = max(1, min(100, round(100 * job.joint_speed / np.pi)))
    lines.append(f"  BAS(#VEL_PTP, {ptp_pct})")
    if job.home is not None:
        lines.append(f"  PTP {pp}HOME")
    current = None
    vel = round(job.speed, 6)
    for i, m in enumerate(moves):
        want = round(job.speed if m.speed is None else m.speed, 6)
        if m.kind != "joint" and want != vel:  # a timed move's own speed
            lines.append(f"  $VEL.CP = {want:.6f}")
            vel = want
        r = radii[i]
        if r > 0 and r != current:
            lines.append(f"  $APO.CDIS = {r:.3f}")
            current = r
        cdis = " C_DIS" if r > 0 else ""
        if m.kind == "joint":
            lines.append(f"  PTP {pp}{m.tag} ; {m.label}")
        elif m.kind == "circular":
            lines.append(f"  CIRC {pp}{m.tag}V, {pp}{m.tag}{cdis} ; {m.label}")
        else:
            lines.append(f"  LIN {pp}{m.tag}{cdis} ; {m.label}")
    if job.home is not None:
        lines.append(f"  PTP {pp}HOME")
    lines.append("END")
    return "\n".join(lines) + "\n"


def _dat(job: ExportJob, moves: list[Move], prog: str, pp: str) -> str:
    """The ``.dat``: one ``DECL E6POS`` per move end and via point (mm, degrees), external axes 0."""
    lines = [f"DEFDAT {prog}"]
    if job.home is not None:
        axes = ",".join(f"A{k + 1} {v:.6f}" for k, v in enumerate(np.degrees(job.home)))
        lines.append(f"  DECL E6AXIS {pp}HOME={{{axes},E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}}")
    tags, poses = named_points(moves, "V")
    for tag, text in zip(tags, _frames(poses), strict=True):
        lines.append(f"  DECL E6POS {pp}{tag}={text[:-1]}{_E6}")
    lines.append("ENDDAT")
    return "\n".join(lines) + "\n"


def krl(job: ExportJob) -> str:
    """Both files in one text, ``.src`` first, split at :data:`SEPARATOR` (see :func:`split_krl`)."""
    names, prog, pp = _names(job)
    moves = job.moves()
    return _src(job, moves, prog, pp, names) + SEPARATOR + _dat(job, moves, prog, pp)


def split_krl(text: str) -> tuple[str, str]:
    """The ``.src`` and ``.dat`` parts of :func:`krl` output."""
    src, dat = text.split(SEPARATOR)
    return src, dat


FORMAT = Format("krl", "KUKA KRL program (.src and .dat)", krl, (".src", ".dat"), LANGUAGE, split=split_krl)
