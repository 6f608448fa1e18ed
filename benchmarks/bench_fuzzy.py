"""Benchmark: one Fuzzy-PI controller step, cadpath against scikit-fuzzy, and a 10^5-step run.

Run: ``python benchmarks/bench_fuzzy.py``. The peer is scikit-fuzzy's
``ControlSystemSimulation.compute()`` with the same labels and rule base (Table 3) on a sampled
output universe of 601 points; cadpath's ``FuzzyPI.step`` is a plain Python call with the exact
centroid. Both are timed on the same stream of inputs; the outputs are compared.
"""

from __future__ import annotations

import time

import numpy as np

from cadpath.control.contact import simulate
from cadpath.control.fuzzy import LABELS, FuzzyPI, infer, rule_table


def skfuzzy_sim(n: int = 601):  # type: ignore[no-untyped-def]
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    u = np.linspace(-1, 1, n)
    e, de, du = ctrl.Antecedent(u, "e"), ctrl.Antecedent(u, "de"), ctrl.Consequent(u, "du")
    c = np.linspace(-1, 1, 7)
    for var in (e, de, du):
        for k, label in enumerate(LABELS):
            var[label] = fuzz.trimf(u, [max(c[k] - 1 / 3, -1), c[k], min(c[k] + 1 / 3, 1)])
    table = rule_table("paper")
    rules = [ctrl.Rule(e[LABELS[i]] & de[LABELS[j]], du[LABELS[table[j, i]]]) for i in range(7) for j in range(7)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def main() -> None:
    rng = np.random.default_rng(0)
    n_ours, n_peer = 200_000, 200
    f_meas = 10.0 + rng.normal(0, 4.0, n_ours)
    c = FuzzyPI(k_p=0.1, k_i=0.05, k_x=1e-4)
    t0 = time.perf_counter()
    for f in f_meas.tolist():
        c.step(10.0, f)
    ours = (time.perf_counter() - t0) / n_ours

    sim = skfuzzy_sim()
    e_n = np.clip(rng.uniform(-1, 1, n_peer), -1, 1)
    de_n = np.clip(rng.uniform(-1, 1, n_peer), -1, 1)
    outs = []
    t0 = time.perf_counter()
    for a, b in zip(e_n, de_n, strict=True):
        sim.input["e"], sim.input["de"] = a, b
        sim.compute()
        outs.append(sim.output["du"])
    peer = (time.perf_counter() - t0) / n_peer
    diff = float(np.max(np.abs(np.array(outs) - infer(e_n, de_n, "paper"))))

    t0 = time.perf_counter()
    run = simulate(1.0, "fuzzy-pi", steps=100_000)
    t_run = time.perf_counter() - t0

    print(f"cadpath FuzzyPI.step (plain Python, exact centroid): {ours * 1e6:8.2f} us/step over {n_ours:,} steps")
    print(f"scikit-fuzzy ControlSystemSimulation.compute():       {peer * 1e6:8.1f} us/step over {n_peer} steps")
    print(
        f"ratio (scikit-fuzzy / cadpath): {peer / ours:,.0f}x; largest output difference {diff:.1e} (sampled universe)"
    )
    print(f"simulated contact run of {len(run.time):,} control periods with the Fuzzy-PI: {t_run * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
