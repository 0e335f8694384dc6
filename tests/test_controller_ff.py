"""snpi-rbf-ff: the SNPI-RBF plus a feedforward of the real-time model's DM load.

Unit checks of the feedforward on the step, then the closed-loop targets: speed error
within 1 % over the whole drive cycle (first launch included) and no comparison figure
more than 10 % worse than the SNPI-RBF's in any of the three scenarios."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from conftest import scenario_run
from dynogen import registry
from dynogen.config import load_config
from dynogen.controller import ControllerRunner, snpi_rbf, snpi_rbf_ff
from dynogen.controller.input_guard import STATUS_INPUT_FAULT, STATUS_SATURATED
from dynogen.model import params_in
from dynogen.ops import FLOAT64 as F
from dynogen.scenarios.definitions import build_scenario
from dynogen.scenarios.metrics import FIRST_LAUNCH_END, TARGETS
from dynogen.scenarios.simulate import simulate

CFG = load_config()
P = params_in(snpi_rbf_ff.params_from_config(CFG), F)
MODEL = registry.get("snpi-rbf-ff")

#: the figures of comparison.md (`metrics.comparison_table`) the 10 % rule applies to
COMPARED = ("speed_error_max_pct", "speed_error_rms_pct", "load_error_rms_nm",
            "load_error_max_nm", "load_error_vs_model_rms_nm", "load_ripple_pp_nm",
            "work_error_pct")


def _inputs(omega_ref, omega_meas, domega_ref=0.0, fx_max=2000.0, load_model=0.0, enable=1.0):
    return {"omega_ref": omega_ref, "domega_ref": domega_ref, "omega_meas": omega_meas,
            "fx_max": fx_max, "load_model": load_model, "enable": enable}


def _base(inputs):
    return {k: v for k, v in inputs.items() if k != "load_model"}


def _base_state(s):
    return {k: v for k, v in s.items() if k != "load_ff"}


# ---------------------------------------------------------------- the model and its step
def test_registered_as_a_speed_controller_with_one_more_input():
    assert MODEL in registry.speed_controllers()
    assert MODEL.c_prefix == "dynogen_snpi_ff" and MODEL.step is snpi_rbf_ff.step
    names = [s.name for s in MODEL.inputs]
    assert names == [s.name for s in snpi_rbf.MODEL.inputs] + ["load_model"]
    load = MODEL.inputs[-1]
    assert load.unit == "N*m" and load.range == ("-load_model_limit", "load_model_limit")
    # the paper's controller itself neither takes the load nor keeps the feedforward
    assert "load_model" not in [s.name for s in snpi_rbf.MODEL.inputs]
    assert "load_ff" not in [s.name for s in snpi_rbf.MODEL.state_signals(P)]
    assert [s.name for s in MODEL.state_signals(P)] == \
        [s.name for s in snpi_rbf.MODEL.state_signals(P)] + ["load_ff"]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-300.0, 1100.0), st.floats(-20.0, 20.0),
                          st.floats(0.0, 5000.0)), min_size=5, max_size=40))
def test_without_a_load_to_feed_forward_it_is_the_snpi_rbf(seq):
    """load_model = 0 and domega_ref = 0: the feedforward is 0 and every command, gain and
    state equals the SNPI-RBF's (the variant reuses its step)."""
    s_ff, s = snpi_rbf_ff.initial_state(P, F), snpi_rbf.initial_state(P, F)
    for omega, err, fx in seq:
        inputs = _inputs(omega + err, omega, 0.0, fx, 0.0)
        s_ff, out_ff = snpi_rbf_ff.step(s_ff, inputs, P, F)
        s, out = snpi_rbf.step(s, _base(inputs), P, F)
        assert s_ff["load_ff"] == 0.0
        assert _base_state(s_ff) == s
        assert out_ff == out


def test_the_feedforward_is_the_lagged_model_load_with_the_dyno_inertia():
    """At zero speed error the command differs from the SNPI-RBF's by u_ff, which follows
    k_ff (Jd domega_ref - load_model) through the first-order lag."""
    load, domega = 30.0, 150.0
    target = P["load_ff_gain"] * (P["dyno_inertia"] * domega - load)
    a = P["load_ff_smoothing"]
    assert 0.0 < a < 1.0
    s_ff, s = snpi_rbf_ff.initial_state(P, F), snpi_rbf.initial_state(P, F)
    for k in range(1, 41):
        inputs = _inputs(100.0, 100.0, domega, 3000.0, load)
        s_ff, out_ff = snpi_rbf_ff.step(s_ff, inputs, P, F)
        s, out = snpi_rbf.step(s, _base(inputs), P, F)
        expected = target * (1.0 - (1.0 - a) ** k)
        assert math.isclose(out_ff["torque_cmd"] - out["torque_cmd"], expected,
                            rel_tol=1e-9, abs_tol=1e-12), k
    assert math.isclose(s_ff["load_ff"], target, rel_tol=1e-3)
    assert target < 0.0       # a resisting load brakes the dyno: torque_cmd = -load


