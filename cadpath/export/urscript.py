"""URScript programs: ``movel`` through targets given relative to a feature (work frame) pose."""

from __future__ import annotations

from cadpath.export.job import ExportJob
from cadpath.export.rotations import rotvecs


def _pose(values: list[float]) -> str:
    return "p[" + ", ".join(f"{v:.9f}" for v in values) + "]"


def urscript(job: ExportJob) -> str:
    """A ``def name(): ... end`` program with its final call.

    The work frame is the feature pose ``frame = p[x, y, z, rx, ry, rz]`` in the base frame
    (metres, rotation vector in radians); each target is ``pose_trans(frame, p[...])``, moved to
    with ``movel(..., a=, v=, r=)``. Blend radii are at most half the distance to each neighbour
    (so neighbouring blends never overlap) and 0 at the first and last target.
    """
    fr = job.frame
    fr_rv = rotvecs(fr[None, :3, :3])[0]
    tcp_rv = rotvecs(job.tcp[None, :3, :3])[0]
    rv = rotvecs(job.poses[:, :3, :3])
    radii = job.blend_radii()
    lines = [f"def {job.name}():"]
    lines.append(f"  # cadpath: {len(job.poses)} targets in work frame {job.frame_name!r}; metres, radians")
    lines += [f"  # {w}" for w in job.warning_lines()]
    lines.append(f"  set_tcp({_pose([*job.tcp[:3, 3], *tcp_rv])})")
    lines.append(f"  frame = {_pose([*fr[:3, 3], *fr_rv])}")
    a, v = job.acceleration, job.speed
    for i, (pose, r) in enumerate(zip(job.poses, radii, strict=True)):
        target = _pose([*pose[:3, 3], *rv[i]])
        lines.append(f"  movel(pose_trans(frame, {target}), a={a:.4f}, v={v:.4f}, r={r:.6f})  # target {i}")
    lines.append("end")
    lines.append(f"{job.name}()")
    return "\n".join(lines) + "\n"
