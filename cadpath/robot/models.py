"""UR robot models from example-robot-data, loaded with Pinocchio.

example-robot-data 6.0.0 ships no Python module: its URDFs, SRDFs and meshes live under the wheel's
``cmeel.prefix/share`` folder, which is found here from the installed distribution's file list, so
it works in any environment (virtual or not). Mesh URIs ``package://example-robot-data/...`` resolve
against that share folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

from cadpath.errors import RobotModelError


@dataclass(frozen=True)
class URParameters:
    """Standard Denavit-Hartenberg lengths of a UR arm [m] (alpha = pi/2, 0, 0, pi/2, -pi/2, 0)."""

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float


@dataclass(frozen=True)
class RobotSpec:
    """Where a known robot's description lives inside example-robot-data."""

    name: str
    urdf: str
    """URDF path relative to the share folder."""
    srdf: str
    """SRDF path (collision pairs to ignore) relative to the share folder."""
    dh: URParameters
    flange: str = "tool0"
    base: str = "base_link"


_UR = "example-robot-data/robots/ur_description"

#: The robots :func:`~cadpath.robot.load_robot` knows. The UR3 and UR10 use the UR5's SRDF: the
#: link names and the adjacent-link pairs it disables are the same on all three.
ROBOTS: dict[str, RobotSpec] = {
    "ur3": RobotSpec(
        "ur3",
        f"{_UR}/urdf/ur3_robot.urdf",
        f"{_UR}/srdf/ur5.srdf",
        URParameters(0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
    ),
    "ur5": RobotSpec(
        "ur5",
        f"{_UR}/urdf/ur5_robot.urdf",
        f"{_UR}/srdf/ur5.srdf",
        URParameters(0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
    ),
    "ur10": RobotSpec(
        "ur10",
        f"{_UR}/urdf/ur10_robot.urdf",
        f"{_UR}/srdf/ur5.srdf",
        URParameters(0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
    ),
}


@cache
def share_dir() -> Path:
    """The ``share`` folder of the installed example-robot-data wheel."""
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError as err:
        raise RobotModelError("example-robot-data is not installed; pip install example-robot-data") from err
    for f in dist.files or []:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            path = Path(str(dist.locate_file(f))).resolve()
            return path.parents[4]  # share/example-robot-data/robots/ur_description/urdf/x.urdf
    raise RobotModelError(f"example-robot-data {dist.version} has no ur_description/urdf/ur5_robot.urdf")


def spec(name: str) -> RobotSpec:
    """The :class:`RobotSpec` of a known robot; unknown names list the known ones."""
    key = str(name).lower()
    if key not in ROBOTS:
        raise RobotModelError(f"unknown robot {name!r}; known robots: {', '.join(ROBOTS)}")
    return ROBOTS[key]
