"""The reachability report: a frozen per-target verdict with reasons and margins."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray

#: Reasons in order of precedence: a target gets the first that applies.
REASONS = ("ok", "unreachable", "joint_limit", "singular", "collision", "jump")


@dataclass(frozen=True)
class ReachOptions:
    """Thresholds of the reachability check."""

    max_joint_step: float = 0.5
    """A joint moving more than this between neighbouring targets is a jump [rad]."""
    wrist_singular: float = 0.05
    """The wrist measure (|sin| of the wrist's bending axis: q5) below this is near the wrist
    singularity (within ~2.9 degrees of 0 or 180); each structure says its measures
    (:meth:`cadpath.robot.structure.Kinematics.singularity_measures`)."""
    elbow_singular: float = 0.05
    """The elbow measure (a sine: the arm stretched or folded) below this is near the elbow singularity."""
    shoulder_singular: float = 0.02
    """The wrist closer than this to the base axis (the shoulder measure) makes the shoulder singular [m]."""


@dataclass(frozen=True, eq=False)
class ReachReport:
    """Per-target reachability of a path by a robot (a frozen result).

    Arrays have one entry per target (N). ``q`` holds the chosen joint solution; where a target
    has none, it repeats the previous solution (or ``q_start``, or zeros) so that a robot shown
    along the path stays where it was; ``ok`` is False there.
    """

    ok: NDArray[np.bool_]
    """Target passes every check, shape (N,)."""
    q: FloatArray
    """Chosen joint angles, shape (N, 6) [rad], continuous along the path within a branch."""
    reason: NDArray[np.str_]
    """One of :data:`REASONS`, shape (N,): the first that applies."""
    detail: NDArray[np.str_]
    """A sentence on why the target failed ("" when ok), shape (N,)."""
    branch: NDArray[np.int64]
    """IK branch index 0-7 of the chosen solution (-1 if none), shape (N,)."""
    limit_margin: FloatArray
    """Smallest distance of a joint to its limit [rad], shape (N,)."""
    manipulability: FloatArray
    """|det J| of the chosen solution [m^3], shape (N,)."""
    singularity: NDArray[np.str_]
    """The nearest of "wrist", "elbow", "shoulder", shape (N,)."""
    singularity_ratio: FloatArray
    """That measure over its threshold (below 1 counts as singular), shape (N,)."""
    joint_step: FloatArray
    """Largest joint motion from the previous target [rad], shape (N,); from q_start (or 0) first."""
    collision: NDArray[np.str_]
    """The first colliding pair "a <-> b", or "", shape (N,)."""
    options: ReachOptions
    checked_collisions: bool
    tip_depth: FloatArray | None = None
    """How deep the TCP is inside the part its tool tip passes into [m], 0 where it is not inside
    one, shape (N,); None when collisions were not checked."""

    def tips_inside(self) -> FloatArray:
        """The depths [m] of the targets whose tool tip is inside a part (empty: none)."""
        if self.tip_depth is None:
            return np.zeros(0)
        return self.tip_depth[self.tip_depth > 0]

    def __len__(self) -> int:
        return len(self.ok)

    def part(self, start: int, stop: int) -> ReachReport:
        """The report of targets ``start:stop`` (a path's part of the report of its approach, path
        and retract, say): every per-target array cut; the joint step into ``start`` is kept."""
        from dataclasses import fields, replace

        n = len(self)
        cut = {
            f.name: getattr(self, f.name)[start:stop]
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray) and len(getattr(self, f.name)) == n
        }
        return replace(self, **cut)

    @property
    def fraction(self) -> float:
        """Fraction of targets that are ok, in [0, 1] (1.0 for an empty path)."""
        return float(np.mean(self.ok)) if len(self.ok) else 1.0

    @property
    def counts(self) -> dict[str, int]:
        """Number of targets per reason, every reason listed."""
        c = Counter(self.reason.tolist())
        return {r: int(c.get(r, 0)) for r in REASONS}

    @property
    def first_failure(self) -> int | None:
        """Index of the first target that is not ok, or None."""
        bad = np.flatnonzero(~self.ok)
        return int(bad[0]) if bad.size else None

    @property
    def failing(self) -> NDArray[np.intp]:
        """Indices of the targets that are not ok."""
        return np.flatnonzero(~self.ok)

    def summary(self, max_rows: int = 20) -> str:
        """A readable summary: counts per reason, the largest joint step, and failing targets."""
        n = len(self)
        lines = [f"reachable: {int(self.ok.sum())} of {n} targets ({100.0 * self.fraction:.1f} %)"]
        counts = ", ".join(f"{r} {c}" for r, c in self.counts.items() if c or r == "ok")
        lines.append(f"by reason: {counts}")
        if n:
            k = int(np.argmax(self.joint_step))
            lines.append(f"largest joint step: {self.joint_step[k]:.4f} rad at target {k}")
            lines.append(f"smallest joint-limit margin: {float(np.min(self.limit_margin)):.4f} rad")
        if not self.checked_collisions:
            lines.append("collisions: not checked")
        first = self.first_failure
        if first is not None:
            lines.append(f"first failing target: {first}")
            for i in self.failing[:max_rows]:
                lines.append(f"  target {i:>6}: {self.reason[i]:<12} {self.detail[i]}")
            more = len(self.failing) - max_rows
            if more > 0:
                lines.append(f"  ... and {more} more")
        return "\n".join(lines)
