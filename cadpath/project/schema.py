"""The project document's schema (pydantic), version 3.

Version 2 added the segments' tolerances and process angles; version 3 the segments that follow
a B-rep edge of a STEP part (kind "edge") and the projection of targets onto the cell.

Points are in the world frame [m]; poses are 4x4 row lists; quaternions are ``wxyz``. Every model
forbids unknown fields, so a typo is an error with the field's path rather than silently ignored.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Annotated, Any, Final, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from cadpath.limits import LEAD, SPIN, STEP, TILT, TOLERANCE
from cadpath.options import Orientation, Projection, Spacing, ToolX, Units
from cadpath.path.kinds import DOCUMENT_KINDS
from cadpath.robot.models import ROBOTS

FORMAT: Final = "cadpath-project"
VERSION: Final = 3

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Quat = Annotated[list[float], Field(min_length=4, max_length=4)]
Row4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Matrix4 = Annotated[list[Row4], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[^\x00-\x1f]+$")]


def _identity() -> list[list[float]]:
    return np.eye(4).tolist()


def _check_rigid(pose: list[list[float]]) -> list[list[float]]:
    m = np.asarray(pose, dtype=np.float64)
    if not np.all(np.isfinite(m)):
        raise ValueError("must be finite numbers")
    r = m[:3, :3]
    if (
        np.max(np.abs(r.T @ r - np.eye(3))) > 1e-6
        or np.linalg.det(r) < 0
        or np.max(np.abs(m[3] - [0, 0, 0, 1])) > 1e-12
    ):
        raise ValueError("must be a rigid pose: an orthonormal rotation (det +1) and a last row of 0 0 0 1")
    return pose


def _check_finite(values: list[list[float]]) -> list[list[float]]:
    # plain floats: this runs for every point of every segment, where numpy's call costs dominate
    if not all(math.isfinite(x) for row in values for x in row):
        raise ValueError("must be finite numbers")
    return values


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class CellPartDoc(_Model):
    """A mesh of the cell placed in the world."""

    name: Name
    mesh: str = Field(min_length=1, description="mesh file, relative to the project file")
    units: Units = "m"
    pose: Matrix4 = Field(default_factory=_identity, description="T_world_part")
    color: Annotated[list[int], Field(min_length=3, max_length=3)] | None = None

    _rigid = field_validator("pose")(_check_rigid)


class FrameDoc(_Model):
    """A work frame by three points (eq. 1): origin, a point on +x, a point in the +xOy half-plane."""

    name: Name
    points: Annotated[list[Vec3], Field(min_length=3, max_length=3)]

    @field_validator("points")
    @classmethod
    def _frame_rules(cls, points: list[list[float]]) -> list[list[float]]:
        from cadpath.path.frames import frame_from_points

        _check_finite(points)
        frame_from_points(*points)  # raises GeometryError (a ValueError) with the rule broken
        return points


if TYPE_CHECKING:
    RobotModel = str
else:  # the arms cadpath has (cadpath.robot.models.ROBOTS): a new arm is its entry there
    RobotModel = Literal[tuple(ROBOTS)]


class RobotDoc(_Model):
    """The robot model and its placement."""

    model: RobotModel = "ur5"
    base: Matrix4 = Field(default_factory=_identity, description="T_world_base")
    tcp: Matrix4 = Field(default_factory=_identity, description="T_flange_tool")

    _rigid = field_validator("base", "tcp")(_check_rigid)

    @field_validator("tcp")
    @classmethod
    def _tool_size(cls, tcp: list[list[float]]) -> list[list[float]]:
        from cadpath import budget

        offset = math.sqrt(sum(tcp[i][3] ** 2 for i in range(3)))
        if offset > budget.MAX_TCP_OFFSET:
            raise ValueError(
                f"the TCP must lie within {budget.MAX_TCP_OFFSET * 1e3:g} mm of the flange, got {offset * 1e3:.6g} mm"
            )
        return tcp

    @field_validator("base")
    @classmethod
    def _base_in_a_cell(cls, base: list[list[float]]) -> list[list[float]]:
        from cadpath.budget import MAX_BASE_OFFSET

        offset = math.sqrt(sum(base[i][3] ** 2 for i in range(3)))
        if offset > MAX_BASE_OFFSET:
            raise ValueError(f"the base must lie within {MAX_BASE_OFFSET:g} m of the world origin, got {offset:.6g} m")
        return base


if TYPE_CHECKING:
    SegmentKind = str
else:  # the document kinds, from the segment classes (cadpath.path.kinds)
    SegmentKind = Literal[DOCUMENT_KINDS]


_T = TypeVar("_T")


class SegmentDoc(_Model):
    """One path segment; see :mod:`cadpath.path.segments`.

    A segment document is changed by assigning its fields (``seg.step = 0.002``), which validates
    the value; never change its lists in place. What is derived from its content (its JSON, its
    estimated target count) is kept on it (:meth:`memo`) until a field is assigned, so a long
    path's unchanged segments are not dumped or estimated again on every edit.
    """

    kind: SegmentKind
    points: Annotated[list[Vec3], Field(max_length=3)] = Field(
        default_factory=list, description="key points [m]; none for an edge segment"
    )
    normals: Annotated[list[Vec3], Field(min_length=2, max_length=2)] | None = None
    step: float = Field(default=0.005, gt=STEP.low, le=STEP.high, description="k [m]")
    spacing: Spacing = "paper"
    orientations: Annotated[list[Quat], Field(min_length=1, max_length=3)] | None = None
    orientation: Orientation = "slerp"
    tolerance: float | None = Field(
        default=None, gt=TOLERANCE.low, le=TOLERANCE.high, description="largest chord error [m]"
    )
    angle_tolerance_deg: float | None = Field(
        default=None, gt=0.0, le=180.0, description="largest tool turn between neighbouring targets [deg]"
    )
    tool_x: ToolX = "keys"
    lead_deg: float = Field(default=0.0, ge=LEAD.low, le=LEAD.high, description="lean within the plane of travel [deg]")
    tilt_deg: float = Field(default=0.0, ge=TILT.low, le=TILT.high, description="sideways lean [deg]")
    spin_deg: float = Field(default=0.0, ge=SPIN.low, le=SPIN.high, description="turn about the tool axis [deg]")
    projection: Projection = Field(
        default="none",
        description="targets moved onto the cell's surface: along the tool axis, or to the closest point; "
        "the tool axis then follows the surface normal there",
    )
    part: Name | None = Field(default=None, description="edge segments: the STEP part of the cell")
    edge: int | None = Field(default=None, ge=0, description="edge segments: the B-rep edge's index")
    face: int | Literal["bisector"] | None = Field(
        default=None, description="edge segments: the face giving the tool axis, 'bisector', or the planar one"
    )
    reverse: bool = Field(default=False, description="edge segments: run from the edge's end to its start")
    u_range: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        default=None, description="edge segments: a part of the edge, as two curve parameters"
    )

    _finite = field_validator("points", "normals", "orientations")(lambda v: v if v is None else _check_finite(v))
    _memo: dict[str, Any] = PrivateAttr(default_factory=dict)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in SegmentDoc.model_fields:
            # a new dict, not cleared (a copy, ``copy.copy``, shares its original's until it
            # changes), and before the assignment's validation, which checks the new fields whole
            super().__setattr__("_memo", {})
        super().__setattr__(name, value)

    def __eq__(self, other: object) -> bool:  # the fields only: not what is kept in the memo
        if not isinstance(other, BaseModel):
            return NotImplemented
        return type(other) is type(self) and self.__dict__ == other.__dict__

    __hash__ = None  # type: ignore[assignment]

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> SegmentDoc:
        copied = super().model_copy(update=update, deep=deep)
        if update:  # set without assignment: what was kept no longer holds
            copied._memo = {}
        return copied

    def memo(self, what: str, make: Callable[[SegmentDoc], _T]) -> _T:
        """``make(self)``, computed once while the segment's fields stay as they are."""
        return kept([self], what, make)[0]

    def content_key(self) -> str:
        """The segment's JSON (every field): what the targets made from it depend on."""
        return self.memo("json", _json)

    def digest(self) -> bytes:
        """A 16-byte BLAKE2b digest of :meth:`content_key`: long paths' keys joined from it stay short."""
        return self.memo("digest", _digest)

    def reversed(self) -> SegmentDoc:
        """The same segment run from its end to its start (each kind says how: key points,
        orientations and normals in reverse order; an edge segment flips ``reverse``)."""
        from cadpath.path.kinds import SEGMENT_KINDS

        return self.model_copy(update=SEGMENT_KINDS[self.kind].reversed_fields(self))

    @model_validator(mode="after")
    def _consistent(self) -> SegmentDoc:
        from cadpath.path.kinds import SEGMENT_KINDS

        memo = self.__pydantic_private__["_memo"]  # type: ignore[index]
        if memo.get("consistent"):  # a kept instance in a list validated again, its fields as they were
            return self
        problem = SEGMENT_KINDS[self.kind].doc_problem(self)  # each kind has its own rules
        if problem:
            raise ValueError(problem)
        memo["consistent"] = True
        return self


