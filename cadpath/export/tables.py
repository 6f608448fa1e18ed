"""Target tables (CSV) in a chosen frame."""

from __future__ import annotations

import io

import numpy as np

from cadpath.path.targets import Targets


def targets_csv(targets: Targets, *, frame_name: str = "world", path_name: str = "path", header: bool = True) -> str:
    """Targets as CSV: index, segment, s [m], x y z [m], qw qx qy qz (``wxyz``), in the given frame.

    Args:
        targets: targets already expressed in the frame named ``frame_name``.
        frame_name: the frame the poses are expressed in, stated in the header.
        path_name: the path's name, stated in the header.
        header: write the ``#`` comment lines and the column names.
    """
    out = io.StringIO()
    if header:
        out.write(f"# cadpath targets of path {path_name!r}, expressed in frame {frame_name!r}\n")
        out.write("# units: metres; orientation: unit quaternion w, x, y, z (tool z = approach direction)\n")
        out.write("index,segment,s_m,x_m,y_m,z_m,qw,qx,qy,qz\n")
    pos, quat = targets.positions, targets.quaternions
    for i in range(len(targets)):
        values = ",".join(f"{v:.9f}" for v in (targets.s[i], *pos[i], *quat[i]))
        out.write(f"{i},{int(targets.segment[i])},{values}\n")
    return out.getvalue()


def read_targets_csv(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parse :func:`targets_csv` output: ``(segment (N,), positions (N, 3), quaternions (N, 4))``."""
    rows = [
        line.split(",")
        for line in text.splitlines()
        if line and not line.startswith("#") and not line.startswith("index")
    ]
    data = np.array([[float(v) for v in r] for r in rows]) if rows else np.zeros((0, 10))
    return data[:, 1].astype(np.int64), data[:, 3:6], data[:, 6:10]
