"""KUKA KRL programs: a ``.src`` with the BASE and TOOL frames and LIN moves, a ``.dat`` of E6POS."""

from __future__ import annotations

import numpy as np

from cadpath.export.job import ExportJob
from cadpath.export.rotations import euler_zyx_deg

SEPARATOR = ";=== cadpath: end of .src, start of .dat ===\n"


def _frame(pose: np.ndarray) -> str:
    a, b, c = euler_zyx_deg(pose[None, :3, :3])[0]
    x, y, z = pose[:3, 3] * 1000.0
    return f"{{X {x:.6f},Y {y:.6f},Z {z:.6f},A {a:.9f},B {b:.9f},C {c:.9f}}}"


def krl_src(job: ExportJob) -> str:
    """The ``.src``: ``$BASE`` from the work frame, ``$TOOL`` from the TCP, ``$VEL.CP``, LIN C_DIS moves.

    ``$APO.CDIS`` (mm) is set before each move whose approximation distance changes; it is at most
    half the distance to the neighbouring targets, and the last move stops exactly.
    """
    radii = np.round(job.blend_radii() * 1000.0, 3)
    lines = [f"DEF {job.name}()"]
    lines.append(f"  ; cadpath: {len(job.poses)} targets in BASE {job.frame_name}; mm, A B C = Z-Y-X Euler degrees")
    lines += [f"  ; {w}" for w in job.warning_lines()]
    lines.append("  BAS(#INITMOV, 0)")
    lines.append(f"  $BASE = {_frame(job.frame)}")
    lines.append(f"  $TOOL = {_frame(job.tcp)}")
    lines.append(f"  $VEL.CP = {job.speed:.4f}")
    lines.append(f"  $ACC.CP = {job.acceleration:.4f}")
    current = None
    for i, r in enumerate(radii):
        if r > 0:
            if r != current:
                lines.append(f"  $APO.CDIS = {r:.3f}")
                current = r
            lines.append(f"  LIN XP{i} C_DIS")
        else:
            lines.append(f"  LIN XP{i}")
    lines.append("END")
    return "\n".join(lines) + "\n"


def krl_dat(job: ExportJob) -> str:
    """The ``.dat``: one ``DECL E6POS`` per target (mm, degrees), external axes 0."""
    abc = euler_zyx_deg(job.poses[:, :3, :3])
    lines = [f"DEFDAT {job.name}"]
    for i, pose in enumerate(job.poses):
        x, y, z = pose[:3, 3] * 1000.0
        a, b, c = abc[i]
        lines.append(
            f"  DECL E6POS XP{i}={{X {x:.6f},Y {y:.6f},Z {z:.6f},A {a:.9f},B {b:.9f},C {c:.9f},E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}}"
        )
    lines.append("ENDDAT")
    return "\n".join(lines) + "\n"


def krl(job: ExportJob) -> str:
    """Both files in one text, ``.src`` first, split at :data:`SEPARATOR` (see :func:`split_krl`)."""
    return krl_src(job) + SEPARATOR + krl_dat(job)


def split_krl(text: str) -> tuple[str, str]:
    """The ``.src`` and ``.dat`` parts of :func:`krl` output."""
    src, dat = text.split(SEPARATOR)
    return src, dat
