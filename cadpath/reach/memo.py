"""What a reachability check leaves for the next check of nearly the same targets.

An edit inside a long path changes a few of its targets; the studio checks the path again after
every edit. :class:`ReachMemo` holds the last check's IK and collision verdicts, and
:func:`~cadpath.reach.check.check_reachability` takes from it what still holds: the IK of the
blocks of targets whose poses are the same to the bit (:meth:`~cadpath.robot.Robot.solve_ik_again`),
and the collision verdict of every target whose joint angles are the same to the bit (a verdict
depends on the joint angles alone). The report is the one of a check from scratch, to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray, float_bits
from cadpath.robot.robot import IKSolution, Robot


@dataclass(eq=False)
class ReachMemo:
    """The last check of one path, for the next: pass the same memo to each check of that path.

    It is used only by the same robot object (its base, tool and limits) with the same collision
    checker object, and replaced by each check.
    """

    robot: Robot | None = None
    checker: Any = None
    hint: float | None = None
    poses: FloatArray | None = None
    solution: IKSolution | None = None
    q: FloatArray | None = None
    """The chosen joint angles, shape (N, 6) [rad]."""
    checked: NDArray[np.bool_] | None = None
    """The targets whose collisions were checked (those with a branch), shape (N,)."""
    pair: NDArray[Any] | None = None
    depth: FloatArray | None = None

    def ik(self, robot: Robot, poses: FloatArray, hint: float | None) -> IKSolution:
        """The IK of ``poses``, the unchanged blocks taken from the last check's."""
        same = self.robot is robot and self.hint == hint and self.poses is not None and self.solution is not None
        earlier = (self.poses, self.solution) if same else None
        solution = robot.solve_ik_again(poses, earlier, q6_hint=hint)  # type: ignore[arg-type]
        kept = poses if not poses.flags.writeable else poses.copy()  # the caller may change its array
        self.robot, self.hint, self.poses, self.solution = robot, hint, kept, solution
        return solution

    def known(self, checker: Any, q: FloatArray) -> NDArray[np.bool_]:
        """Which rows of ``q`` (N, 6) the last check's collision verdicts hold for: checked there,
        at the same index, with the same joint angles to the bit."""
        out = np.zeros(len(q), dtype=bool)
        if self.checker is not checker or self.q is None or self.checked is None:
            return out
        m = min(len(q), len(self.q))
        out[:m] = np.all(float_bits(q[:m]) == float_bits(self.q[:m]), axis=1) & self.checked[:m]
        return out

    def keep_collisions(
        self, checker: Any, q: FloatArray, checked: NDArray[np.bool_], pair: NDArray[Any], depth: FloatArray
    ) -> None:
        self.checker, self.q, self.checked = checker, q.copy(), checked.copy()
        self.pair, self.depth = pair.copy(), depth.copy()
