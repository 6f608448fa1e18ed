"""Small independent parsers of URScript, ABB RAPID, KUKA KRL and Fanuc TP (.ls) programs,
written from the languages' manuals (no code shared with the exporters). Each returns the program's moves with
every pose composed as the controller composes it, in the controller's base frame [m]."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

NUM = r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def rodrigues(rv):
    """Rotation matrix of a rotation vector (axis * angle), by the Rodrigues formula."""
    rv = np.asarray(rv, dtype=float)
    angle = np.linalg.norm(rv)
    if angle < 1e-15:
        return np.eye(3)
    k = rv / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def quat_matrix(w, x, y, z):
    """Rotation matrix of a unit quaternion w, x, y, z."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def kuka_matrix(a, b, c):
    """KUKA A, B, C [deg]: R = Rz(A) Ry(B) Rx(C)."""
    a, b, c = np.radians([a, b, c])
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return rz @ ry @ rx


def homogeneous(rot, pos):
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, pos
    return t


def floats(text):
    return [float(v) for v in re.findall(NUM, text)]


@dataclass
class ParsedMove:
    kind: str  # joint, linear, circular, home
    pose: np.ndarray | None  # end pose in the controller base [m]
    via: np.ndarray | None = None
    q: list[float] | None = None
    radius: float = 0.0  # [m]
    zone: list[float] = field(default_factory=list)  # RAPID: all zone sizes [m]
    local: np.ndarray | None = None  # end position as printed in the work frame [m]
    speed: float = 0.0  # TCP speed of the move [m/s] (linear and circular moves)
    config: tuple = ()  # RAPID confdata, KRL (S, T), Fanuc (letters, t4, t5, t6) of the end point


@dataclass
class Program:
    name: str
    moves: list[ParsedMove]
    tcp: np.ndarray
    frame: np.ndarray
    identifiers: list[str]
    speed: float = 0.0  # [m/s]
    monitoring: str = ""  # RAPID: "On" or "Off" (ConfJ and ConfL)
    remarks: str = ""  # Fanuc: the header's remarks joined (each line is at most 32 characters)


# -- URScript -----------------------------------------------------------------------------------------

_UR_POSE = rf"p\[({NUM}(?:, {NUM}){{5}})\]"


def _ur_pose(text):
    v = floats(text)
    return homogeneous(rodrigues(v[3:]), v[:3])


def parse_urscript(text):
    lines = text.rstrip("\n").split("\n")
    assert lines[-1] == "end", "a URScript program's last line is 'end'"
    head = re.fullmatch(r"def (\w+)\(\):", lines[0])
    assert head, lines[0]
    variables, moves, idents = {}, [], [head.group(1)]
    tcp = np.eye(4)
    speed = 0.0
    for raw in lines[1:-1]:
        ln = raw.split("#")[0].strip()
        if not ln:
            continue
        if m := re.fullmatch(rf"(\w+) = {_UR_POSE}", ln):
            variables[m.group(1)] = _ur_pose(m.group(2))
            idents.append(m.group(1))
        elif m := re.fullmatch(rf"set_tcp\({_UR_POSE}\)", ln):
            tcp = _ur_pose(m.group(1))
        elif re.fullmatch(rf"set_payload\({NUM}, \[{NUM}, {NUM}, {NUM}\]\)", ln):
            pass
        elif m := re.fullmatch(rf"movej\(\[([^\]]+)\], a={NUM}, v={NUM}(?:, r=0)?\)", ln):
            moves.append(ParsedMove("joint", None, q=floats(m.group(1))))
        elif m := re.fullmatch(rf"movej\(pose_trans\((\w+), {_UR_POSE}\), a={NUM}, v={NUM}, r=0\)", ln):
            local = _ur_pose(m.group(2))
            moves.append(ParsedMove("joint", variables[m.group(1)] @ local, local=local[:3, 3]))
        elif m := re.fullmatch(rf"movel\(pose_trans\((\w+), {_UR_POSE}\), a={NUM}, v=({NUM}), r=({NUM})\)", ln):
            local = _ur_pose(m.group(2))
            speed = float(m.group(3))
            moves.append(
                ParsedMove(
                    "linear", variables[m.group(1)] @ local, radius=float(m.group(4)), local=local[:3, 3], speed=speed
                )
            )
        elif m := re.fullmatch(
            rf"movec\(pose_trans\((\w+), {_UR_POSE}\), pose_trans\((\w+), {_UR_POSE}\), a={NUM}, v=({NUM}), r=({NUM}), mode=0\)",
            ln,
        ):
            via, local = _ur_pose(m.group(2)), _ur_pose(m.group(4))
            moves.append(
                ParsedMove(
                    "circular",
                    variables[m.group(3)] @ local,
                    via=variables[m.group(1)] @ via,
                    radius=float(m.group(6)),
                    local=local[:3, 3],
                    speed=float(m.group(5)),
                )
            )
        else:
            raise AssertionError(f"not a URScript line this parser knows: {ln!r}")
    frame = next(iter(variables.values()))
    return Program(head.group(1), moves, tcp, frame, idents, speed)


