"""All numerical tolerances of cadpath in one place, so a reader finds them.

Lengths are in metres, angles in radians; "relative" tolerances are dimensionless.
"""

from __future__ import annotations

#: Two points closer than this [m] are coincident (frame points, arc points, segment ends).
COINCIDENT = 1e-9

#: Three points whose triangle has |AB x AC| < COLLINEAR * |AB| * |AC| (the sine of the angle at A)
#: are collinear: no frame, no circle.
COLLINEAR = 1e-9

#: A normal is accepted as unit when | |n| - 1 | is below this.
UNIT_NORMAL = 1e-6

#: Nagata normals with |n1 x n2|^2 = 1 - a^2 below this are treated as parallel: c = 0 (eq. 15).
PARALLEL_NORMALS = 1e-12

#: A last step shorter than ABSORB * k, or than ABSORB_LENGTH, is merged into the previous one
#: (no near-duplicate target).
ABSORB = 1e-6
ABSORB_LENGTH = 1e-6  # [m]: far below any robot's repeatability (a UR5's is 30 micrometres)


def absorb_fraction(step: float) -> float:
    """The remainder, as a fraction of the step k, below which a last step is merged (at most 0.5)."""
    return min(0.5, max(ABSORB, ABSORB_LENGTH / step))


#: The largest number of targets one segment may produce.
MAX_TARGETS_PER_SEGMENT = 1_000_000

#: Consecutive segments must meet within this distance [m].
CONTINUITY = 1e-6

#: Largest Nagata phase angle (eq. 14, alpha < 180 degrees), with a margin against round-off [rad].
MAX_NAGATA_ANGLE = 3.141592653589793 - 1e-6

#: A Nagata curve whose apex lies farther from its chord than this many chord lengths is refused:
#: nearly (not exactly) parallel normals make eq. 15's c explode (5 cm to 50 m off a 100 mm chord).
MAX_NAGATA_BULGE = 1.0

#: The largest number of targets one path may produce (all its segments together).
MAX_TARGETS_PER_PATH = 2_000_000

#: Slack of the closed-form IK's domain tests (arccos arguments of q5 and q3, the shoulder cylinder
#: rho >= d4, relative to the lengths involved): poses exactly on a boundary (q5 = 0, the arm
#: stretched, the wrist centre on the cylinder) must not be lost to rounding. A branch found this
#: way is still verified by forward kinematics to 1e-9.
IK_DOMAIN = 1e-9

#: A joint this far past its limit still counts as within it [rad] (a pose at the limit, rounded).
JOINT_LIMIT = 1e-9
