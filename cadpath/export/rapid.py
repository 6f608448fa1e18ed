"""ABB RAPID modules: wobjdata from the work frame, tooldata from the TCP, robtargets, MoveL."""

from __future__ import annotations

import numpy as np

from cadpath.export.job import ExportJob
from cadpath.export.rotations import quaternions

EXTAX = "[9E9,9E9,9E9,9E9,9E9,9E9]"


def _vec(values: np.ndarray, digits: int = 6) -> str:
    return "[" + ",".join(f"{v:.{digits}f}" for v in values) + "]"


def confdata(q: np.ndarray | None, branch: int | None) -> str:
    """``[cf1, cf4, cf6, cfx]``: quadrants of joints 1, 4 and 6 and the IK branch (0-7).

    Quadrant n holds angles in [n 90, (n + 1) 90) degrees. cfx is cadpath's branch number,
    4 shoulder + 2 wrist + elbow (bits set for the "-" solutions), the configuration the
    reachability check chose.
    """
    if q is None:
        return "[0,0,0,0]"
    quad = np.floor(np.asarray(q)[[0, 3, 5]] / (np.pi / 2)).astype(int)
    return f"[{quad[0]},{quad[1]},{quad[2]},{0 if branch is None or branch < 0 else int(branch)}]"


def rapid(job: ExportJob, *, tool_mass: float = 1.0) -> str:
    """A ``MODULE`` with ``PERS tooldata``, ``TASK PERS wobjdata``, ``CONST robtarget`` per target and
    ``PROC main()`` of ``MoveL`` moves. Positions in mm, quaternions w-first. Zones are at most
    half the distance to the neighbouring targets; the first and last moves are ``fine``.
    """
    mm = 1000.0
    tq = quaternions(job.tcp[None, :3, :3])[0]
    fq = quaternions(job.frame[None, :3, :3])[0]
    pq = quaternions(job.poses[:, :3, :3])
    radii_mm = np.round(job.blend_radii() * mm, 3)
    wobj = job.frame_name if job.frame_name.replace("_", "a").isalnum() else "wobj_cadpath"
    lines = [f"MODULE {job.name}"]
    lines.append(f"  ! cadpath: {len(job.poses)} targets in work object {wobj}; mm, quaternions q1..q4 = w, x, y, z")
    lines += [f"  ! {w}" for w in job.warning_lines()]
    lines.append(
        f"  PERS tooldata tcadpath := [TRUE,[{_vec(job.tcp[:3, 3] * mm)},{_vec(tq, 9)}],[{tool_mass:.3f},[0,0,1],[1,0,0,0],0,0,0]];"
    )
    lines.append(
        f'  TASK PERS wobjdata {wobj} := [FALSE,TRUE,"",[{_vec(job.frame[:3, 3] * mm)},{_vec(fq, 9)}],[[0,0,0],[1,0,0,0]]];'
    )
    lines.append(f"  CONST speeddata vcadpath := [{job.speed * mm:.3f},500,5000,1000];")
    zones: dict[float, str] = {}
    for r in radii_mm:
        if r > 0 and r not in zones:
            zones[float(r)] = f"zcadpath{len(zones)}"
    for r, zname in zones.items():
        lines.append(
            f"  CONST zonedata {zname} := [FALSE,{r:.3f},{1.5 * r:.3f},{1.5 * r:.3f},{0.15 * r:.3f},{1.5 * r:.3f},{0.15 * r:.3f}];"
        )
    for i, pose in enumerate(job.poses):
        q = None if job.q is None else job.q[i]
        b = None if job.branch is None else int(job.branch[i])
        lines.append(f"  CONST robtarget p{i} := [{_vec(pose[:3, 3] * mm)},{_vec(pq[i], 9)},{confdata(q, b)},{EXTAX}];")
    lines.append("  PROC main()")
    for i, r in enumerate(radii_mm):
        zone = zones.get(float(r), "fine")
        lines.append(f"    MoveL p{i}, vcadpath, {zone}, tcadpath \\WObj:={wobj};")
    lines.append("  ENDPROC")
    lines.append("ENDMODULE")
    return "\n".join(lines) + "\n"
