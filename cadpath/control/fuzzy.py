"""Mamdani Fuzzy-PI force control: eqs 23-26 of the paper (section 4) and its Table 3.

Inputs are the force error ``e = f_d - f_e`` (eq. 23) and its change ``de = e_k - e_{k-1}``
(eq. 24), scaled to [-1, 1] and clipped. Seven triangular labels NL NM NS ZR PS PM PL have their
centres at -1, -2/3, ..., 1, neighbours cross at 0.5 and the end labels are half triangles; the
output uses the same labels. A rule ``IF e is E_i AND de is DE_j THEN du is R[j][i]`` fires with
strength min(mu_E, mu_DE) (product as an option); the output set is the max of the clipped output
labels (sum of scaled labels as an option), defuzzified by its centre of area (eq. 26, the second
one) computed exactly, not on a sampled universe: on each interval between two label centres the
aggregated set is ``max(min(a, 1 - t), min(b, t))``, whose area and first moment have closed forms.
The output ``du`` is scaled back and integrated, ``u_k = u_{k-1} + du_k`` (eq. 25).

Scaling factors (the paper's K_P, K_I, K_X, eq. 26's roles): ``k_i`` scales e [1/N], ``k_p``
scales de [1/N] and ``k_x`` scales the normalised output back to a displacement [m].
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.errors import ControlError
from cadpath.options import RULE_BASES

LABELS = ("NL", "NM", "NS", "ZR", "PS", "PM", "PL")
CENTRES = np.linspace(-1.0, 1.0, 7)
_H = 1.0 / 3.0
_THIRD = 1.0 / 3.0
_SIXTH = 1.0 / 6.0
RULE_FILES = dict(zip(RULE_BASES, ("rule_base_paper_table3.csv", "rule_base_macvicar_whelan.csv"), strict=True))
METHODS = ("max-min", "sum-product")


@cache
def rule_table(name: str) -> NDArray[np.int64]:
    """A rule base as a 7x7 array ``R[de_label][e_label]`` of output label indices (NL = 0 ... PL = 6).

    Rows and columns are in label order NL..PL (the CSVs list de from PL down, as Table 3 prints it).
    """
    if name not in RULE_FILES:
        raise ControlError(f"rules must be one of {', '.join(RULE_FILES)} or a 7x7 table, got {name!r}")
    text = resources.files("cadpath.data").joinpath(RULE_FILES[name]).read_text()
    rows = list(csv.reader(line for line in text.splitlines() if line and not line.startswith("#")))
    cols = rows[0][1:]
    table = np.zeros((7, 7), dtype=np.int64)
    for row in rows[1:]:
        j = LABELS.index(row[0].upper())
        for col, cell in zip(cols, row[1:], strict=True):
            table[j, LABELS.index(col.upper())] = LABELS.index(cell.upper())
    table.flags.writeable = False
    return table


def as_rules(rules: Any) -> NDArray[np.int64]:
    """A rule base from a name ("paper", "macvicar-whelan") or a 7x7 table of label indices or names."""
    if isinstance(rules, str):
        return rule_table(rules)
    arr = np.asarray(rules)
    if arr.shape != (7, 7):
        raise ControlError(f"a rule table must be 7x7 (rows de NL..PL, columns e NL..PL), got shape {arr.shape}")
    if arr.dtype.kind in "US":
        arr = np.vectorize(lambda s: LABELS.index(str(s).upper()))(arr)
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() > 6:
        raise ControlError("rule table entries must be label indices 0-6 (NL..PL) or label names")
    return arr


def _memberships(x: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Lower label index (0-5) and the fraction t in [0, 1] towards the next, for x in [-1, 1]."""
    pos = (x + 1.0) * 3.0
    idx = np.minimum(pos.astype(np.int64), 5)
    return idx, pos - idx