def _json(s: SegmentDoc) -> str:
    return s.model_dump_json()


def _digest(s: SegmentDoc) -> bytes:
    return hashlib.blake2b(s.content_key().encode(), digest_size=16).digest()


def kept(segments: list[SegmentDoc], what: str, make: Callable[[SegmentDoc], _T]) -> list[_T]:
    """``[s.memo(what, make) for s in segments]`` with the memos read in the loop: on a long
    path's segments a method call each would cost more than the lookup."""
    out = []
    for s in segments:
        memo = s.__pydantic_private__["_memo"]  # type: ignore[index]  # not ``s._memo``: 30x faster
        found = memo.get(what)
        if found is None:
            found = memo[what] = make(s)
        out.append(found)
    return out


def content_keys(segments: list[SegmentDoc]) -> list[str]:
    """Each segment's :meth:`SegmentDoc.content_key`, for a long path's segments at once."""
    return kept(segments, "json", _json)


def segments_digest(segments: list[SegmentDoc]) -> str:
    """What a list of segment documents holds, as a short text (from their :meth:`SegmentDoc.digest`)."""
    return hashlib.blake2b(b"".join(kept(segments, "digest", _digest)), digest_size=16).hexdigest()


class PathDoc(_Model):
    """A named path of continuous segments, exported in a work frame."""

    name: Name
    frame: Name | None = Field(default=None, description="work frame the targets are expressed in on export")
    segments: list[SegmentDoc] = Field(default_factory=list)
    tool_rotation: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = Field(
        default=None,
        description="[s [m], angle [deg]] keys of the tool's turn about its own axis, linear in arc length",
    )

    @field_validator("tool_rotation")
    @classmethod
    def _rotation_keys(cls, keys: list[list[float]] | None) -> list[list[float]] | None:
        """Finite, s from 0 up in strictly increasing order (the export interpolates them so),
        angles within +-360 degrees."""
        if keys is None:
            return None
        if not keys:
            raise ValueError("must hold at least one [s, angle] key, or be left out")
        for i, (s, angle) in enumerate(keys):
            if not (math.isfinite(s) and math.isfinite(angle)):
                raise ValueError(f"key {i} must be finite numbers [s m, angle deg], got {[s, angle]!r}")
            if s < 0:
                raise ValueError(f"key {i}: s must be at least 0 m, got {s!r}")
            if abs(angle) > 360.0:
                raise ValueError(f"key {i}: the angle must be within +-360 deg, got {angle!r}")
            if i and s <= keys[i - 1][0]:
                raise ValueError(
                    f"keys must be in strictly increasing s: key {i} has s {s!r} m after {keys[i - 1][0]!r} m"
                )
        return keys

    def reversed(self, length: float) -> PathDoc:
        """The path run the other way: segments in reverse order, each from its end to its start (a
        tool rotation keeps its angles at the same places); ``length``: the path's [m]."""
        rotation = [[length - s, a] for s, a in self.tool_rotation[::-1]] if self.tool_rotation else self.tool_rotation
        return self.model_copy(
            update={"segments": [seg.reversed() for seg in self.segments[::-1]], "tool_rotation": rotation}
        )


