"""Calibration from taught frame points: the real work frame (eq. 1) and the re-mapped targets.

The work frame is defined in CAD by three points A, B, C (eq. 1). On the real robot the user
teaches the same three points (in the robot's base frame, in mm, as the pendant shows them); eq. 1
on the taught points gives the real frame. Targets exported relative to the work frame then land
on the real part. The taught triangle's side lengths are compared with the CAD ones: they must
agree (a rigid part), so a large difference means a mistyped or mistaught point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cadpath.checks import FloatArray, as_array
from cadpath.path.frames import frame_from_points, invert_pose

#: Side-length differences above this flag the taught triangle as suspicious [m].
TOLERANCE = 0.002


@dataclass(frozen=True, eq=False)
class Calibration:
    """The real work frame from taught points and how well they match the CAD triangle."""

    frame: FloatArray
    """``T_base_frame`` of the real work frame, shape (4, 4) [m]."""
    side_errors: FloatArray
    """Taught minus CAD side lengths |AB|, |BC|, |CA| [m], shape (3,)."""
    tolerance: float
    z_angle: float = 0.0
    """Angle between the taught frame's z axis and the CAD frame's, both in the controller's base [rad]."""

    @property
    def max_error(self) -> float:
        return float(np.max(np.abs(self.side_errors)))

    @property
    def mirrored(self) -> bool:
        """The taught triangle is the CAD one's mirror image: point C lies on the other side of AB."""
        return self.z_angle > np.pi / 2

    @property
    def ok(self) -> bool:
        return self.max_error <= self.tolerance and not self.mirrored

    def report(self) -> str:
        names = ("AB", "BC", "CA")
        parts = ", ".join(f"{n} {e * 1e3:+.3f} mm" for n, e in zip(names, self.side_errors, strict=True))
        if self.mirrored:
            return (
                f"taught point C is on the other side of the x axis (A to B) than in CAD: the work frame's z axis "
                f"would be turned {np.degrees(self.z_angle):.1f} degrees from the CAD one (upside down); teach C on "
                "the frame's +y side, as in CAD"
            )
        if self.ok:
            return f"taught triangle matches the CAD one within {self.tolerance * 1e3:.1f} mm ({parts})"
        worst = names[int(np.argmax(np.abs(self.side_errors)))]
        return (
            f"the taught triangle differs from the CAD one by up to {self.max_error * 1e3:.3f} mm ({parts}); "
            f"side {worst} is off: check for a mistyped or mistaught point"
        )


def parse_taught(text: str) -> FloatArray:
    """Three taught points written ``"x,y,z; x,y,z; x,y,z"`` [mm] as a (3, 3) array.

    Raises:
        ExportError: anything but three comma-separated triples of numbers.
    """
    from cadpath.export.job import ExportError

    try:
        pts = np.array([[float(v) for v in p.split(",")] for p in text.split(";")])
    except ValueError:
        pts = np.zeros(0)
    if pts.shape != (3, 3) or not np.all(np.isfinite(pts)):
        raise ExportError(f"taught points must be three 'x,y,z' in mm separated by ';', got {text!r}")
    return pts


def parse_joints(text: str) -> tuple[float, ...]:
    """Six joint angles written ``"j1,j2,j3,j4,j5,j6"`` [deg].

    Raises:
        ExportError: anything but six comma-separated finite numbers.
    """
    from cadpath.export.job import ExportError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 6 or not all(np.isfinite(values)):
        raise ExportError(f"joint angles must be six comma-separated numbers in degrees, got {text!r}")
    return values


def _sides(p: FloatArray) -> FloatArray:
    return np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)


def calibrate(
    cad_points: Any, taught_points_mm: Any, *, tolerance: float = TOLERANCE, cad_frame_in_base: Any = None
) -> Calibration:
    """The real work frame from the three taught points.

    Side lengths alone cannot tell a triangle from its mirror image (point C taught on the wrong
    side of AB), which turns the frame's z axis over; with ``cad_frame_in_base`` the taught frame's
    z axis is compared with the CAD one and a turn of more than 90 degrees is refused.

    Args:
        cad_points: A, B, C of the frame in the CAD world [m], shape (3, 3).
        taught_points_mm: the same points taught on the robot, in the controller's base frame
            (as the pendant shows them) [mm], shape (3, 3).
        tolerance: side-length difference that flags a bad point [m].
        cad_frame_in_base: ``T_controller_frame`` of the CAD frame (4, 4) [m], for the mirror check.
    """
    cad = as_array(cad_points, "cad_points", (3, 3))
    taught = as_array(taught_points_mm, "taught_points_mm", (3, 3)) / 1000.0
    frame = frame_from_points(*taught)
    angle = 0.0
    if cad_frame_in_base is not None:
        z_cad = as_array(cad_frame_in_base, "cad_frame_in_base", (4, 4))[:3, 2]
        angle = float(np.arccos(np.clip(frame[:3, 2] @ z_cad, -1.0, 1.0)))
    return Calibration(frame, _sides(taught) - _sides(cad), tolerance, angle)


def remap(poses_in_cad_world: FloatArray, cad_frame: FloatArray, real_frame_in_base: FloatArray) -> FloatArray:
    """Targets moved from the CAD cell to the real one: ``T_base_real @ T_cad_world_frame^-1 @ T``."""
    return real_frame_in_base @ invert_pose(cad_frame) @ poses_in_cad_world
