import numpy as np
import pytest

from cadpath.control.contact import ContactSettings, Gains, compare, metrics_table, simulate, tune
from cadpath.control.fuzzy import ControlError

LENGTH = 0.3733  # the demo seam


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fuzzy_pi_beats_the_uncontrolled_run(seed):
    runs = compare(LENGTH, ContactSettings(seed=seed))
    none, fuzzy = runs["none"].metrics, runs["fuzzy-pi"].metrics
    assert fuzzy["contact_losses"] < none["contact_losses"]
    assert fuzzy["peak_force_n"] < none["peak_force_n"]
    assert fuzzy["rms_error_n"] < none["rms_error_n"]
    assert none["safety_stops"] >= 1 and fuzzy["safety_stops"] == 0
    assert "fuzzy-pi" in metrics_table(runs)


def test_converges_on_a_flat_misaligned_surface():
    flat = ContactSettings(roughness=0.0, noise=0.0, tilt=0.0, offset=-0.0008)
    run = simulate(LENGTH, "fuzzy-pi", flat)
    assert run.force_true[-100:] == pytest.approx(flat.force_setpoint, abs=1e-3)
    assert run.u[-1] == pytest.approx(0.0008, abs=2e-8)  # it found the offset
    tilted = simulate(LENGTH, "fuzzy-pi", ContactSettings(roughness=0.0, noise=0.0))
    assert abs(tilted.force_true[-100:].mean() - 10.0) < 1.0  # a ramp leaves a small, steady lag


def test_uncontrolled_run_stops_for_excessive_force_and_restarts():
    run = simulate(LENGTH, "none", ContactSettings())
    starts = np.flatnonzero(run.stopped[1:] & ~run.stopped[:-1]) + 1
    ends = np.flatnonzero(~run.stopped[1:] & run.stopped[:-1]) + 1
    assert len(starts) >= 1 and len(ends) >= 1 and ends[0] > starts[0]
    assert run.force_true[starts[0] - 1] > run.settings.max_force
    assert run.force_true[ends[0]] < run.settings.restart_force + 1.0


def test_reproducible_from_seed_and_csv():
    a = simulate(LENGTH, "fuzzy-pi", ContactSettings(seed=7))
    b = simulate(LENGTH, "fuzzy-pi", ContactSettings(seed=7))
    c = simulate(LENGTH, "fuzzy-pi", ContactSettings(seed=8))
    np.testing.assert_array_equal(a.force, b.force)
    assert not np.array_equal(a.force, c.force)
    text = a.to_csv()
    rows = [r for r in text.splitlines() if r and not r.startswith("#")]
    assert rows[0].startswith("time_s,discrete_time") and len(rows) == len(a.time) + 1


def test_discrete_time_is_the_target_index():
    s = np.linspace(0, LENGTH, 81)
    run = simulate(LENGTH, "none", target_s=s)
    assert run.discrete_time[0] == 0 and run.discrete_time[-1] == pytest.approx(80)


def test_tuning_lowers_the_cost():
    result = tune(LENGTH, start=Gains(k_p=0.08, k_i=0.06, k_x=6e-6), max_evaluations=25, seeds=(0,))
    assert result.cost < 0.5 * result.start_cost and result.evaluations <= 26


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stiffness": 0}, "stiffness must be a number > 0"),
        ({"noise": -1}, "noise must be a number >= 0"),
        ({"restart_force": 50}, "restart_force"),
    ],
)
def test_bad_settings(kwargs, message):
    with pytest.raises(ControlError, match=message):
        ContactSettings(**kwargs)
    with pytest.raises(ControlError, match="controller must be one of"):
        simulate(LENGTH, "pid")
