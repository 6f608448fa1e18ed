"""ABB RAPID modules: wobjdata from the work frame, tooldata from the TCP, robtargets, MoveJ, MoveL, MoveC."""

from __future__ import annotations

import numpy as np

from cadpath.export.format import Format
from cadpath.export.job import ExportJob
from cadpath.export.motion import Move, blend_radii, named_points
from cadpath.export.names import Language, Namer, point_prefix
from cadpath.export.rotations import quaternions
from cadpath.timing.cycle import JointMoves

EXTAX = "[9E9,9E9,9E9,9E9,9E9,9E9]"
_MM = 1000.0
_DIGITS = 6  # positions [mm]
_ZONE_QUANTUM = 1e-3  # zone sizes [mm], printed with 3 decimals


_WORDS = [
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
#: The language's rules for identifiers.
LANGUAGE = Language.of("rapid", 32, _WORDS, case_sensitive=False)


def _vec(values: np.ndarray, digits: int = _DIGITS) -> str:
    return "[" + ",".join(f"{v:.{digits}f}" for v in np.asarray(values).tolist()) + "]"  # Python floats: faster


def rapid(job: ExportJob) -> str:
    """A ``MODULE`` with ``PERS tooldata``, ``TASK PERS wobjdata``, ``CONST robtarget`` per move end and
    one ``PROC`` of ``MoveJ`` (approach point), ``MoveL`` and ``MoveC`` moves.

    Positions in mm, quaternions w-first. The work object's user frame is given relative to the
    robot's base frame. Configuration monitoring is off (``ConfJ \\Off``, ``ConfL \\Off``): the
    reachability check is done on a UR model, whose joint configuration means nothing to an ABB
    arm, so the robtargets' confdata is [0,0,0,0] and the controller picks the configuration
    closest to where the robot is. Zones: every size (pzone_tcp, pzone_ori, pzone_eax, zone_leax)
    is rounded down at the printed precision and at most half the distance to each neighbouring
    move's end, so neighbouring zones never overlap; the first and last moves are ``fine``.
    """
    names = Namer(LANGUAGE)
    module = names.name(job.name, "path")
    routine = names.name(job.name, "path", suffix="_run")
    wobj = names.name(job.frame_name, "wobj")
    tool = names.name("tool_cadpath", "tool")
    speed = names.name("v_cadpath", "v")
    jspeed = names.name("v_cadpath_j", "v")
    home = names.name("home_cadpath", "home") if job.home is not None else ""
    pp = point_prefix(names)
    moves = job.moves()
    ends = np.round(np.stack([m.pose[:3, 3] for m in moves]) * _MM, _DIGITS)
    radii = blend_radii(ends, [m.exact for m in moves], job.blend * _MM, _ZONE_QUANTUM)
    tq = quaternions(job.tcp[None, :3, :3])[0]
    fq = quaternions(job.frame[None, :3, :3])[0]
    lines = [f"MODULE {module}"]
    lines.append(f"  ! cadpath: path {job.name!a}, {len(job.poses)} targets in work frame {job.frame_name!a}")
    lines.append(f"  ! {len(moves)} moves; mm, quaternions q1..q4 = w, x, y, z")
    lines.append("  ! work object user frame relative to the robot's base frame; check it against the real cell")
    lines.append("  ! configuration monitoring off: the reachability check ran on a UR model, not on this arm")
    lines.append(f"  ! routine {routine}, work object {wobj}, tool {tool}; tool mass {job.payload:.3f} kg")
    lines += [f"  ! {n}" for n in names.header()]
    lines += [f"  ! {n}" for n in job.notes]
    lines += [f"  ! {w}" for w in job.warning_lines()]
    cog = _vec(job.cog * _MM)
    lines.append(
        f"  PERS tooldata {tool} := [TRUE,[{_vec(job.tcp[:3, 3] * _MM)},{_vec(tq, 9)}],[{job.payload:.3f},{cog},[1,0,0,0],0,0,0]];"
    )
    lines.append(
        f'  TASK PERS wobjdata {wobj} := [FALSE,TRUE,"",[{_vec(job.frame[:3, 3] * _MM)},{_vec(fq, 9)}],[[0,0,0],[1,0,0,0]]];'
    )
    lines.append(f"  CONST speeddata {speed} := [{job.speed * _MM:.3f},500,5000,1000];")
    v_tcp, v_ori = JointMoves("rapid", job.joint_speed, job.max_speed).rapid_speeddata
    lines.append(f"  CONST speeddata {jspeed} := [{v_tcp:.3f},{v_ori:.3f},5000,1000];")
    speeds: dict[float, str] = {}  # the slower moves' own speeddata (timed speeds), by mm/s printed
    for m in moves:
        mm_s = round(float(m.speed) * _MM, 3) if m.speed is not None else None
        if mm_s is not None and mm_s != round(job.speed * _MM, 3) and mm_s not in speeds:
            speeds[mm_s] = names.name(f"v_cadpath{len(speeds)}", "v")
            lines.append(f"  CONST speeddata {speeds[mm_s]} := [{mm_s:.3f},500,5000,1000];")

    def speed_of(m: Move) -> str:
        return speed if m.speed is None else speeds.get(round(float(m.speed) * _MM, 3), speed)

    zones: dict[float, str] = {}
    for r in radii:
        if r > 0 and float(r) not in zones:
            zones[float(r)] = names.name(f"z_cadpath{len(zones)}", "z")
    for r, zname in zones.items():
        ori = 0.15 * r
        lines.append(f"  CONST zonedata {zname} := [FALSE,{r:.3f},{r:.3f},{r:.3f},{ori:.3f},{r:.3f},{ori:.3f}];")
    if job.home is not None:
        lines.append(f"  CONST jointtarget {home} := [{_vec(np.degrees(job.home))},{EXTAX}];")

    tags, stack = named_points(moves, "v")
    # converted in one batch, formatted from Python floats (the same bytes as one at a time)
    xyz, quat = (stack[:, :3, 3] * _MM).tolist(), quaternions(stack[:, :3, :3]).tolist()
    for tag, p, q in zip(tags, xyz, quat, strict=True):
        lines.append(f"  CONST robtarget {pp}{tag} := [{_vec(p)},{_vec(q, 9)},[0,0,0,0],{EXTAX}];")
    lines.append(f"  PROC {routine}()")
    lines.append("    ConfJ \\Off;")
    lines.append("    ConfL \\Off;")
    tail = f"{tool} \\WObj:={wobj};"
    if job.home is not None:
        lines.append(f"    MoveAbsJ {home}, {jspeed}, fine, {tail}")
    for i, m in enumerate(moves):
        zone = zones.get(float(radii[i]), "fine")
        if m.kind == "joint":
            lines.append(f"    MoveJ {pp}{m.tag}, {jspeed}, fine, {tail} ! {m.label}")
        elif m.kind == "circular":
            lines.append(f"    MoveC {pp}{m.tag}v, {pp}{m.tag}, {speed_of(m)}, {zone}, {tail} ! {m.label}")
        else:
            lines.append(f"    MoveL {pp}{m.tag}, {speed_of(m)}, {zone}, {tail} ! {m.label}")
    if job.home is not None:
        lines.append(f"    MoveAbsJ {home}, {jspeed}, fine, {tail}")
    lines.append("  ENDPROC")
    lines.append("ENDMODULE")
    return "\n".join(lines) + "\n"


FORMAT = Format("rapid", "ABB RAPID module", rapid, (".mod",), LANGUAGE)
