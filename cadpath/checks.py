"""Input coercion and validation helpers shared by the public entry points.

Each helper converts once to float64, checks shape and finiteness, and raises
:class:`~cadpath.errors.GeometryError` with a message that names the argument, shows the bad
value and says what is valid.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath import tolerances as tol
from cadpath.errors import GeometryError
from cadpath.options import SPACINGS  # re-exported

FloatArray = NDArray[np.float64]


def float_bits(values: Any) -> NDArray[np.uint64]:
    """A float64 array's bits, one row per leading index: rows equal here are equal to the bit
    (-0.0 and 0.0 differ, as they may in the results of ``arctan2``)."""
    return np.ascontiguousarray(values, dtype=np.float64).view(np.uint64).reshape(len(values), -1)


def _show(value: Any) -> str:
    try:
        text = np.array2string(np.asarray(value), precision=6, threshold=12) if _is_arraylike(value) else repr(value)
    except (TypeError, ValueError):  # a ragged list
        text = repr(value)
    return text if len(text) < 200 else text[:197] + "..."


def check_finite_result(value: Any, name: str) -> Any:
    """``value`` when every number in it is finite; else a :class:`GeometryError`: the inputs were
    finite but too large for the result (an overflow), which is never returned as NaN or inf."""
    if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
        raise GeometryError(f"{name}: the inputs are too large for a finite result (overflow); use metres")
    return value


def _is_arraylike(value: Any) -> bool:
    return isinstance(value, (list, tuple, np.ndarray))


def as_array(value: Any, name: str, shape: tuple[int | None, ...]) -> FloatArray:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` matches any length)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as err:
        raise GeometryError(f"{name} must be numeric with shape {_shape_text(shape)}, got {_show(value)}") from err
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        raise GeometryError(f"{name} must have shape {_shape_text(shape)}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GeometryError(f"{name} must be finite (no NaN or infinity), got {_show(arr)}")
    return arr


def _shape_text(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def as_point(value: Any, name: str) -> FloatArray:
    """A finite point, shape (3,) [m]."""
    return as_array(value, name, (3,))


def to_float_array(value: Any, name: str, what: str = "numbers") -> FloatArray:
    """``value`` as a float64 array, or a :class:`GeometryError` naming it (ragged lists, strings,
    objects and numbers too large for a float are refused)."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as err:
        raise GeometryError(f"{name} must be {what}, got {_show(value)}") from err


def as_points(value: Any, name: str) -> FloatArray:
    """Finite points, shape (N, 3) [m]; a single (3,) point becomes (1, 3)."""
    arr = to_float_array(value, name, "points, shape (N, 3) [m]")
    if arr.ndim == 1:
        return as_array(arr, name, (3,))[None, :]
    return as_array(arr, name, (None, 3))


def as_unit_vector(value: Any, name: str) -> FloatArray:
    """A finite unit vector, shape (3,); its norm must be 1 within ``tol.UNIT_NORMAL``."""
    vec = as_point(value, name)
    norm = float(np.linalg.norm(vec))
    if abs(norm - 1.0) > tol.UNIT_NORMAL:
        raise GeometryError(
            f"{name} must be a unit vector (norm 1 +- {tol.UNIT_NORMAL:g}), got {_show(vec)} with norm {norm:.9g}"
        )
    return vec / norm


def check_step(step: Any) -> float:
    """The discretization step k [m]: a finite number > 0."""
    try:
        k = float(step)
    except (TypeError, ValueError) as err:
        raise GeometryError(f"step must be a number of metres > 0, got {step!r}") from err
    if not np.isfinite(k) or k <= 0.0:
        raise GeometryError(f"step must be a finite number of metres > 0, got {step!r}")
    return k


def check_tolerance(tolerance: Any, name: str = "tolerance") -> float | None:
    """A chord (or angle) tolerance: None, or a finite number > 0."""
    if tolerance is None:
        return None
    try:
        value = float(tolerance)
    except (TypeError, ValueError) as err:
        raise GeometryError(f"{name} must be a number > 0 or None, got {tolerance!r}") from err
    if not np.isfinite(value) or value <= 0.0:
        raise GeometryError(f"{name} must be a finite number > 0 or None, got {tolerance!r}")
    return value


def check_spacing(spacing: Any) -> str:
    """The spacing mode: one of :data:`SPACINGS`."""
    if spacing not in SPACINGS:
        raise GeometryError(f"spacing must be one of {', '.join(repr(s) for s in SPACINGS)}, got {spacing!r}")
    return str(spacing)


def check_count(n_targets: float, what: str) -> int:
    """Refuse a request for more than ``tol.MAX_TARGETS_PER_SEGMENT`` targets."""
    if not n_targets <= tol.MAX_TARGETS_PER_SEGMENT:
        raise GeometryError(
            f"{what} would produce {n_targets:.6g} targets, more than the limit of "
            f"{tol.MAX_TARGETS_PER_SEGMENT:,} per segment; use a larger step"
        )
    return int(n_targets)


def distinct(p: FloatArray, q: FloatArray, names: str) -> float:
    """Distance |q - p| [m], refusing coincident points and points too far apart to measure."""
    dist = float(np.linalg.norm(q - p))
    if not np.isfinite(dist):
        raise GeometryError(
            f"{names} are too far apart to measure ({_show(p)} and {_show(q)}); give coordinates in metres"
        )
    if dist <= tol.COINCIDENT:
        raise GeometryError(
            f"{names} are coincident ({_show(p)} and {_show(q)}); they must be at least {tol.COINCIDENT:g} m apart"
        )
    return dist
