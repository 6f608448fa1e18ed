"""Reachability: IK branch choice, joint limits, singularities, jumps and collisions per target."""

from cadpath.reach.check import allowed_branches, check_reachability
from cadpath.reach.collision import CollisionChecker
from cadpath.reach.joints import check_joint_position, swept_collision
from cadpath.reach.report import REASONS, ReachOptions, ReachReport

__all__ = [
    "REASONS",
    "CollisionChecker",
    "ReachOptions",
    "ReachReport",
    "allowed_branches",
    "check_joint_position",
    "check_reachability",
    "swept_collision",
]
