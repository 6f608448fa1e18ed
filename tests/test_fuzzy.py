import csv
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cadpath.control.fuzzy import LABELS, PI, ControlError, FuzzyPI, control_surface, infer, rule_table

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference"
DATA = Path(__file__).resolve().parents[1] / "cadpath" / "data"


def read_csv_table(path):
    rows = list(csv.reader(line for line in path.read_text().splitlines() if line and not line.startswith("#")))
    return {(r[0], c): cell for r in rows[1:] for c, cell in zip(rows[0][1:], r[1:], strict=True)}


@pytest.mark.parametrize(
    ("name", "file"), [("paper", "rule_base_paper_table3.csv"), ("macvicar-whelan", "rule_base_macvicar_whelan.csv")]
)
def test_rule_tables_match_reference_cell_by_cell(name, file):
    ref_path = SHARED / file if (SHARED / file).exists() else DATA / file
    ref = read_csv_table(ref_path)
    table = rule_table(name)
    assert len(ref) == 49
    for (de, e), cell in ref.items():
        assert LABELS[table[LABELS.index(de), LABELS.index(e)]] == cell.upper()


def test_macvicar_whelan_formula_and_symmetry():
    mw = rule_table("macvicar-whelan")
    i, j = np.meshgrid(range(7), range(7))
    np.testing.assert_array_equal(mw, np.clip(i + j - 3, 0, 6))
    np.testing.assert_array_equal(mw + mw[::-1, ::-1], 6)  # odd symmetry: du(-e, -de) = -du(e, de)
    np.testing.assert_array_equal(mw, mw.T)
    g = np.linspace(-1, 1, 25)
    e, de = np.meshgrid(g, g)
    np.testing.assert_allclose(infer(e, de, "macvicar-whelan"), -infer(-e, -de, "macvicar-whelan"), atol=1e-12)


def test_paper_table_properties():
    paper = rule_table("paper")
    assert np.all(paper[:, 3] == 3)  # e = ZR always gives ZR, whatever de
    assert np.all(np.diff(paper, axis=1) >= 0)  # du never falls as e grows
    np.testing.assert_array_equal(paper[3], rule_table("macvicar-whelan")[3])  # de = ZR: the textbook row
    assert paper[6, 0] == 0 and paper[0, 6] == 6  # not the textbook: there PL/NL and NL/PL give ZR
    assert not np.array_equal(paper, rule_table("macvicar-whelan"))


def skfuzzy_system(rules, n):
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    universe = np.linspace(-1, 1, n)
    e, de, du = ctrl.Antecedent(universe, "e"), ctrl.Antecedent(universe, "de"), ctrl.Consequent(universe, "du")
    centres = np.linspace(-1, 1, 7)
    for var in (e, de, du):
        for k, label in enumerate(LABELS):
            a, b, c = centres[k] - 1 / 3, centres[k], centres[k] + 1 / 3
            var[label] = fuzz.trimf(universe, [max(a, -1), b, min(c, 1)])
    du.defuzzify_method = "centroid"
    table = rule_table(rules)
    rule_list = [ctrl.Rule(e[LABELS[i]] & de[LABELS[j]], du[LABELS[table[j, i]]]) for i in range(7) for j in range(7)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rule_list))


@pytest.mark.parametrize("rules", ["paper", "macvicar-whelan"])
def test_exact_centroid_agrees_with_scikit_fuzzy(rules):
    sim = skfuzzy_system(rules, 6 * 400 + 1)  # label vertices on the grid; sampling error ~1e-5
    g = np.linspace(-0.95, 0.95, 9)
    for e in g:
        for de in g:
            sim.input["e"], sim.input["de"] = e, de
            sim.compute()
            assert infer(e, de, rules) == pytest.approx(sim.output["du"], abs=2e-4)


@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_scalar_step_path_equals_vectorised_inference(e, de):
    for method in ("max-min", "sum-product"):
        c = FuzzyPI(method=method)
        assert c.du(e, de) == pytest.approx(infer(e, de, method=method), abs=1e-12)
        assert -1 <= c.du(e, de) <= 1


def test_control_surface_and_clipping():
    _, _, du = control_surface("paper", 13)
    assert du.shape == (13, 13) and abs(du[6, 6]) < 1e-12
    assert infer(5.0, 5.0) == infer(1.0, 1.0) == pytest.approx(1 - 1 / 9)  # PL half-triangle's centroid


def test_saturation_and_anti_windup():
    c = FuzzyPI(k_p=0.1, k_i=0.1, k_x=1e-3, u_min=-0.002, u_max=0.002)
    for _ in range(100):
        u = c.step(50.0, 0.0)  # no contact: keeps pushing
    assert u == 0.002
    us = [c.step(0.0, 50.0) for _ in range(3)]  # now far too much force: must back off at once
    assert us[0] < 0.002 and us[2] < us[1] < us[0]
    p = PI(k_x=1e-3, u_min=-0.002, u_max=0.002)
    for _ in range(100):
        p.step(50.0, 0.0)
    assert p.u == 0.002 and p.step(0.0, 50.0) < 0.002


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"k_p": 0}, "k_p must be a number > 0"),
        ({"u_min": 1, "u_max": 0}, "u_min must be below u_max"),
        ({"rules": "fancy"}, "rules must be one of"),
        ({"method": "max-prod"}, "method must be one of"),
    ],
)
def test_bad_controller_settings(kwargs, message):
    with pytest.raises(ControlError, match=message):
        FuzzyPI(**kwargs)


def test_user_rule_table():
    table = [["nl"] * 7 for _ in range(7)]
    assert -1 < infer(0.3, 0.2, table) < -2 / 3  # only NL fires
    names = [[LABELS[v].lower() for v in row] for row in rule_table("paper")]
    assert infer(0.3, 0.2, names) == infer(0.3, 0.2, "paper")
    with pytest.raises(ControlError, match="must be 7x7"):
        infer(0, 0, [[0, 1], [2, 3]])