# -- ABB RAPID ----------------------------------------------------------------------------------------


def _rapid_pose(pos, quat):
    return homogeneous(quat_matrix(*floats(quat)), np.array(floats(pos)) / 1000.0)


def parse_rapid(text):
    lines = [ln.split("!")[0].strip() for ln in text.rstrip("\n").split("\n")]
    lines = [ln for ln in lines if ln]
    head = re.fullmatch(r"MODULE (\w+)", lines[0])
    assert head and lines[-1] == "ENDMODULE"
    idents = [head.group(1)]
    targets, zones, speeds, wobjs = {}, {}, {}, {}
    tool = np.eye(4)
    moves, conf = [], {}
    confs: dict[str, tuple] = {}
    for ln in lines[1:-1]:
        if m := re.fullmatch(r"PERS tooldata (\w+) := \[TRUE,\[\[([^\]]+)\],\[([^\]]+)\]\],\[(.+)\]\];", ln):
            tool = _rapid_pose(m.group(2), m.group(3))
            idents.append(m.group(1))
        elif m := re.fullmatch(
            r'TASK PERS wobjdata (\w+) := \[FALSE,TRUE,"",\[\[([^\]]+)\],\[([^\]]+)\]\],\[\[0,0,0\],\[1,0,0,0\]\]\];',
            ln,
        ):
            wobjs[m.group(1)] = _rapid_pose(m.group(2), m.group(3))
            idents.append(m.group(1))
        elif m := re.fullmatch(rf"CONST speeddata (\w+) := \[({NUM}),{NUM},{NUM},{NUM}\];", ln):
            speeds[m.group(1)] = float(m.group(2)) / 1000.0
            idents.append(m.group(1))
        elif m := re.fullmatch(r"CONST zonedata (\w+) := \[FALSE,([^\]]+)\];", ln):
            z = floats(m.group(2))
            assert len(z) == 6
            zones[m.group(1)] = [z[0] / 1000, z[1] / 1000, z[2] / 1000, z[4] / 1000]  # the lengths (mm)
            idents.append(m.group(1))
        elif m := re.fullmatch(
            r"CONST robtarget (\w+) := \[\[([^\]]+)\],\[([^\]]+)\],\[([^\]]+)\],\[9E9,9E9,9E9,9E9,9E9,9E9\]\];", ln
        ):
            targets[m.group(1)] = (_rapid_pose(m.group(2), m.group(3)), floats(m.group(2)))
            confs[m.group(1)] = tuple(int(v) for v in floats(m.group(4)))
            idents.append(m.group(1))
        elif m := re.fullmatch(r"CONST jointtarget (\w+) := \[\[([^\]]+)\],\[9E9,9E9,9E9,9E9,9E9,9E9\]\];", ln):
            targets[m.group(1)] = (None, floats(m.group(2)))
            idents.append(m.group(1))
        elif m := re.fullmatch(r"PROC (\w+)\(\)", ln):
            idents.append(m.group(1))
        elif ln in ("ENDPROC",):
            pass
        elif m := re.fullmatch(r"(ConfJ|ConfL) \\(On|Off);", ln):
            conf[m.group(1)] = m.group(2)
        elif m := re.fullmatch(r"(MoveJ|MoveL|MoveAbsJ) (\w+), (\w+), (\w+), (\w+) \\WObj:=(\w+);", ln):
            kind = {"MoveJ": "joint", "MoveL": "linear", "MoveAbsJ": "absj"}[m.group(1)]
            assert set(conf) == {"ConfJ", "ConfL"} and len(set(conf.values())) == 1, (
                "ConfJ and ConfL set alike before any move"
            )
            pose, local = targets[m.group(2)]
            zone = [0.0] * 4 if m.group(4) == "fine" else zones[m.group(4)]
            composed = None if pose is None else wobjs[m.group(6)] @ pose
            moves.append(
                ParsedMove(
                    kind,
                    composed,
                    radius=zone[0],
                    zone=zone,
                    local=np.array(local) / 1000 if pose is not None else None,
                    speed=speeds[m.group(3)],
                    q=list(np.radians(local)) if pose is None else None,
                    config=confs.get(m.group(2), ()),
                )
            )
        elif m := re.fullmatch(r"MoveC (\w+), (\w+), (\w+), (\w+), (\w+) \\WObj:=(\w+);", ln):
            via, _ = targets[m.group(1)]
            pose, local = targets[m.group(2)]
            zone = [0.0] * 4 if m.group(4) == "fine" else zones[m.group(4)]
            w = wobjs[m.group(6)]
            moves.append(
                ParsedMove(
                    "circular",
                    w @ pose,
                    via=w @ via,
                    radius=zone[0],
                    zone=zone,
                    local=np.array(local) / 1000,
                    speed=speeds[m.group(3)],
                    config=confs.get(m.group(2), ()),
                )
            )
        else:
            raise AssertionError(f"not a RAPID line this parser knows: {ln!r}")
    first = next(iter(speeds.values()))
    return Program(head.group(1), moves, tool, next(iter(wobjs.values())), idents, first, conf.get("ConfL", ""))


