"""Making paths reachable: the tool's free rotation about its own axis (a Viterbi search) and the base placement."""

from cadpath.optimize.placement import BaseResult, optimize_base
from cadpath.optimize.rotation import (
    RotationResult,
    RotationWeights,
    optimize_tool_rotation,
    rotate_about_tool_z,
    rotation_keys,
)

__all__ = [
    "BaseResult",
    "RotationResult",
    "RotationWeights",
    "optimize_base",
    "optimize_tool_rotation",
    "rotate_about_tool_z",
    "rotation_keys",
]
