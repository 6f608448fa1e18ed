"""Reachability: IK branch choice, joint limits, singularities, jumps and collisions per target."""

from cadpath.reach.check import allowed_branches, check_reachability
from cadpath.reach.collision import CollisionChecker
from cadpath.reach.joints import check_joint_position, swept_collision
from cadpath.reach.memo import ReachMemo
from cadpath.reach.report import REASONS, ReachOptions, ReachReport
from cadpath.reach.station import StationCheck, check_station

__all__ = [
    "REASONS",
    "CollisionChecker",
    "ReachMemo",
    "ReachOptions",
    "ReachReport",
    "StationCheck",
    "allowed_branches",
    "check_joint_position",
    "check_reachability",
    "check_station",
    "swept_collision",
]
