"""The whole program in one file per controller: home, each path as its own export writes it
(approach, path, retract, checked on the arm; every path in the first path's work frame), the
linking moves' waypoints as joint moves between them, home again.

Each language joins the paths' own programs (:func:`cadpath.export.export_path`) its own way:
URScript one ``def`` with the paths' bodies in order; RAPID one module with each path's data and
procedure (their names given the path's number) and a ``main`` that calls them between
``MoveAbsJ`` links; KRL one ``.src`` whose ``DEF`` calls each path's local ``DEF`` between ``PTP``
links in axes, and one ``.dat`` with every path's points; Fanuc TP one program with the paths'
lines and positions renumbered and the links as ``J`` moves to joint positions.
"""

from __future__ import annotations

import re

import numpy as np

from cadpath.job.plan import JobError, JobPlan


def _part_files(
    plan: JobPlan, fmt: str, speed: float, accel: float, blend: float, approach: float, arcs: str
) -> tuple[list[list[tuple[str, str]]], float]:
    """Each path's own export in ``fmt`` (its files), and the joint speed the exports write [rad/s]."""
    from cadpath.export import ExportOptions, export_path

    out = []
    joint_speed = 0.0
    for part in plan.parts:
        options = ExportOptions(
            fmt, path=part.item.path, frame=plan.frame or "world", speed=speed, acceleration=accel, blend=blend,
            approach=approach, arcs=arcs,
        )  # fmt: skip
        result = export_path(part.project, options)
        out.append(list(result.files))
        joint_speed = result.job.joint_speed
    return out, joint_speed


def _before(plan: JobPlan, k: int) -> tuple[str, np.ndarray]:
    """The joint waypoints written before part ``k``: its link's inner ones (a link ends where the
    path's own first joint move goes); none before the first part without a home."""
    index = plan.link_before(k)
    if index is None:
        return "", np.zeros((0, 6))
    return "to " + plan.parts[k].item.path, plan.links[index].inner


def _say(plan: JobPlan) -> list[str]:
    names = ", ".join(p.item.path + (" (reversed)" if p.item.reversed else "") for p in plan.parts)
    lines = [f"cadpath: program of {len(plan.parts)} paths: {names}; cycle time {plan.total:.3f} s"]
    for link in plan.links:
        lines.append(f"link: {link.strategy}, {len(link.inner)} waypoints, checked along its sweep")
    return lines


def _urscript(
    plan: JobPlan, parts: list[list[tuple[str, str]]], name: str, joint_speed: float
) -> list[tuple[str, str]]:
    from cadpath.export.urscript import _joints

    lines = [f"def {name}():"] + [f"  # {s}" for s in _say(plan)]
    qa, qv = 2.0 * joint_speed, joint_speed  # as the paths' own joint moves: a = 2 v
    if plan.home is not None:
        lines.append(f"  movej({_joints(plan.home)}, a={qa:.6f}, v={qv:.6f})  # home")
    for k, files in enumerate(parts):
        text = files[0][1].rstrip("\n").split("\n")
        where, inner = _before(plan, k)
        for q in inner:
            lines.append(f"  movej({_joints(q)}, a={qa:.6f}, v={qv:.6f})  # link {where}")
        lines += text[1:-1]  # the path's own body, between its def and end
    if plan.home is not None:
        for q in plan.links[-1].inner:
            lines.append(f"  movej({_joints(q)}, a={qa:.6f}, v={qv:.6f})  # link home")
        lines.append(f"  movej({_joints(plan.home)}, a={qa:.6f}, v={qv:.6f})  # home")
    lines.append("end")
    return [(f"{name}.script", "\n".join(lines) + "\n")]


_RAPID_DECL = re.compile(r"^\s*(?:LOCAL\s+)?(?:TASK\s+)?(?:CONST|PERS|VAR)\s+\w+\s+(\w+)", re.MULTILINE)
_RAPID_PROC = re.compile(r"^\s*PROC\s+(\w+)\s*\(", re.MULTILINE)


def _renamed(text: str, names: list[str], suffix: str) -> str:
    if not names:
        return text
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, sorted(names, key=len, reverse=True))) + r")\b")
    return pattern.sub(lambda m: m.group(1) + suffix, text)


