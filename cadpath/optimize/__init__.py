"""Making paths reachable: the tool's free rotation about its own axis (a Viterbi search)."""

from cadpath.optimize.rotation import (
    RotationResult,
    RotationWeights,
    optimize_tool_rotation,
    rotate_about_tool_z,
    rotation_keys,
)

__all__ = ["RotationResult", "RotationWeights", "optimize_tool_rotation", "rotate_about_tool_z", "rotation_keys"]
