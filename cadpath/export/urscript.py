"""URScript programs: a joint move to the approach point, then ``movel`` / ``movec`` relative to a
feature (work frame) pose, all in the UR controller's Base frame."""

from __future__ import annotations

import numpy as np

from cadpath.export.format import Format
from cadpath.export.job import ExportJob
from cadpath.export.motion import blend_radii
from cadpath.export.names import Language, Namer
from cadpath.export.rotations import rotvecs

_DIGITS = 9  # positions [m] and rotation vectors [rad]
_R_QUANTUM = 1e-6  # blend radii [m], printed with 6 decimals


_WORDS = [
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
#: The language's rules for identifiers.
LANGUAGE = Language.of("urscript", 63, _WORDS, case_sensitive=True)


def _pose(values: np.ndarray) -> str:
    return "p[" + ", ".join(f"{v:.{_DIGITS}f}" for v in np.asarray(values).tolist()) + "]"  # Python floats: faster


def _joints(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.9f}" for v in np.asarray(q).tolist()) + "]"


def _printed(values: np.ndarray) -> np.ndarray:
    return np.round(values, _DIGITS)


def urscript(job: ExportJob) -> str:
    """A ``def name(): ... end`` program; ``end`` is the file's last line.

    Poses are in the controller's Base frame (the pendant's Base, URDF ``base``): the feature
    frame is ``p[x, y, z, rx, ry, rz]`` (metres, rotation vector), each target is
    ``pose_trans(frame, p[...])``. The first move is ``movej`` to the checked joint solution of the
    approach point; arcs are ``movec(via, to, ..., mode=0)`` (orientation interpolated from the
    start to the end pose). Blend radii are rounded down at the printed precision so that
    neighbouring blends never overlap; the approach point, the first and last target and the
    retract point are reached exactly (r = 0).
    """
    names = Namer(LANGUAGE)
    prog = names.name(job.name, "path")
    frame = names.name(job.frame_name, "wobj")
    moves = job.moves()
    end_poses = np.stack([m.pose for m in moves])
    rv = rotvecs(end_poses[:, :3, :3])
    ends = _printed(end_poses[:, :3, 3])
    radii = blend_radii(ends, [m.exact for m in moves], job.blend, _R_QUANTUM)
    a, v = job.acceleration, job.speed
    qa, qv = 2.0 * job.joint_speed, job.joint_speed
    fr_rv = rotvecs(job.frame[None, :3, :3])[0]
    tcp_rv = rotvecs(job.tcp[None, :3, :3])[0]
    arcs = sum(m.kind == "circular" for m in moves)
    lines = [f"def {prog}():"]
    lines.append(f"  # cadpath: path {job.name!a}, {len(job.poses)} targets in work frame {job.frame_name!a}")
    lines.append(f"  # {len(moves)} moves ({arcs} circular); metres, radians, rotation vectors")
    lines.append("  # poses are in the controller's Base frame (as the pendant shows it; the URDF link 'base')")
    lines += [f"  # {n}" for n in names.header()]
    lines += [f"  # {n}" for n in job.notes]
    lines += [f"  # {w}" for w in job.warning_lines()]
    lines.append(f"  set_tcp({_pose(np.concatenate([job.tcp[:3, 3], tcp_rv]))})")
    cog = ", ".join(f"{c:.6f}" for c in job.cog)
    lines.append(f"  set_payload({job.payload:.3f}, [{cog}])  # tool mass [kg] and centre of gravity [m]")
    lines.append(f"  {frame} = {_pose(np.concatenate([job.frame[:3, 3], fr_rv]))}")
    if job.home is not None:
        lines.append(f"  movej({_joints(job.home)}, a={qa:.6f}, v={qv:.6f})  # home")
    targets = [_pose(row) for row in np.column_stack([end_poses[:, :3, 3], rv]).tolist()]
    circular = [i for i, m in enumerate(moves) if m.kind == "circular"]
    vias: dict[int, str] = {}
    if circular:
        via_poses = np.array([moves[i].via for i in circular])
        rows = np.column_stack([via_poses[:, :3, 3], rotvecs(via_poses[:, :3, :3])]).tolist()
        vias = {i: _pose(row) for i, row in zip(circular, rows, strict=True)}
    for i, m in enumerate(moves):
        target = f"pose_trans({frame}, {targets[i]})"
        if m.kind == "joint":
            goal = _joints(job.q_approach) if job.q_approach is not None else target
            lines.append(f"  movej({goal}, a={qa:.6f}, v={qv:.6f}, r=0)  # {m.label}")
        elif m.kind == "circular":
            assert m.via is not None
            via = f"pose_trans({frame}, {vias[i]})"
            mv = v if m.speed is None else m.speed
            lines.append(f"  movec({via}, {target}, a={a:.6f}, v={mv:.6f}, r={radii[i]:.6f}, mode=0)  # {m.label}")
        else:
            mv = v if m.speed is None else m.speed
            lines.append(f"  movel({target}, a={a:.6f}, v={mv:.6f}, r={radii[i]:.6f})  # {m.label}")
    if job.home is not None:
        lines.append(f"  movej({_joints(job.home)}, a={qa:.6f}, v={qv:.6f})  # home")
    lines.append("end")
    return "\n".join(lines) + "\n"


FORMAT = Format("urscript", "Universal Robots URScript program", urscript, (".script",), LANGUAGE)