def _rapid(plan: JobPlan, parts: list[list[tuple[str, str]]], name: str, joint_speed: float) -> list[tuple[str, str]]:
    from cadpath.export.rapid import EXTAX, _vec

    decls, procs, calls, first = [], [], [], {}
    for k, files in enumerate(parts, start=1):
        text = files[0][1]
        names = _RAPID_DECL.findall(text) + _RAPID_PROC.findall(text)
        body = _renamed(text, names, f"_{k}").rstrip("\n").split("\n")
        start = next(i for i, ln in enumerate(body) if _RAPID_PROC.match(ln))
        end = max(i for i, ln in enumerate(body) if ln.strip().upper() == "ENDPROC")
        decls += body[1:start]
        procs += body[start : end + 1]
        calls.append(_RAPID_PROC.match(body[start]).group(1))  # type: ignore[union-attr]
        if k == 1:
            tail = re.search(r"MoveAbsJ \w+, (\w+), fine, (.+?);", text)
            if tail is None:
                raise JobError("the first path's RAPID program has no MoveAbsJ to take the joint speed and tool from")
            first = {"speed": tail.group(1) + "_1", "tail": _renamed(tail.group(2), names, "_1")}
    lines = [f"MODULE {name}"] + [f"  ! {s}" for s in _say(plan)] + decls
    joint_names = []
    for k in range(len(parts)):
        where, inner = _before(plan, k)
        for i, q in enumerate(inner):
            jt = f"jt_link{k + 1}_{i + 1}"
            lines.append(f"  CONST jointtarget {jt} := [{_vec(np.degrees(q))},{EXTAX}];")
            joint_names.append((k, jt, where))
    home_links = []
    if plan.home is not None:
        lines.append(f"  CONST jointtarget jt_home := [{_vec(np.degrees(plan.home))},{EXTAX}];")
        for i, q in enumerate(plan.links[-1].inner):
            jt = f"jt_link_home_{i + 1}"
            lines.append(f"  CONST jointtarget {jt} := [{_vec(np.degrees(q))},{EXTAX}];")
            home_links.append(jt)
    move = f"{first['speed']}, fine, {first['tail']};"
    lines.append("  PROC main()")
    if plan.home is not None:
        lines.append(f"    MoveAbsJ jt_home, {move} ! home")
    for k, call in enumerate(calls):
        for leg, jt, where in joint_names:
            if leg == k:
                lines.append(f"    MoveAbsJ {jt}, {move} ! link {where}")
        lines.append(f"    {call};")
    if plan.home is not None:
        for jt in home_links:
            lines.append(f"    MoveAbsJ {jt}, {move} ! link home")
        lines.append(f"    MoveAbsJ jt_home, {move} ! home")
    lines += ["  ENDPROC", *procs, "ENDMODULE"]
    return [(f"{name}.mod", "\n".join(lines) + "\n")]


_KRL_DECL = re.compile(r"^\s*DECL\s+\w+\s+(\w+)\s*=", re.MULTILINE)
_KRL_DEF = re.compile(r"^\s*DEF\s+(\w+)\s*\(", re.MULTILINE)


def _axes(q: np.ndarray) -> str:
    from cadpath.export.krl import axes

    return "{" + axes(q) + "}"


def _krl(plan: JobPlan, parts: list[list[tuple[str, str]]], name: str, joint_speed: float) -> list[tuple[str, str]]:
    src_main = [f"DEF {name}()"] + [f"  ; {s}" for s in _say(plan)] + ["  BAS(#INITMOV, 0)"]
    locals_, dat = [], [f"DEFDAT {name}"]
    if plan.home is not None:
        src_main.append(f"  PTP {_axes(plan.home)} ; home")
    for k, files in enumerate(parts, start=1):
        src, dat_text = files[0][1], files[1][1]
        names = _KRL_DECL.findall(dat_text) + _KRL_DEF.findall(src)
        src_r = _renamed(src, names, f"_{k}").rstrip("\n").split("\n")
        dat_r = _renamed(dat_text, names, f"_{k}").rstrip("\n").split("\n")
        dat += [ln for ln in dat_r if not re.match(r"\s*(DEFDAT|ENDDAT)\b", ln)]
        call = _KRL_DEF.match(src_r[0]).group(1)  # type: ignore[union-attr]
        where, inner = _before(plan, k - 1)
        for q in inner:
            src_main.append(f"  PTP {_axes(q)} ; link {where}")
        src_main.append(f"  {call}()")
        locals_ += ["", *src_r]
    if plan.home is not None:
        for q in plan.links[-1].inner:
            src_main.append(f"  PTP {_axes(q)} ; link home")
        src_main.append(f"  PTP {_axes(plan.home)} ; home")
    src_main.append("END")
    return [(f"{name}.src", "\n".join(src_main + locals_) + "\n"), (f"{name}.dat", "\n".join([*dat, "ENDDAT"]) + "\n")]


def _shifted(text: str, shift: int) -> str:
    """``P[k]`` renumbered ``P[k + shift]``."""
    return re.sub(r"P\[(\d+)\]", lambda m: f"P[{int(m.group(1)) + shift}]", text)


