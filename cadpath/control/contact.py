"""A seeded simulation of a force-controlled contact run along a path (the paper's section 5).

The real work-piece is the nominal CAD surface moved by a calibration error (an offset and a tilt
along the path) and roughened (a smooth random height of given amplitude and wavelength, like the
paper's wooden piece). The tool is stiff steel: the contact is a spring with damping along the tool
axis. The robot follows the path at a set speed; every control period a force sensor (with noise)
feeds the controller, whose correction u goes through an inner position loop with a lag and a
correction limit. Above a maximum force the run makes a safety stop and restarts further on, once
the force there would be safe (as the paper's uncontrolled run, stopped at 323 and restarted at
344). Everything is along the tool axis (the selection matrix S picks that one axis).
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cadpath.control.fuzzy import PI, ControlError, FuzzyPI
from cadpath.options import CONTROLLERS  # re-exported


@dataclass(frozen=True)
class ContactSettings:
    """The simulated process and cell error (SI units)."""

    force_setpoint: float = 10.0
    """Desired contact force f_d [N]."""
    tolerance: float = 3.0
    """Half-width of the acceptable force band [N]."""
    stiffness: float = 5.0e4
    """Contact stiffness, steel on wood [N/m] (50 N/mm)."""
    damping: float = 40.0
    """Contact damping [N s/m]."""
    offset: float = -0.0006
    """Calibration error: the real surface's offset along its normal [m] (negative: farther away)."""
    tilt: float = 0.006
    """Calibration error: the real surface's slope along the path [rad]."""
    roughness: float = 0.0004
    """Amplitude of the surface irregularity [m]."""
    wavelength: float = 0.025
    """Typical wavelength of the irregularity along the path [m]."""
    noise: float = 0.3
    """Force sensor noise, standard deviation [N]."""
    lag: float = 0.012
    """Time constant of the robot's inner position loop [s]."""
    period: float = 0.004
    """Control period [s] (250 Hz)."""
    speed: float = 0.01
    """Path speed [m/s]."""
    correction_limit: float = 0.005
    """Largest path correction either way [m] (e.g. a robot's +-5 mm)."""
    max_force: float = 45.0
    """Safety stop above this force [N]."""
    restart_force: float = 25.0
    """Restart once the force at the nominal path would be below this [N]."""
    seed: int = 0

    def __post_init__(self) -> None:
        for name in (
            "force_setpoint",
            "stiffness",
            "period",
            "speed",
            "correction_limit",
            "max_force",
            "wavelength",
            "lag",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ControlError(f"{name} must be a number > 0, got {value!r}")
        for name in ("tolerance", "damping", "roughness", "noise", "restart_force"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ControlError(f"{name} must be a number >= 0, got {value!r}")
        if not self.restart_force < self.max_force:
            raise ControlError(f"restart_force ({self.restart_force}) must be below max_force ({self.max_force})")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**63:
            raise ControlError(f"seed must be a whole number from 0 to 2**63 - 1, got {self.seed!r}")


@dataclass(frozen=True)
class Gains:
    """Scaling factors of the PI and Fuzzy-PI controllers (see :class:`~cadpath.control.fuzzy.FuzzyPI`).

    The defaults are what :func:`tune` found for the default :class:`ContactSettings` on the demo
    seam (from k_p 0.08, k_i 0.06, k_x 6e-6: cost 1.21 -> 0.029 in 120 evaluations).
    """

    k_p: float = 0.10
    k_i: float = 0.028
    k_x: float = 2.6e-4
    rules: Any = "paper"
    method: str = "max-min"


def surface_height(s: NDArray[np.float64], settings: ContactSettings) -> NDArray[np.float64]:
    """Real surface height along the nominal normal at arc length s [m] (seeded, smooth)."""
    rng = np.random.default_rng(settings.seed)
    h = settings.offset + settings.tilt * s
    if settings.roughness > 0:
        waves = settings.wavelength * rng.uniform(0.6, 1.6, 6)
        phases = rng.uniform(0, 2 * np.pi, 6)
        weights = rng.uniform(0.5, 1.0, 6)
        rough = sum(w * np.sin(2 * np.pi * s / lam + ph) for w, lam, ph in zip(weights, waves, phases, strict=True))
        rough /= np.sum(weights) / 2.0
        h = h + settings.roughness * rough
    return h


@dataclass(frozen=True, eq=False)
class ContactRun:
    """One simulated run: time series and metrics."""

    controller: str
    time: NDArray[np.float64]
    """[s], shape (M,)."""
    discrete_time: NDArray[np.float64]
    """Target index along the path (the paper's discrete time), shape (M,)."""
    s: NDArray[np.float64]
    """Arc length [m], shape (M,)."""
    force: NDArray[np.float64]
    """Measured force f_e [N] (with noise), shape (M,)."""
    force_true: NDArray[np.float64]
    """Contact force [N], shape (M,)."""
    setpoint: float
    u: NDArray[np.float64]
    """Correction [m], shape (M,)."""
    contact: NDArray[np.bool_]
    stopped: NDArray[np.bool_]
    """In a safety stop (the robot is not running), shape (M,)."""
    settings: ContactSettings
    metrics: dict[str, float] = field(default_factory=dict)

    def to_csv(self) -> str:
        out = io.StringIO()
        out.write(f"# cadpath contact run, controller {self.controller!r}; force setpoint {self.setpoint} N\n")
        out.write("time_s,discrete_time,s_m,f_measured_n,f_contact_n,f_desired_n,u_m,contact,stopped\n")
        for k in range(len(self.time)):
            out.write(
                f"{self.time[k]:.4f},{self.discrete_time[k]:.3f},{self.s[k]:.6f},{self.force[k]:.4f},{self.force_true[k]:.4f},"
                f"{self.setpoint:.3f},{self.u[k]:.7f},{int(self.contact[k])},{int(self.stopped[k])}\n"
            )
        return out.getvalue()


def _metrics(
    run_time: NDArray[np.float64],
    f: NDArray[np.float64],
    contact: NDArray[np.bool_],
    stopped: NDArray[np.bool_],
    s: ContactSettings,
    stops: int,
) -> dict[str, float]:
    running = ~stopped
    first = int(np.argmax(contact)) if contact.any() else len(contact)
    active = running.copy()
    active[:first] = False  # before the first touch the tool is still approaching
    lost = active & ~contact
    starts = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    in_c = active & contact
    err = f[in_c] - s.force_setpoint
    band = np.abs(f - s.force_setpoint) <= s.tolerance
    return {
        "contact_losses": float(len(starts) + (1 if lost.size and lost[0] else 0)),
        "contact_lost_s": float(np.sum(lost) * s.period),
        "peak_force_n": float(np.max(f)) if len(f) else 0.0,
        "rms_error_n": float(np.sqrt(np.mean(err**2))) if err.size else float("inf"),
        "within_band_pct": float(100.0 * np.mean(band[active])) if active.any() else 0.0,
        "safety_stops": float(stops),
    }


def simulate(
    length: float,
    controller: str = "fuzzy-pi",
    settings: ContactSettings | None = None,
    gains: Gains | None = None,
    *,
    target_s: NDArray[np.float64] | None = None,
    steps: int | None = None,
) -> ContactRun:
    """Run the contact simulation along a path of ``length`` [m].

    Args:
        length: path length [m] (a path's ``Targets.s[-1]``).
        controller: "none" (the nominal path), "pi" or "fuzzy-pi".
        settings: the process and the cell error.
        gains: scaling factors for "pi" and "fuzzy-pi".
        target_s: the targets' arc lengths (N,), to report the discrete time as a target index.
        steps: run this many control periods instead of the path length (for benchmarks).

    Returns:
        :class:`ContactRun`, reproducible from ``settings.seed``.
    """
    if controller not in CONTROLLERS:
        raise ControlError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    st = settings or ContactSettings()
    g = gains or Gains()
    if not (np.isfinite(length) and length > 0):
        raise ControlError(f"the path length must be > 0 m, got {length!r}")
    m = int(steps) if steps is not None else int(np.ceil(length / (st.speed * st.period))) + 1
    if m > 5_000_000:
        raise ControlError(f"the run would take {m} control periods; lower the length or raise the speed")
    t: NDArray[np.float64] = np.arange(m, dtype=np.float64) * st.period
    s: NDArray[np.float64] = np.asarray(
        np.minimum(t * st.speed, length) if steps is None else t * st.speed, dtype=np.float64
    )
    h = surface_height(s, st)
    noise = np.random.default_rng(st.seed + 1_000_003).normal(0.0, st.noise, m) if st.noise > 0 else np.zeros(m)
    ctrl: Any = None
    if controller == "fuzzy-pi":
        ctrl = FuzzyPI(g.k_p, g.k_i, g.k_x, g.rules, g.method, -st.correction_limit, st.correction_limit)
    elif controller == "pi":
        ctrl = PI(g.k_p, g.k_i, g.k_x, -st.correction_limit, st.correction_limit)
    # the loop runs on plain Python floats and lists (a numpy scalar would spread through it and
    # double its cost); alpha is numpy's exp as a float, so the trace is the same to the bit
    preload = float(st.force_setpoint) / float(st.stiffness)  # the nominal path presses f_d into a perfect surface
    alpha = float(1.0 - np.exp(-st.period / st.lag))
    k, c, fd, dt = float(st.stiffness), float(st.damping), float(st.force_setpoint), float(st.period)
    f_max, restart = float(st.max_force), float(st.restart_force)
    f_true_l = [0.0] * m
    f_meas_l = [0.0] * m
    u_log_l = [0.0] * m
    stopped_l = [False] * m
    x = preload
    u = 0.0
    hl = h.tolist()
    nl = noise.tolist()
    delta_prev = x + hl[0]
    in_stop = False
    stops = 0
    step = ctrl.step if ctrl is not None else None
    for i in range(m):
        if in_stop:
            stopped_l[i] = True
            if k * (preload + hl[i]) < restart:  # safe here: restart
                in_stop = False
                x, u = preload, 0.0
                if ctrl is not None:
                    ctrl.reset(0.0)
                delta_prev = x + hl[i]
            continue
        x += alpha * (preload + u - x)
        delta = x + hl[i]
        f = k * delta + c * (delta - delta_prev) / dt if delta > 0 else 0.0
        f = f if f > 0.0 else 0.0
        delta_prev = delta
        f_true_l[i] = f
        fm = f + nl[i]
        f_meas_l[i] = fm
        if f > f_max:  # safety stop: the robot halts, the tool is backed off
            in_stop = True
            stops += 1
            u_log_l[i] = u
            continue
        if step is not None:
            u = step(fd, fm)
        u_log_l[i] = u
    f_true = np.array(f_true_l)
    f_meas = np.array(f_meas_l)
    u_log = np.array(u_log_l)
    stopped = np.array(stopped_l, dtype=bool)
    contact = f_true > 0.0
    idx = (
        np.interp(s, target_s, np.arange(len(target_s)))
        if target_s is not None and len(target_s) > 1
        else s / max(length, 1e-12)
    )
    run = ContactRun(controller, t, idx, s, f_meas, f_true, fd, u_log, contact, stopped, st)
    object.__setattr__(run, "metrics", _metrics(t, f_true, contact, stopped, st, stops))
    return run


def compare(
    length: float, settings: ContactSettings | None = None, gains: Gains | None = None, *, target_s: Any = None
) -> dict[str, ContactRun]:
    """The same cell and path with every controller: ``{"none": run, "pi": run, "fuzzy-pi": run}``."""
    return {name: simulate(length, name, settings, gains, target_s=target_s) for name in CONTROLLERS}


def metrics_table(runs: dict[str, ContactRun]) -> str:
    """A fixed-width table of the runs' metrics."""
    head = f"{'controller':<10}{'losses':>8}{'lost s':>9}{'peak N':>9}{'RMS err N':>11}{'in band %':>11}{'stops':>7}"
    lines = [head, "-" * len(head)]
    for name, run in runs.items():
        mt = run.metrics
        lines.append(
            f"{name:<10}{mt['contact_losses']:>8.0f}{mt['contact_lost_s']:>9.2f}{mt['peak_force_n']:>9.1f}"
            f"{mt['rms_error_n']:>11.2f}{mt['within_band_pct']:>11.1f}{mt['safety_stops']:>7.0f}"
        )
    return "\n".join(lines)


def cost(run: ContactRun) -> float:
    """The tuning cost: RMS force error over f_d, plus time out of contact (x2 per s of run),
    force above the band (over f_d) and safety stops (x5 each)."""
    mt = run.metrics
    duration = run.time[-1] if len(run.time) > 1 else 1.0
    over = max(0.0, mt["peak_force_n"] - run.setpoint - run.settings.tolerance) / run.setpoint
    return (
        mt["rms_error_n"] / run.setpoint + 2.0 * mt["contact_lost_s"] / duration + 0.5 * over + 5.0 * mt["safety_stops"]
    )


@dataclass(frozen=True)
class TuneResult:
    gains: Gains
    cost: float
    start_cost: float
    evaluations: int


def tune(
    length: float,
    settings: ContactSettings | None = None,
    start: Gains | None = None,
    *,
    controller: str = "fuzzy-pi",
    max_evaluations: int = 80,
    seeds: tuple[int, ...] = (0, 1),
    progress: Callable[[int, int, float], None] | None = None,
) -> TuneResult:
    """Search the scaling factors (Nelder-Mead on their logarithms) that minimise :func:`cost`,
    averaged over seeded surfaces; the paper tuned them by trial and error.

    At most ``max_evaluations`` cost evaluations (1 to 10,000); ``progress(done, most, best cost)``
    is called after each.
    """
    from scipy.optimize import minimize

    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) or not 1 <= max_evaluations <= 10_000:
        raise ControlError(f"max_evaluations must be a whole number from 1 to 10000, got {max_evaluations!r}")
    st = settings or ContactSettings()
    g0 = start or Gains()
    done = [0, math.inf]

    def total(logs: NDArray[np.float64]) -> float:
        g = replace(g0, k_p=float(np.exp(logs[0])), k_i=float(np.exp(logs[1])), k_x=float(np.exp(logs[2])))
        value = float(np.mean([cost(simulate(length, controller, replace(st, seed=sd), g)) for sd in seeds]))
        done[0] += 1
        done[1] = min(done[1], value)
        if progress is not None:
            progress(int(done[0]), max_evaluations + 1, float(done[1]))
        return value

    x0 = np.log([g0.k_p, g0.k_i, g0.k_x])
    c0 = total(x0)
    res = minimize(total, x0, method="Nelder-Mead", options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-4})
    best = replace(g0, k_p=float(np.exp(res.x[0])), k_i=float(np.exp(res.x[1])), k_x=float(np.exp(res.x[2])))
    return TuneResult(best, float(res.fun), c0, int(res.nfev))