def test_the_feedforward_stays_inside_the_band_and_winds_nothing_up():
    """A load beyond what the tyre transmits: the command is clamped to (32) and, the
    error pushing outwards, the integral is held (the decision includes u_ff)."""
    fx = 500.0                          # F_x,max R_w / G = 25 N*m, the load is 80 N*m
    inputs = _inputs(50.0, 50.2, 0.0, fx, 80.0)
    s = snpi_rbf_ff.initial_state(P, F)
    for _ in range(30):                 # until the lagged feedforward saturates the command
        s, out = snpi_rbf_ff.step(s, inputs, P, F)
    xi0 = s["xi"]
    for _ in range(60):
        s, out = snpi_rbf_ff.step(s, inputs, P, F)
        assert math.isclose(out["torque_cmd"], -fx * P["adhesion_lever"], rel_tol=1e-12)
        assert int(out["status"]) & STATUS_SATURATED
        # the PI part alone (|Kp e| <= 50 * 0.2) lies inside the band: only the whole
        # command, feedforward included, saturates
        assert abs(out["kp"] * 0.2) < fx * P["adhesion_lever"]
    assert s["xi"] == xi0


def test_a_bad_load_input_gives_zero_torque_and_holds_the_state():
    s = snpi_rbf_ff.initial_state(P, F)
    for _ in range(30):
        s, _ = snpi_rbf_ff.step(s, _inputs(50.0, 49.8, 10.0, 2000.0, 12.0), P, F)
    assert s["load_ff"] != 0.0
    limit = P["load_model_limit"]
    for bad in (math.nan, math.inf, -math.inf, math.nextafter(limit, math.inf), -2.0 * limit):
        s1, out = snpi_rbf_ff.step(s, _inputs(50.0, 49.8, 10.0, 2000.0, bad), P, F)
        assert out["torque_cmd"] == 0.0 and int(out["status"]) & STATUS_INPUT_FAULT, bad
        assert s1 == s, bad
    s1, out = snpi_rbf_ff.step(s, _inputs(50.0, 49.8, 10.0, 2000.0, limit), P, F)
    assert not int(out["status"]) & STATUS_INPUT_FAULT


def test_the_runner_needs_the_load():
    run = ControllerRunner("snpi-rbf-ff", CFG)
    with pytest.raises(KeyError, match="load_model"):
        run.step(omega_ref=50.0, domega_ref=0.0, omega_meas=50.0, fx_max=2000.0)
    out = run.step(omega_ref=50.0, domega_ref=0.0, omega_meas=50.0, fx_max=2000.0,
                   load_model=10.0)
    assert out["torque_cmd"] < 0.0


# ---------------------------------------------------------------- closed loop
def _speed_error_pct(trace, window):
    """Max |omega_dm - omega_ref| over `window`, % of the largest reference (both sides),
    as metrics.speed_error_max_pct."""
    worst = 0.0
    for side in ("l", "r"):
        ref = trace[f"omega_ref_{side}"]
        err = np.abs(trace[f"omega_dm_{side}"] - ref)
        worst = max(worst, 100.0 * float(np.max(err[window])) / float(np.max(np.abs(ref))))
    return worst


def test_speed_error_within_one_percent_over_the_whole_drive_cycle():
    trace, m = scenario_run("drive-cycle", "snpi-rbf-ff")
    assert m["finite"]
    assert m["speed_error_max_pct"] <= TARGETS["speed_error_max_pct"]
    assert _speed_error_pct(trace, trace["t"] >= 0.5) <= TARGETS["speed_error_max_pct"]
    # the dyno's own speed, from t = 1 s, in % of max(1 rad/s, the largest reference)
    later = trace["t"] >= 1.0
    for side in ("l", "r"):
        ref = trace[f"omega_ref_{side}"]
        err = np.abs(trace[f"omega_dyno_{side}"] - ref)[later]
        assert 100.0 * np.max(err) / max(1.0, np.max(np.abs(ref[later]))) \
            <= TARGETS["speed_error_max_pct"], side
    for key in ("load_error_rms_nm", "work_error_pct"):
        assert m[key] <= TARGETS[key], key


def test_the_feedforward_takes_the_first_launch_inside_one_percent():
    """The first launch with Table III's initial gains: the SNPI-RBF alone misses 1 %;
    with the feedforward it is within it; fed load_model = 0 instead of the model's load
    (only the dyno inertia left), the feedforward does not get there."""
    launch = lambda trace: (trace["t"] >= 0.5) & (trace["t"] <= FIRST_LAUNCH_END)
    ff, _ = scenario_run("drive-cycle", "snpi-rbf-ff")
    plain, _ = scenario_run("drive-cycle", "snpi-rbf")
    e_ff, e_plain = _speed_error_pct(ff, launch(ff)), _speed_error_pct(plain, launch(plain))
    assert e_ff <= TARGETS["speed_error_max_pct"] < e_plain

    class WithoutLoad:
        def __init__(self):
            self.run = ControllerRunner("snpi-rbf-ff", CFG)

        def step(self, **signals):
            return self.run.step(**dict(signals, load_model=0.0))

    scenario = build_scenario("drive-cycle", CFG)
    blind = simulate(scenario, CFG, lambda side: WithoutLoad(), duration=20.0)
    window = blind["t"] >= 0.5
    # normalised by the whole cycle's largest reference, as the figures above
    scale = float(np.max(np.abs(ff["omega_ref_l"]))) / float(np.max(np.abs(blind["omega_ref_l"])))
    assert _speed_error_pct(blind, window) / scale > TARGETS["speed_error_max_pct"]


@pytest.mark.parametrize("scenario", ["dlc", "split-mu", "drive-cycle"])
def test_no_figure_more_than_ten_percent_worse_than_the_snpi_rbf(scenario):
    _, ff = scenario_run(scenario, "snpi-rbf-ff")
    _, plain = scenario_run(scenario, "snpi-rbf")
    worse = {key: (ff[key], plain[key]) for key in COMPARED if ff[key] > 1.1 * plain[key]}
    assert worse == {}
    assert ff["max_lateral_deviation_m"] <= 1.1 * plain["max_lateral_deviation_m"]
