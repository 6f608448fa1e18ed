"""cadpath: robot paths from CAD, discretized, oriented, checked and exported.

The geometry follows Mendes, Neto, Pires and Loureiro, "Discretization and fitting of nominal data
for autonomous robots"; equation numbers in docstrings are that paper's. Units are SI (m, rad, s,
N), poses are 4x4 ``T_a_b`` matrices and quaternions are ``wxyz``.
"""

from cadpath.errors import CadpathError, GeometryError
from cadpath.path import (
    TOOL_DOWN,
    ArcSegment,
    Circle,
    DeviationProfile,
    LinearSegment,
    NagataSegment,
    Path,
    Segment,
    Targets,
    circle_deviation,
    circle_from_points,
    discretize_arc,
    discretize_linear,
    discretize_nagata,
    discretize_nagata_normals,
    frame_from_points,
    invert_pose,
    nagata_coefficient,
    radial_deviation,
    slerp,
    transform_points,
)

__version__ = "0.1.0"

# Robot and reachability entry points load Pinocchio; they are imported on first use so that the
# geometry stays quick to import.
_LAZY = {
    "load_robot": "cadpath.robot",
    "Robot": "cadpath.robot",
    "check_reachability": "cadpath.reach",
    "ReachReport": "cadpath.reach",
    "ReachOptions": "cadpath.reach",
    "optimize_tool_rotation": "cadpath.optimize",
    "optimize_base": "cadpath.optimize",
    "plan_timing": "cadpath.timing",
    "cycle_time": "cadpath.timing",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cadpath' has no attribute {name!r}")


__all__ = [
    "TOOL_DOWN",
    "ArcSegment",
    "CadpathError",
    "Circle",
    "DeviationProfile",
    "GeometryError",
    "LinearSegment",
    "NagataSegment",
    "Path",
    "ReachOptions",
    "ReachReport",
    "Robot",
    "Segment",
    "Targets",
    "check_reachability",
    "circle_deviation",
    "circle_from_points",
    "discretize_arc",
    "discretize_linear",
    "discretize_nagata",
    "discretize_nagata_normals",
    "frame_from_points",
    "invert_pose",
    "load_robot",
    "nagata_coefficient",
    "radial_deviation",
    "slerp",
    "transform_points",
]