class ProgramItemDoc(_Model):
    """One path of the station's program."""

    path: Name
    reversed: bool = Field(default=False, description="run the path from its end to its start")
    link: Literal["auto", "joint", "retract", "plane", "planned"] = Field(
        default="auto", description="how the robot gets to this path (auto: joint, retract, plane, then planned)"
    )


class ProgramDoc(_Model):
    """The station's program: paths in order, home, the retract clearance of the links."""

    items: list[ProgramItemDoc] = Field(default_factory=list)
    home_deg: Annotated[list[float], Field(min_length=6, max_length=6)] | None = Field(
        default=None, description="home joints [deg] the program starts from and returns to"
    )
    clearance: float = Field(default=0.05, ge=0.0, le=1.0, description="retract links: height along the tool axis [m]")
    safe_plane: float | None = Field(
        default=None, ge=-10.0, le=10.0, description="plane links: the cell's safe height [m, world z]"
    )


class ProjectDoc(_Model):
    """The whole project document."""

    format: Literal["cadpath-project"] = FORMAT
    version: Literal[3] = VERSION
    cell: list[CellPartDoc] = Field(default_factory=list)
    frames: list[FrameDoc] = Field(default_factory=list)
    robot: RobotDoc = Field(default_factory=RobotDoc)
    paths: list[PathDoc] = Field(default_factory=list)
    program: ProgramDoc | None = Field(default=None, description="the station's program (cadpath program)")


def reference_problems(doc: ProjectDoc) -> list[str]:
    """Cross-field problems as ``field.path: message`` lines: repeated names, unknown frames."""
    problems = []
    named = {
        "cell": [c.name for c in doc.cell],
        "frames": [f.name for f in doc.frames],
        "paths": [p.name for p in doc.paths],
    }
    for what, names in named.items():
        seen: dict[str, int] = {}
        for i, name in enumerate(names):
            if name in seen:
                problems.append(
                    f"{what}[{i}].name: {name!r} is already used by {what}[{seen[name]}]; names must be unique"
                )
            seen.setdefault(name, i)
    frames = {f.name for f in doc.frames}
    for i, p in enumerate(doc.paths):
        if p.frame is not None and p.frame not in frames:
            known = ", ".join(sorted(frames)) or "none defined"
            problems.append(f"paths[{i}].frame: {p.frame!r} is not a frame of this project ({known})")
    paths = {p.name for p in doc.paths}
    for i, item in enumerate(doc.program.items if doc.program is not None else []):
        if item.path not in paths:
            known = ", ".join(sorted(paths)) or "none defined"
            problems.append(f"program.items[{i}].path: {item.path!r} is not a path of this project ({known})")
    return problems
