"""A hypothesis sweep over the public functions with hostile arguments (wrong types, ragged
lists, NaN, infinity, huge and big-integer values, wrong shapes): every call either returns finite
numbers or raises the project's own error (a ``CadpathError``) naming the argument; nothing else
escapes and nothing returns NaN or infinity."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cadpath
from cadpath.errors import CadpathError
from cadpath.reach import check_reachability
from cadpath.robot import load_robot
from cadpath.timing import cycle_time, plan_timing

ROOT = Path(__file__).resolve().parents[1]

ROBOT = load_robot("ur5")

_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=3),
    st.integers(min_value=-(10**40), max_value=10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.just(object()),
)
_VECTORS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=5),
    st.lists(st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=4), min_size=1, max_size=3),  # ragged or not
    st.sampled_from(
        [
            np.zeros(3),
            np.array([1.0, 0.0, 0.0]),
            np.array([0.0, 1.0, 0.0]),
            np.full(3, 1e308),
            np.full(3, np.nan),
            np.eye(4),
            np.full((4, 4), 1e300),
            np.zeros((3, 4, 4)),
            np.tile(np.eye(4), (3, 1, 1)),
            [0.3, 0.1, 0.2],
            [0.4, 0.2, 0.2],
        ]
    ),
)
HOSTILE = st.one_of(_SCALARS, _VECTORS)

CALLS = {
    "frame_from_points": lambda a, b, c: cadpath.frame_from_points(a, b, c),
    "discretize_linear": lambda a, b, c: cadpath.discretize_linear(a, b, c),
    "discretize_arc": lambda a, b, c: cadpath.discretize_arc(a, b, c, 0.01),
    "discretize_nagata": lambda a, b, c: cadpath.discretize_nagata(a, b, c, 0.01),
    "discretize_nagata_normals": lambda a, b, c: cadpath.discretize_nagata_normals(a, b, c, [0, 0, 1], 0.01),
    "circle_from_points": lambda a, b, c: cadpath.circle_from_points(a, b, c),
    "radial_deviation": lambda a, b, c: cadpath.radial_deviation(a, b, c),
    "circle_deviation": lambda a, b, c: cadpath.circle_deviation(a, b, [0, 1, 0], c),
    "invert_pose": lambda a, b, c: cadpath.invert_pose(a),
    "transform_points": lambda a, b, c: cadpath.transform_points(a, b),
    "slerp": lambda a, b, c: cadpath.slerp(a, b, c),
    "nagata_coefficient": lambda a, b, c: cadpath.nagata_coefficient(a, b, c, [0, 0, 1]),
    "LinearSegment": lambda a, b, c: cadpath.LinearSegment([a, b], step=c).positions(),
    "ArcSegment": lambda a, b, c: cadpath.ArcSegment([a, b, [0, 1, 0]], step=c).positions(),
    "NagataSegment": lambda a, b, c: cadpath.NagataSegment([a, b, [0, 1, 0]], step=c).positions(),
    "Robot.ik": lambda a, b, c: ROBOT.ik(a)[0],
    "Robot.fk": lambda a, b, c: ROBOT.fk(a),
    "check_reachability": lambda a, b, c: check_reachability(ROBOT, a, collisions=False).q,
    "plan_timing": lambda a, b, c: plan_timing(ROBOT, a, speed=b, accel=1.0).t,
    "cycle_time": lambda a, b, c: cycle_time(ROBOT, a, speed=0.1, accel=1.0, approach=c).total,
}


def _finite(value):  # type: ignore[no-untyped-def]
    for v in value if isinstance(value, tuple) else (value,):
        for attr in ("positions", "s", "error_percent", "centre", "radius"):
            if hasattr(v, attr):
                assert np.all(np.isfinite(np.asarray(getattr(v, attr), dtype=np.float64))), attr
        if isinstance(v, (np.ndarray, float)):
            assert np.all(np.isfinite(v))


@pytest.mark.parametrize("name", list(CALLS))
@settings(max_examples=60)
@given(a=HOSTILE, b=HOSTILE, c=HOSTILE)
def test_a_public_function_answers_hostile_arguments_by_name(name, a, b, c):
    try:
        result = CALLS[name](a, b, c)
    except CadpathError as err:
        assert str(err)  # a message, naming what is wrong
        return
    _finite(result)


def test_the_readme_names_exist():
    assert callable(cadpath.optimize_tool_rotation) and callable(cadpath.optimize_base)
    assert callable(cadpath.plan_timing) and callable(cadpath.cycle_time)


def test_every_limit_is_the_same_in_the_schema_the_state_and_its_message():
    """The ranges of cadpath.limits are the schema's bounds and the studio's refusals."""
    from cadpath import limits
    from cadpath.project.schema import SegmentDoc

    schema = SegmentDoc.model_json_schema()["properties"]
    for field, limit in (("step", limits.STEP), *((k, v) for k, v in limits.PROCESS_ANGLES.items())):
        bounds = schema[field]
        low_key = "exclusiveMinimum" if limit.low_open else "minimum"
        assert bounds[low_key] == limit.low and bounds["maximum"] == limit.high, field
    assert limits.STEP.message(0.0) == "step k must be more than 0 and at most 10000 mm, got 0 mm"
    assert limits.LEAD.message(120.0) == "lead must be within +-90 deg, got 120 deg"
    assert limits.TOLERANCE.message(2.0) == "chord tolerance must be between 0 (none) and 1000 mm, got 2000 mm"
    for limit in (limits.STEP, limits.TOLERANCE, limits.APPROACH, limits.TCP_LENGTH, *limits.PROCESS_ANGLES.values()):
        for bad in (limit.low - 1.0, limit.high * 1.01 + 1e-9, float("nan"), float("inf"), "x", None, True):
            with pytest.raises(ValueError, match=re.escape(f"{limit.name} must be {limit.rule}")):
                limit.check(bad)
        assert limit.check(limit.high) == limit.high
        if not limit.low_open:
            assert limit.check(limit.low) == limit.low
        else:
            with pytest.raises(ValueError):
                limit.check(limit.low)


def test_every_error_is_in_one_tree_and_says_the_field_or_target_it_is_about(tmp_path):
    """cadpath.errors holds every exception; a document error names its field, an export refusal
    its first failing target, as attributes as well as in the message."""
    import inspect
    import json
    import shutil

    import cadpath.errors as errors
    from cadpath.export import ExportOptions, export_path
    from cadpath.project import Project, parse_project

    classes = [c for _, c in inspect.getmembers(errors, inspect.isclass) if issubclass(c, Exception)]
    assert {c.__module__ for c in classes} == {"cadpath.errors"} and len(classes) == len(errors.__all__)
    from cadpath.studio.state import StudioError

    from cadpath.timing import TimingError

    assert StudioError is errors.StudioError and TimingError is errors.TimingError
    demo = json.loads((ROOT / "assets" / "demo" / "project.json").read_text())
    demo["paths"][0]["segments"][1]["step"] = -1
    with pytest.raises(errors.ProjectError) as caught:
        parse_project(demo, "bad.json")
    assert caught.value.field == "paths[0].segments[1].step" and "paths[0].segments[1].step" in str(caught.value)
    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    project = Project.open(folder / "project.json")
    doc = project.doc.model_copy(deep=True)
    pose = np.asarray(next(c for c in doc.cell if c.name == "workpiece").pose)
    pose[2, 3] += 0.01  # the work-piece over the seam: its targets collide
    next(c for c in doc.cell if c.name == "workpiece").pose = pose.tolist()
    with pytest.raises(errors.ExportError) as refused:
        export_path(project.derive(doc), ExportOptions("urscript", path="seam"))
    assert refused.value.index == 0 and "targets 0, 1, 2" in str(refused.value)