# -- KUKA KRL -----------------------------------------------------------------------------------------

_KRL_FRAME = rf"\{{X ({NUM}),Y ({NUM}),Z ({NUM}),A ({NUM}),B ({NUM}),C ({NUM})(?:,S (\d+),T (\d+))?(?:,E1 {NUM},E2 {NUM},E3 {NUM},E4 {NUM},E5 {NUM},E6 {NUM})?\}}"


def _krl_pose(m, first=1):
    x, y, z, a, b, c = (float(m.group(first + k)) for k in range(6))
    return homogeneous(kuka_matrix(a, b, c), np.array([x, y, z]) / 1000.0), np.array([x, y, z]) / 1000.0


def parse_krl(src, dat):
    dlines = [ln.split(";")[0].strip() for ln in dat.rstrip("\n").split("\n")]
    dlines = [ln for ln in dlines if ln]
    head = re.fullmatch(r"DEFDAT (\w+)", dlines[0])
    assert head and dlines[-1] == "ENDDAT"
    points, status = {}, {}
    for ln in dlines[1:-1]:
        if m := re.fullmatch(rf"DECL E6POS (\w+)={_KRL_FRAME}", ln):
            points[m.group(1)] = _krl_pose(m, 2)
            if m.group(8) is not None:
                status[m.group(1)] = (int(m.group(8)), int(m.group(9)))
        elif m := re.fullmatch(r"DECL E6AXIS (\w+)=\{([^}]+)\}", ln):
            points[m.group(1)] = (None, floats(m.group(2)))
        else:
            raise AssertionError(f"not a KRL .dat line this parser knows: {ln!r}")
    lines = [ln.split(";")[0].strip() for ln in src.rstrip("\n").split("\n")]
    lines = [ln for ln in lines if ln]
    shead = re.fullmatch(r"DEF (\w+)\(\)", lines[0])
    assert shead and lines[-1] == "END" and shead.group(1) == head.group(1), "DEF and DEFDAT names agree"
    base, tool, cdis, speed, program_speed = np.eye(4), np.eye(4), 0.0, 0.0, 0.0
    moves = []
    for ln in lines[1:-1]:
        if m := re.fullmatch(rf"\$BASE = {_KRL_FRAME}", ln):
            base = _krl_pose(m)[0]
        elif m := re.fullmatch(rf"\$TOOL = {_KRL_FRAME}", ln):
            tool = _krl_pose(m)[0]
        elif m := re.fullmatch(rf"\$APO\.CDIS = ({NUM})", ln):
            cdis = float(m.group(1)) / 1000.0
        elif m := re.fullmatch(rf"\$VEL\.CP = ({NUM})", ln):
            speed = float(m.group(1))
            program_speed = program_speed or speed  # the program's speed: the first one set
        elif re.fullmatch(
            rf"(\$ACC\.CP = {NUM}|\$LOAD\.M = {NUM}|\$LOAD\.CM = \{{.*\}}|\$ORI_TYPE = #VAR|\$CIRC_TYPE = #BASE|BAS\(#\w+, \d+\))",
            ln,
        ):
            pass
        elif m := re.fullmatch(r"PTP (\w+)", ln):
            pose, local = points[m.group(1)]
            moves.append(
                ParsedMove(
                    "home" if pose is None else "joint",
                    None if pose is None else base @ pose,
                    local=local,
                    config=status.get(m.group(1), ()),
                )
            )
        elif m := re.fullmatch(r"LIN (\w+)( C_DIS)?", ln):
            pose, local = points[m.group(1)]
            moves.append(
                ParsedMove(
                    "linear",
                    base @ pose,
                    radius=cdis if m.group(2) else 0.0,
                    local=local,
                    speed=speed,
                    config=status.get(m.group(1), ()),
                )
            )
        elif m := re.fullmatch(r"CIRC (\w+), (\w+)( C_DIS)?", ln):
            via, _ = points[m.group(1)]
            pose, local = points[m.group(2)]
            moves.append(
                ParsedMove(
                    "circular",
                    base @ pose,
                    via=base @ via,
                    radius=cdis if m.group(3) else 0.0,
                    local=local,
                    speed=speed,
                )
            )
        else:
            raise AssertionError(f"not a KRL .src line this parser knows: {ln!r}")
    return Program(shead.group(1), moves, tool, base, [shead.group(1), *points], program_speed)