def _fanuc(plan: JobPlan, parts: list[list[tuple[str, str]]], name: str, joint_speed: float) -> list[tuple[str, str]]:
    from cadpath.robot.models import controller_joints, spec

    arm = spec(plan.parts[0].project.doc.robot.model)
    mn: list[str] = []
    pos: list[str] = []
    count = 0
    head: list[str] = []

    def joint_point(q: np.ndarray) -> int:
        nonlocal count
        count += 1
        j = np.degrees(controller_joints(arm, np.asarray(q)))
        pos.extend([
            f"P[{count}]{{", "   GP1:", "\tUF : 1, UT : 1,",
            "\t" + ",\t".join(f"J{i + 1} = {v:.6f} deg" for i, v in enumerate(j[:3])) + ",",
            "\t" + ",\t".join(f"J{i + 4} = {v:.6f} deg" for i, v in enumerate(j[3:])), "};",
        ])  # fmt: skip
        return count

    from cadpath.timing import JointMoves

    pct = round(100 * JointMoves("fanuc", joint_speed).share)  # the paths' own J moves' percentage
    if plan.home is not None:
        mn.append(f"J P[{joint_point(plan.home)}] {pct}% FINE ;")
    for k, files in enumerate(parts):
        text = files[0][1]
        lines = text.rstrip("\n").split("\n")
        if k == 0:
            head = lines[: lines.index("/MN")]
        body = lines[lines.index("/MN") + 1 : lines.index("/POS")]
        entries = "\n".join(lines[lines.index("/POS") + 1 : lines.index("/END")])
        for q in _before(plan, k)[1]:
            mn.append(f"J P[{joint_point(q)}] {pct}% FINE ;")
        shift = count
        found = [int(v) for v in re.findall(r"^P\[(\d+)\]", entries, flags=re.MULTILINE)]
        entries = _shifted(entries, shift)
        pos.extend(entries.split("\n"))
        count += max(found, default=0)
        for ln in body:
            ln = _shifted(ln, shift)
            mn.append(ln.split(":", 1)[1] if re.match(r"\s*\d+:", ln) else ln)
    if plan.home is not None:
        for q in plan.links[-1].inner:
            mn.append(f"J P[{joint_point(q)}] {pct}% FINE ;")
        mn.append(f"J P[{joint_point(plan.home)}] {pct}% FINE ;")
    out_mn, n = [], 0
    for ln in mn:
        if ln.lstrip().startswith(":"):
            out_mn.append(ln)
            continue
        n += 1
        text = ln.strip()
        motion = text[:2] in ("J ", "L ", "C ")
        out_mn.append(f"{n:4d}:{'' if motion else '  '}{text}")
    prog = re.sub(r"[^A-Z0-9_]", "_", name.upper())[:36] or "JOB"
    head = [f"/PROG  {prog}" if h.startswith("/PROG") else h for h in head]
    head = [f"LINE_COUNT\t= {n};" if h.startswith("LINE_COUNT") else h for h in head]
    head = [f'COMMENT\t\t= "cadpath {prog}";' if h.startswith("COMMENT") else h for h in head]
    return [(f"{prog.lower()}.ls", "\n".join([*head, "/MN", *out_mn, "/POS", *pos, "/END"]) + "\n")]


#: How each language joins its paths' programs into one (a format without one is not offered here).
JOINS = {"urscript": _urscript, "rapid": _rapid, "krl": _krl, "fanuc": _fanuc}
PROGRAM_FORMATS = tuple(JOINS)


def write_program(
    plan: JobPlan,
    fmt: str,
    name: str = "job",
    *,
    speed: float = 0.05,
    accel: float = 0.5,
    blend: float = 0.002,
    approach: float = 0.02,
    arcs: str = "circular",
) -> list[tuple[str, str]]:
    """The program's files in ``fmt`` (one of :data:`PROGRAM_FORMATS`; two for KRL); ``arcs``:
    "circular" or "linear", as for a path's export.

    Raises:
        JobError: a link that is blocked (named), a format that is not a robot program.
    """
    if fmt not in PROGRAM_FORMATS:
        raise JobError(f"a whole program is written as {', '.join(PROGRAM_FORMATS)}, got {fmt!r}")
    if plan.blocked:
        raise JobError("a linking move is blocked: " + "; ".join(plan.blocked))
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,23}", name):
        raise JobError(f"the program's name must be a letter then letters, digits or _ (24 at most), got {name!r}")
    parts, joint_speed = _part_files(plan, fmt, speed, accel, blend, approach, arcs)
    return JOINS[fmt](plan, parts, name, joint_speed)


__all__ = ["JOINS", "PROGRAM_FORMATS", "write_program"]