def _interval_integrals(
    a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Area and first moment over t in [0, 1] of ``max(min(a, 1 - t), min(b, t))``.

    area = A(g) + A(h) - A(min(g, h)) with g = min(a, 1 - t), h = min(b, t), and likewise for the
    moment; min(g, h) = min(c, t, 1 - t) with c = min(a, b) is symmetric about t = 1/2.
    """
    c = np.minimum(a, b)
    area_g = a - 0.5 * a * a
    area_h = b - 0.5 * b * b
    area_m = np.where(c <= 0.5, c - c * c, 0.25)
    one_a = 1.0 - a
    mom_g = 0.5 * a * one_a * one_a + 1.0 / 6.0 - 0.5 * one_a * one_a + one_a**3 / 3.0
    mom_h = b**3 / 3.0 + 0.5 * b * (1.0 - b * b)
    return area_g + area_h - area_m, mom_g + mom_h - 0.5 * area_m


def output_strengths(
    e: NDArray[np.float64], de: NDArray[np.float64], rules: NDArray[np.int64], method: str
) -> NDArray[np.float64]:
    """Aggregated strength of each output label, shape (M, 7), for normalised inputs (M,)."""
    ie, te = _memberships(e)
    idd, td = _memberships(de)
    mu_e = (1.0 - te, te)
    mu_d = (1.0 - td, td)
    strengths = np.zeros((len(e), 7))
    rows = np.arange(len(e))
    for dj in (0, 1):
        for di in (0, 1):
            out = rules[idd + dj, ie + di]
            w = np.minimum(mu_d[dj], mu_e[di]) if method == "max-min" else mu_d[dj] * mu_e[di]
            if method == "max-min":
                np.maximum.at(strengths, (rows, out), w)
            else:
                np.add.at(strengths, (rows, out), w)
    return strengths


def infer(e: Any, de: Any, rules: Any = "paper", *, method: str = "max-min") -> Any:
    """Normalised Fuzzy-PI inference: ``du`` in [-1, 1] for normalised ``e`` and ``de``.

    Args:
        e, de: scaled error and change of error, scalars or arrays (clipped to [-1, 1]).
        rules: "paper" (Table 3 as printed), "macvicar-whelan", or a 7x7 table (rows de, columns e).
        method: "max-min" (AND = min, clipped labels, max aggregation) or "sum-product" (AND =
            product, scaled labels, sum aggregation).

    Returns:
        ``du`` with the inputs' broadcast shape (a float for scalars).
    """
    if method not in METHODS:
        raise ControlError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if isinstance(e, (float, int)) and isinstance(de, (float, int)) and not isinstance(e, bool):
        # one value: plain floats (the array path costs some 60 microseconds for one)
        if not (math.isfinite(e) and math.isfinite(de)):
            raise ControlError("e and de must be finite")
        table_l = _table_list(rules) if isinstance(rules, str) else as_rules(rules).tolist()
        return _du(float(e), float(de), table_l, method)
    table = as_rules(rules)
    e_arr, de_arr = np.broadcast_arrays(np.asarray(e, dtype=np.float64), np.asarray(de, dtype=np.float64))
    shape = e_arr.shape
    if not (np.all(np.isfinite(e_arr)) and np.all(np.isfinite(de_arr))):
        raise ControlError("e and de must be finite")
    ef = np.clip(e_arr.reshape(-1), -1.0, 1.0)
    df = np.clip(de_arr.reshape(-1), -1.0, 1.0)
    s = output_strengths(ef, df, table, method)
    if method == "sum-product":  # scaled labels, summed: centroid of weighted label centroids
        areas = np.array([_H / 2, _H, _H, _H, _H, _H, _H / 2])
        centroids = CENTRES + np.array([_H / 3, 0, 0, 0, 0, 0, -_H / 3])
        weight = s * areas
        out = weight @ centroids / np.sum(weight, axis=1)
    else:
        area, moment = _interval_integrals(s[:, :-1], s[:, 1:])  # (M, 6)
        total = np.sum(area, axis=1)
        out = np.sum(CENTRES[:-1] * area + _H * moment, axis=1) / total
    out = out.reshape(shape)
    return float(out) if out.ndim == 0 else out


def _du(e_n: float, de_n: float, table: list[list[int]], method: str) -> float:
    """Inference for one pair of inputs in plain floats (clipped here): the scalar path of
    :func:`infer` and :meth:`FuzzyPI.du`, equal to the array path to rounding."""
    e_n = -1.0 if e_n < -1.0 else (1.0 if e_n > 1.0 else e_n)
    de_n = -1.0 if de_n < -1.0 else (1.0 if de_n > 1.0 else de_n)
    pe, pd = (e_n + 1.0) * 3.0, (de_n + 1.0) * 3.0
    ie, idd = min(int(pe), 5), min(int(pd), 5)
    te, td = pe - ie, pd - idd
    row0, row1 = table[idd], table[idd + 1]
    s = [0.0] * 7
    if method == "max-min":
        ue, ud = 1.0 - te, 1.0 - td
        o, w = row0[ie], (ud if ud < ue else ue)
        s[o] = w
        lo = hi = o
        o, w = row0[ie + 1], (ud if ud < te else te)
        if w > s[o]:
            s[o] = w
        lo, hi = (o if o < lo else lo), (o if o > hi else hi)
        o, w = row1[ie], (td if td < ue else ue)
        if w > s[o]:
            s[o] = w
        lo, hi = (o if o < lo else lo), (o if o > hi else hi)
        o, w = row1[ie + 1], (td if td < te else te)
        if w > s[o]:
            s[o] = w
        lo, hi = (o if o < lo else lo), (o if o > hi else hi)
        num = den = 0.0
        for k in range(lo - 1 if lo > 0 else 0, hi + 1 if hi < 6 else 6):  # intervals touching a fired label
            a, b = s[k], s[k + 1]
            c = a if a < b else b
            am = c - c * c if c <= 0.5 else 0.25
            oa = 1.0 - a
            area = a - 0.5 * a * a + b - 0.5 * b * b - am
            mom = (
                0.5 * a * oa * oa
                + _SIXTH
                - 0.5 * oa * oa
                + oa * oa * oa * _THIRD
                + b * b * b * _THIRD
                + 0.5 * b * (1.0 - b * b)
                - 0.5 * am
            )
            num += (k * _THIRD - 1.0) * area + mom * _THIRD
            den += area
        return num / den
    for out, w in (
        (row0[ie], (1 - td) * (1 - te)),
        (row0[ie + 1], (1 - td) * te),
        (row1[ie], td * (1 - te)),
        (row1[ie + 1], td * te),
    ):
        s[out] += w
    num = den = 0.0
    for k in range(7):
        if s[k]:
            area = (_H / 2 if k in (0, 6) else _H) * s[k]
            centre = k / 3.0 - 1.0 + (_H / 3 if k == 0 else (-_H / 3 if k == 6 else 0.0))
            num += area * centre
            den += area
    return num / den


@cache
def _table_list(name: str) -> list[list[int]]:
    return rule_table(name).tolist()


@dataclass
class FuzzyPI:
    """The incremental Fuzzy-PI controller (eqs 23-26) with saturation and anti-windup.

    ``step`` is plain Python on floats (no numpy), for a 250-500 Hz external loop.
    """

    k_p: float = 0.2
    """Scale of the change of error de [1/N]."""
    k_i: float = 0.1
    """Scale of the error e [1/N]."""
    k_x: float = 2e-5
    """Scale of the output du [m]."""
    rules: Any = "paper"
    method: str = "max-min"
    u_min: float = -0.005
    """Smallest correction [m] (a robot's path-correction limit, e.g. -5 mm)."""
    u_max: float = 0.005
    u: float = 0.0
    """The correction u_k [m], the integrator state; clamped, so it never winds up."""
    e_prev: float = 0.0
    _table: list[list[int]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        for name in ("k_p", "k_i", "k_x"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ControlError(f"{name} must be a number > 0, got {value!r}")
        if not self.u_min < self.u_max:
            raise ControlError(f"u_min must be below u_max, got {self.u_min} and {self.u_max}")
        if self.method not in METHODS:
            raise ControlError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        self._table = as_rules(self.rules).tolist()

    def reset(self, u: float = 0.0) -> None:
        self.u, self.e_prev = u, 0.0

    def du(self, e_n: float, de_n: float) -> float:
        """Normalised inference for one pair of clipped inputs (the scalar form of :func:`infer`)."""
        return _du(e_n, de_n, self._table, self.method)

    def step(self, f_desired: float, f_measured: float) -> float:
        """One control period: returns the new correction u_k [m] (eqs 23-26)."""
        e = f_desired - f_measured  # eq. 23
        de = e - self.e_prev  # eq. 24
        self.e_prev = e
        u = self.u + self.k_x * self.du(self.k_i * e, self.k_p * de)  # eq. 25
        self.u = self.u_min if u < self.u_min else (self.u_max if u > self.u_max else u)
        return self.u


@dataclass
class PI:
    """A plain discrete PI with the same scaling: ``du = k_x clip(k_i e + k_p de, -1, 1)`` (eq. 26)."""

    k_p: float = 0.2
    k_i: float = 0.1
    k_x: float = 2e-5
    u_min: float = -0.005
    u_max: float = 0.005
    u: float = 0.0
    e_prev: float = 0.0

    def reset(self, u: float = 0.0) -> None:
        self.u, self.e_prev = u, 0.0

    def step(self, f_desired: float, f_measured: float) -> float:
        e = f_desired - f_measured
        de = e - self.e_prev
        self.e_prev = e
        v = self.k_i * e + self.k_p * de
        v = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
        u = self.u + self.k_x * v
        self.u = self.u_min if u < self.u_min else (self.u_max if u > self.u_max else u)
        return self.u


def control_surface(
    rules: Any = "paper", n: int = 61, *, method: str = "max-min"
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The control surface du(e, de) on an n x n grid over [-1, 1]^2: ``(e, de, du)``, each (n, n)."""
    g = np.linspace(-1.0, 1.0, n)
    e, de = np.meshgrid(g, g)
    return e, de, np.asarray(infer(e, de, rules, method=method))