# -- Fanuc TP (.ls) ----------------------------------------------------------------------------------


def wpr_matrix(w, p, r):
    """Fanuc W, P, R [deg]: rotations about the fixed x, y, z axes, R = Rz(r) Ry(p) Rx(w)."""
    return kuka_matrix(r, p, w)


def _fanuc_frame(text):
    """'X Y Z x, y, z W P R w, p, r' (mm, deg) from a remark: the pose [m]."""
    v = floats(text)
    assert len(v) == 6, text
    return homogeneous(wpr_matrix(*v[3:]), np.array(v[:3]) / 1000.0)


def _cnt(term: str) -> float:
    """A TP termination as the fraction the readers carry in ``blend`` (FINE: 0, CNTn: n / 100)."""
    return 0.0 if term == "FINE" else int(term[3:]) / 100.0


def parse_fanuc(text):
    """The moves of an ASCII TP program, composed as UFRAME @ P[] (UFRAME in the World frame),
    with UFRAME 1 and UTOOL 1 read from the header's remarks (they are set on the pendant)."""
    lines = text.rstrip("\n").split("\n")
    head = re.fullmatch(r"/PROG +(\w+)", lines[0])
    assert head and lines[-1] == "/END", (lines[0], lines[-1])
    name = head.group(1)
    assert name.isupper() and len(name) <= 8 and name[0].isalpha(), name
    mn_at, pos_at = lines.index("/MN"), lines.index("/POS")
    remarks, instructions = "", []
    count = 0
    for ln in lines[mn_at + 1 : pos_at]:
        if m := re.fullmatch(r" *(\d+):(.*)", ln):
            count += 1
            assert int(m.group(1)) == count, ln
            body = m.group(2).strip()
            if body.startswith("!"):
                remarks += body[1:].rstrip(" ;") + " "
            else:
                instructions.append(body)
        elif m := re.fullmatch(r" +: +(.+)", ln):  # the second line of a C move
            instructions[-1] += " " + m.group(1).strip()
        else:
            raise AssertionError(f"not a TP line this parser knows: {ln!r}")
    attr = "\n".join(lines[:mn_at])
    assert f"LINE_COUNT\t= {count};" in attr
    points, configs, joints = {}, {}, {}
    body = "\n".join(lines[pos_at + 1 : -1])
    for m in re.finditer(r"P\[(\d+)\]\{\s*GP1:\s*UF : 1, UT : 1,([^}]*)\};", body):
        k, rest = int(m.group(1)), m.group(2)
        if c := re.search(r"CONFIG : '([FN]) ([UD]) ([TB]), (-?\d+), (-?\d+), (-?\d+)'", rest):
            configs[k] = (f"{c.group(1)} {c.group(2)} {c.group(3)}", int(c.group(4)), int(c.group(5)), int(c.group(6)))
            v = dict(re.findall(rf"([XYZWPR]) = ({NUM})", rest))
            xyz = np.array([float(v[a]) for a in "XYZ"]) / 1000.0
            points[k] = (homogeneous(wpr_matrix(float(v["W"]), float(v["P"]), float(v["R"])), xyz), xyz)
        else:
            j = dict(re.findall(rf"J(\d) = ({NUM}) deg", rest))
            joints[k] = [np.radians(float(j[str(i)])) for i in range(1, 7)]
    uframe = _fanuc_frame(re.search(r"UFRAME 1 = \S+ in World: (X Y Z .+?) UTOOL", remarks).group(1))
    utool = _fanuc_frame(re.search(r"UTOOL 1 in the faceplate: (X Y Z .+?) tool mass", remarks).group(1))
    assert instructions[:2] == ["UFRAME_NUM=1 ;", "UTOOL_NUM=1 ;"], instructions[:2]
    moves, speed = [], 0.0
    for ins in instructions[2:]:
        if m := re.fullmatch(r"J P\[(\d+)\] (\d+)% (FINE|CNT\d+) ;", ins):
            k = int(m.group(1))
            if k in joints:
                moves.append(ParsedMove("home", None, q=joints[k]))
            else:
                moves.append(
                    ParsedMove(
                        "joint", uframe @ points[k][0], local=points[k][1], config=configs[k], radius=_cnt(m.group(3))
                    )
                )
        elif m := re.fullmatch(r"L P\[(\d+)\] (\d+)mm/sec (FINE|CNT\d+) ;", ins):
            k = int(m.group(1))
            speed = float(m.group(2)) / 1000.0
            moves.append(
                ParsedMove(
                    "linear", uframe @ points[k][0], local=points[k][1], speed=speed, config=configs[k],
                    radius=_cnt(m.group(3)),
                )
            )  # fmt: skip
        elif m := re.fullmatch(r"C P\[(\d+)\] P\[(\d+)\] (\d+)mm/sec (FINE|CNT\d+) ;", ins):
            via, k = int(m.group(1)), int(m.group(2))
            moves.append(
                ParsedMove(
                    "circular",
                    uframe @ points[k][0],
                    via=uframe @ points[via][0],
                    local=points[k][1],
                    speed=float(m.group(3)) / 1000.0,
                    config=configs[k],
                    radius=_cnt(m.group(4)),
                )
            )
        else:
            raise AssertionError(f"not a TP instruction this parser knows: {ins!r}")
    first = next((mv.speed for mv in moves if mv.speed), 0.0)
    return Program(name, moves, utool, uframe, [name], first, remarks=" ".join(remarks.split()))
