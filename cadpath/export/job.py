"""What an exporter needs: targets in a work frame, the frame in the robot base, tool, motion."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray
from cadpath.errors import CadpathError


def program_name(name: str) -> str:
    """A valid program / module name from a path name: other characters become ``_``."""
    safe = "".join(c if c.isalnum() else "_" for c in name) or "path"
    return safe if safe[:1].isalpha() else f"p_{safe}"


class ExportError(CadpathError, ValueError):
    """An export that cannot be written as asked (unreachable targets, bad options)."""


@dataclass(frozen=True, eq=False)
class ExportJob:
    """A path ready to be written as a program or a target table.

    Poses are ``T_frame_tool`` (targets in the work frame, eqs 2-3) and ``T_base_frame`` (the work
    frame in the robot's base frame, as the controller knows it after calibration).
    """

    name: str
    """Program / module name (letters, digits, underscores)."""
    poses: FloatArray
    """``T_frame_tool`` of every target, shape (N, 4, 4) [m]."""
    frame_name: str = "wobj1"
    frame: FloatArray = field(default_factory=lambda: np.eye(4))
    """``T_base_frame``, shape (4, 4) [m]."""
    tcp: FloatArray = field(default_factory=lambda: np.eye(4))
    """``T_flange_tool``, shape (4, 4) [m]."""
    q: FloatArray | None = None
    """Chosen joint solution of every target, shape (N, 6) [rad], for configuration data."""
    branch: NDArray[np.int64] | None = None
    """Chosen IK branch (0-7) of every target, shape (N,)."""
    speed: float = 0.05
    """TCP speed [m/s]."""
    acceleration: float = 0.5
    """TCP acceleration [m/s^2] (URScript)."""
    blend: float = 0.002
    """Wanted blend / zone / approximation radius [m]; limited per target so neighbours never overlap."""
    s: FloatArray | None = None
    """Arc length of every target [m], shape (N,), for tables."""
    segment: NDArray[np.int64] | None = None
    """Segment index of every target, shape (N,), for tables."""
    unreachable: tuple[int, ...] = ()
    """Targets exported although the reachability check failed them (written as a warning)."""

    def __post_init__(self) -> None:
        if not self.name.replace("_", "a").isalnum() or not self.name[:1].isalpha():
            raise ExportError(f"program name must start with a letter and use letters, digits and _, got {self.name!r}")
        if self.speed <= 0 or not np.isfinite(self.speed):
            raise ExportError(f"speed must be > 0 m/s, got {self.speed!r}")
        if self.acceleration <= 0 or not np.isfinite(self.acceleration):
            raise ExportError(f"acceleration must be > 0 m/s^2, got {self.acceleration!r}")
        if self.blend < 0 or not np.isfinite(self.blend):
            raise ExportError(f"blend radius must be >= 0 m, got {self.blend!r}")
        if len(self.poses) == 0:
            raise ExportError("there are no targets to export")

    @property
    def positions(self) -> FloatArray:
        return self.poses[:, :3, 3]

    def blend_radii(self) -> FloatArray:
        """Blend radius per target [m]: at most half the distance to each neighbour, 0 at the ends.

        Two neighbouring blends then never overlap: r_i + r_{i+1} <= |p_{i+1} - p_i|.
        """
        p = self.positions
        n = len(p)
        r = np.full(n, self.blend)
        if n < 2:
            return np.zeros(n)
        gaps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        r[:-1] = np.minimum(r[:-1], gaps / 2)
        r[1:] = np.minimum(r[1:], gaps / 2)
        r[0] = r[-1] = 0.0
        return r

    def warning_lines(self) -> list[str]:
        if not self.unreachable:
            return []
        shown = ", ".join(str(i) for i in self.unreachable[:50])
        more = f" and {len(self.unreachable) - 50} more" if len(self.unreachable) > 50 else ""
        return [f"WARNING: exported although targets {shown}{more} failed the reachability check"]
