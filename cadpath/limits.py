"""Every range a user's value must lie in, defined once with its unit: the document's schema, the
library's checks, the studio's state and its fields read them here, and every refusal says the
same thing ("step k must be more than 0 and at most 10000 mm, got 0 mm").

Values are SI (m, rad stay deg where the document keeps deg); ``scale`` turns them into the unit
the user reads (1000 for mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Limit:
    """A closed range ``[low, high]`` (``low`` excluded when ``low_open``) of one setting."""

    name: str
    low: float
    high: float
    unit: str
    scale: float = 1.0
    low_open: bool = False
    low_note: str = ""
    """What the low end means, said after it ("0 (none)")."""

    def shown(self, value: float) -> str:
        return f"{value * self.scale:g}"

    @property
    def rule(self) -> str:
        """ "more than 0 and at most 10000 mm", "within +-90 deg", "between 0 and 1000 mm"."""
        lo, hi, unit = self.shown(self.low), self.shown(self.high), self.unit
        if self.low == -self.high and not self.low_open:
            return f"within +-{hi} {unit}"
        if self.low_open:
            return f"more than {lo} and at most {hi} {unit}"
        note = f" {self.low_note}" if self.low_note else ""
        return f"between {lo}{note} and {hi} {unit}"

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        return above and value <= self.high

    def message(self, value: Any) -> str:
        try:
            got = f"{self.shown(float(value))} {self.unit}"
        except (TypeError, ValueError, OverflowError):
            got = repr(value)
        return f"{self.name} must be {self.rule}, got {got}"

    def check(self, value: Any, error: type[Exception] = ValueError) -> float:
        """``value`` as a float inside the range, else ``error`` with :meth:`message`."""
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            raise error(self.message(value)) from None
        if isinstance(value, bool) or not self.contains(number):
            raise error(self.message(value))
        return number

    def bounds(self) -> dict[str, float]:
        """The pydantic ``Field`` bounds of the range (``gt``/``ge``, ``le``)."""
        return {"gt" if self.low_open else "ge": self.low, "le": self.high}


#: The step k of the discretization [m].
STEP = Limit("step k", 0.0, 10.0, "mm", 1e3, low_open=True)
#: The largest chord error a segment may have [m]; 0 in the studio means none.
TOLERANCE = Limit("chord tolerance", 0.0, 1.0, "mm", 1e3, low_note="(none)")
#: The process angles [deg].
LEAD = Limit("lead", -90.0, 90.0, "deg")
TILT = Limit("tilt", -90.0, 90.0, "deg")
SPIN = Limit("spin", -180.0, 180.0, "deg")
PROCESS_ANGLES = {"lead_deg": LEAD, "tilt_deg": TILT, "spin_deg": SPIN}
#: The approach and retract distance along the tool axis [m].
APPROACH = Limit("approach distance", 0.0, 1.0, "mm", 1e3)
#: The TCP's distance along the flange's z [m].
TCP_LENGTH = Limit("the TCP length", 0.0, 2.0, "mm", 1e3)
#: The robot base's yaw [deg].
BASE_YAW = Limit("the base yaw", -360.0, 360.0, "deg")
#: The tool's payload [kg].
PAYLOAD = Limit("payload", 0.0, 100.0, "kg")

__all__ = [
    "APPROACH",
    "BASE_YAW",
    "LEAD",
    "PAYLOAD",
    "PROCESS_ANGLES",
    "SPIN",
    "STEP",
    "TCP_LENGTH",
    "TILT",
    "TOLERANCE",
    "Limit",
]
