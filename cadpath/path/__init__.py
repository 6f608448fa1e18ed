"""Path geometry: frames (eqs 1-3), segments (eqs 4-20), orientation (eqs 21-22), deviation."""

from cadpath.path.arc import discretize_arc
from cadpath.path.circle import Circle, circle_from_points
from cadpath.path.deviation import DeviationProfile, circle_deviation, radial_deviation
from cadpath.path.frames import frame_from_points, invert_pose, transform_points
from cadpath.path.linear import discretize_linear
from cadpath.path.nagata import discretize_nagata, discretize_nagata_normals, nagata_coefficient
from cadpath.path.orientation import slerp
from cadpath.path.segments import TOOL_DOWN, ArcSegment, LinearSegment, NagataSegment, Segment
from cadpath.path.targets import Path, Targets

__all__ = [
    "TOOL_DOWN",
    "ArcSegment",
    "Circle",
    "DeviationProfile",
    "LinearSegment",
    "NagataSegment",
    "Path",
    "Segment",
    "Targets",
    "circle_deviation",
    "circle_from_points",
    "discretize_arc",
    "discretize_linear",
    "discretize_nagata",
    "discretize_nagata_normals",
    "frame_from_points",
    "invert_pose",
    "nagata_coefficient",
    "radial_deviation",
    "slerp",
    "transform_points",
]
