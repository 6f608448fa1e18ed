"""Process angles of the tool: tool x along the direction of travel, lead, tilt and spin.

Applied to each target after its orientation is found (Slerp of the key orientations, eqs 21-22,
or the surface normal)::

            travel ->                          tool z (approach) is the axis drawn down
       lead: leans within the plane of travel (about tool y)   |  /
       tilt: leans sideways, across the travel  (about tool x)  | /  lead
       spin: turns about the resulting tool z                   |/
                                                            ----*----> tool x (travel)

1. ``tool_x="tangent"``: tool x is the direction of travel projected perpendicular to tool z,
   tool y = z x x (the tool z axis is kept); ``"keys"`` keeps the key orientations' x.
2. lead: ``R <- R Ry(lead)``, the tool leans forward (positive) or back within the x-z plane.
3. tilt: ``R <- R Rx(tilt)``, sideways.
4. spin: ``R <- R Rz(spin)``, about the tool axis that results.
"""

from __future__ import annotations

import numpy as np

from cadpath.checks import FloatArray
from cadpath.errors import GeometryError
from cadpath.options import TOOL_X_MODES  # re-exported


def travel_directions(positions: FloatArray) -> FloatArray:
    """Unit direction of travel at each of a segment's targets (N, 3), from neighbouring targets."""
    if len(positions) < 2:
        raise GeometryError("the direction of travel needs at least two targets")
    d = np.gradient(positions, axis=0)
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.where(norm > 0, norm, 1.0)


def _axis_rotation(axis: int, angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    r = np.eye(3)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def apply_process(
    rotations: FloatArray,
    positions: FloatArray,
    *,
    tool_x: str = "keys",
    lead: float = 0.0,
    tilt: float = 0.0,
    spin: float = 0.0,
) -> FloatArray:
    """Tool orientations (N, 3, 3) with the process angles applied (see the module's sketch).

    Args:
        rotations: orientations of the targets (N, 3, 3), tool z the approach direction.
        positions: the targets' positions (N, 3) [m], for the direction of travel.
        tool_x: "keys" or "tangent".
        lead, tilt, spin: [rad].
    """
    if tool_x not in TOOL_X_MODES:
        raise GeometryError(f"tool_x must be one of {', '.join(TOOL_X_MODES)}, got {tool_x!r}")
    out = np.array(rotations, dtype=np.float64)
    if tool_x == "tangent":
        z = out[:, :, 2]
        t = travel_directions(positions)
        x = t - np.einsum("ij,ij->i", t, z)[:, None] * z
        norm = np.linalg.norm(x, axis=1)
        if np.any(norm < 1e-9):
            k = int(np.argmin(norm))
            raise GeometryError(
                f"target {k}: the tool axis is along the direction of travel, so tool x cannot follow it; "
                "use the key orientations' x"
            )
        x /= norm[:, None]
        out = np.stack([x, np.cross(z, x), z], axis=2)
    for axis, angle in ((1, lead), (0, tilt), (2, spin)):
        if angle:
            out = out @ _axis_rotation(axis, float(angle))
    return out
