"""The kinematics seam: what every kinematic structure (the UR's, the OPW arms') gives the rest of
the library, and the conventions they share.

A structure solves all eight closed-form branches of flange poses, names its singularities with
their measures, says which branch is which configuration, and explains a pose it cannot reach.
Reachability, optimisation, timing and export read these through :class:`Kinematics` and never
a structure's own formulas.

Branches are numbered ``b = 4 * shoulder + 2 * wrist + elbow`` on every structure, each bit 0 for
the "+" choice and 1 for the "-" one (:func:`branch_signs`), so the wrist-flip pairs are the same
(bit 1) everywhere.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from cadpath.checks import FloatArray

#: The singularities every structure measures, in the order of :meth:`Kinematics.singularity_measures`.
SINGULARITIES = ("wrist", "elbow", "shoulder")


def branch_signs(branch: int) -> tuple[int, int, int]:
    """(shoulder, wrist, elbow) signs, each +1 or -1, of a branch index 0-7."""
    return (1 - 2 * ((branch >> 2) & 1), 1 - 2 * ((branch >> 1) & 1), 1 - 2 * (branch & 1))


def branch_index(shoulder: int, wrist: int, elbow: int) -> int:
    """Inverse of :func:`branch_signs`."""
    return 4 * (shoulder < 0) + 2 * (wrist < 0) + (elbow < 0)


def wrap(angle: FloatArray) -> FloatArray:
    """Angles wrapped to (-pi, pi]."""
    return np.pi - np.remainder(np.pi - angle, 2.0 * np.pi)


class Kinematics(Protocol):
    """A kinematic structure with its parameters (one arm's), in the model's joint angles."""

    structure: str
    """"ur" or "opw"."""
    base_in_model: FloatArray
    """The frame the closed form works in, in the model's ``base_link``, shape (4, 4)."""

    def solve(
        self, rot: FloatArray, pos: FloatArray, hint: FloatArray | None = None
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """All branches of flange poses (``rot`` (N, 3, 3), ``pos`` (N, 3) [m], in
        :attr:`base_in_model`): ``(q (6, 8, N) [rad], solved (8, N))``; at a wrist singularity
        the free joint takes ``hint`` (N,) [rad] (the neighbouring target's), 0 without one."""
        ...

    def singularity_measures(self, q: FloatArray) -> FloatArray:
        """The wrist, elbow and shoulder measures of configurations (..., 6), shape (3, ...):
        0 at the singularity (wrist and elbow: a sine; shoulder: a distance [m])."""
        ...

    def manipulability(self, q: FloatArray) -> FloatArray:
        """Yoshikawa's measure ``|det J|`` for configurations (..., 6)."""
        ...

    def explain(self, rot: FloatArray, pos: FloatArray) -> str:
        """Why no branch reaches one flange pose (``rot`` (3, 3), ``pos`` (3,) [m])."""
        ...


def singularity_ratios(kinematics: Any, q: FloatArray, options: Any) -> FloatArray:
    """Each measure over its threshold in ``options`` (a :class:`~cadpath.reach.ReachOptions`),
    shape (3, ...): below 1 counts as singular."""
    # joint-major in memory (a view of the same shape): every measure reads whole joints, and
    # strided columns cost it more than twice the time
    m = kinematics.singularity_measures(np.moveaxis(np.ascontiguousarray(np.moveaxis(q, -1, 0)), 0, -1))
    limits = np.array([options.wrist_singular, options.elbow_singular, options.shoulder_singular])
    return np.abs(m) / limits.reshape((3,) + (1,) * (m.ndim - 1))


__all__ = ["SINGULARITIES", "Kinematics", "branch_index", "branch_signs", "singularity_ratios", "wrap"]
