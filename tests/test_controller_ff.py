"""snpi-rbf-ff: the SNPI-RBF plus a bench observer and a feedforward of the model's DM load.

Unit checks of the observer, the yield and the feedforward on the step, then the
closed-loop targets: the dyno speed within 1 % of max(1 rad/s, |omega_ref|) at every
sample of the three scenarios (the drive cycle's first launch included), and no
comparison figure more than 10 % worse than the SNPI-RBF's, except the drive cycle's
load errors that the first launch forces on any controller within that 1 %."""
import dataclasses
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
from dynogen.plant import bench
from dynogen.plant.params import plant_params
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
#: the drive cycle's figures the first launch decides (see
#: test_the_first_launch_forces_its_load_error_on_any_controller_within_one_percent)
FIRST_LAUNCH_FIGURES = ("load_error_rms_nm", "load_error_max_nm", "load_error_vs_model_rms_nm")
#: the first launch's shaft transient: the DM torque rises at 16.0 s, the DM end's
#: oscillation is absorbed by 16.3 s
LAUNCH = (16.0, 16.4)


def _params(**controller):
    """Parameters of the configuration with some [controller] values changed."""
    cfg = dataclasses.replace(CFG, controller=dataclasses.replace(CFG.controller, **controller))
    return params_in(snpi_rbf_ff.params_from_config(cfg), F)


def _inputs(omega_ref, omega_meas, domega_ref=0.0, fx_max=2000.0, load_model=0.0, enable=1.0):
    return {"omega_ref": omega_ref, "domega_ref": domega_ref, "omega_meas": omega_meas,
            "fx_max": fx_max, "load_model": load_model, "enable": enable}


def _base(inputs):
    return {k: v for k, v in inputs.items() if k != "load_model"}


FF_NAMES = [s.name for s in snpi_rbf_ff.FF_STATE]


def _base_state(s):
    return {k: v for k, v in s.items() if k not in FF_NAMES}


def per_sample_error(trace, t_from=1.0):
    """max over t >= t_from and both sides of |omega_dyno - omega_ref| / max(1 rad/s,
    |omega_ref|), the dyno's own speed sample by sample (1 = 100 %)."""
    later = trace["t"] >= t_from
    worst = 0.0
    for side in ("l", "r"):
        ref = trace[f"omega_ref_{side}"][later]
        err = np.abs(trace[f"omega_dyno_{side}"][later] - ref) / np.maximum(1.0, np.abs(ref))
        worst = max(worst, float(np.max(err)))
    return worst


# ---------------------------------------------------------------- the model and its step
def test_registered_as_a_speed_controller_with_one_more_input():
    assert MODEL in registry.speed_controllers()
    assert MODEL.c_prefix == "dynogen_snpi_ff" and MODEL.step is snpi_rbf_ff.step
    names = [s.name for s in MODEL.inputs]
    assert names == [s.name for s in snpi_rbf.MODEL.inputs] + ["load_model"]
    load = MODEL.inputs[-1]
    assert load.unit == "N*m" and load.range == ("-load_model_limit", "load_model_limit")
    # the paper's controller itself neither takes the load nor keeps the observer
    assert "load_model" not in [s.name for s in snpi_rbf.MODEL.inputs]
    assert not set(FF_NAMES) & {s.name for s in snpi_rbf.MODEL.state_signals(P)}
    assert [s.name for s in MODEL.state_signals(P)] == \
        [s.name for s in snpi_rbf.MODEL.state_signals(P)] + FF_NAMES


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-300.0, 1100.0), st.floats(-20.0, 20.0),
                          st.floats(0.0, 5000.0), st.floats(-200.0, 200.0),
                          st.floats(-500.0, 500.0)), min_size=5, max_size=40))
def test_with_its_additions_off_it_is_the_snpi_rbf(seq):
    """No feedforward (load_ff_gain = 0) and the encoder's speed for y (estimate_share = 0):
    every command, gain and SNPI-RBF state equals the SNPI-RBF's, whatever the load (the
    variant runs the paper's step; the observer runs beside it)."""
    p = _params(load_ff_gain=0.0, estimate_share=0.0)
    s_ff, s = snpi_rbf_ff.initial_state(p, F), snpi_rbf.initial_state(p, F)
    for omega, err, fx, load, domega in seq:
        inputs = _inputs(omega + err, omega, domega, fx, load)
        s_ff, out_ff = snpi_rbf_ff.step(s_ff, inputs, p, F)
        s, out = snpi_rbf.step(s, _base(inputs), p, F)
        assert _base_state(s_ff) == s
        assert out_ff == out


def _bench_run(n, t_dm, run, omega0=0.0):
    """The project's bench (plant sub-steps, encoder) driven by the DM torque t_dm(k) and
    the controller `run`, the reference following the model's rigid acceleration: per
    sample (omega_d, omega_m, twist at its end, controller state after the step)."""
    pp = plant_params(CFG)
    inertia = pp.jm + pp.j_load
    b = bench.initial_bench_state(omega0)
    count = bench.encoder_count(b.theta_d, pp)
    meas, ref, rows = omega0, omega0, []
    for k in range(n):
        torque = t_dm(k)
        domega = torque / inertia
        ref = ref + pp.sample_time * domega
        out = run.step(omega_ref=ref, domega_ref=domega, omega_meas=meas, fx_max=3000.0,
                       load_model=torque - pp.jm * domega)
        for _ in range(pp.substeps):
            b = bench.bench_step(b, torque, float(out["torque_cmd"]), pp)
        new = bench.encoder_count(b.theta_d, pp)
        meas, count = bench.measured_speed(new, count, pp), new
        rows.append((float(b.omega_d), float(b.omega_m), float(b.theta_m - b.theta_d),
                     run.state))
    return rows


def test_the_observer_follows_the_bench_from_the_encoder_count():
    """Started at 40 rad/s with its estimate at rest, the observer restarts from the
    encoder speed, then follows the bench through a DM torque step: at the start of each
    sample its dyno and DM speeds are within 3 mrad/s of the bench's (the encoder's own
    speed is quantised to 96 mrad/s) and its twist within 1 % of the shaft's."""
    run = ControllerRunner("snpi-rbf-ff", CFG)
    rows = _bench_run(1200, lambda k: 0.0 if k < 400 else 30.0, run, omega0=40.0)
    first = rows[0][3]
    assert first["obs_z"][2] == 40.0 and first["obs_eps"] == P["half_count"]   # restarted
    for k in range(200, 1200):
        est = rows[k][3]["obs_z"]
        omega_d, omega_m, twist = rows[k - 1][:3]          # the bench at the sample's start
        assert abs(est[2] - omega_d) < 3e-3 and abs(est[1] - omega_m) < 3e-3, k
        if k > 420:
            assert abs(est[0] - twist) < 0.01 * abs(twist), k


def test_the_feedforward_moves_the_predicted_dyno_speed_with_the_reference_and_offset():
    """u_ff is the command for which the bench model's omega_d(k+1) is omega_d(k) plus
    ts domega_ref plus the change of the yield offset; with it, y(k) makes the error e
    the distance of the dyno from omega_ref(k-1) plus the last offset."""
    s = snpi_rbf_ff.initial_state(P, F)
    s["obs_z"], s["obs_t_dm"], s["yield_offset"] = (1e-3, 80.0, 79.5, -12.0), 14.0, 0.01
    s["rbf_x"] = (-1.2, 7.9, 7.9)
    inputs = _inputs(81.0, 80.4, 120.0, 3000.0, 9.0)
    u_in = dict(inputs)
    y, u_ff, new = snpi_rbf_ff.load_feedforward(u_in, s, P, F)
    z, t_dm = new["obs_z"], new["obs_t_dm"]
    assert t_dm == P["dm_inertia"] * 120.0 + 9.0
    row = P["bench_rows"][2]
    predicted = sum(row[j] * z[j] for j in range(4)) + row[4] * t_dm + row[5] * u_ff
    step = P["ts"] * 120.0 + (new["yield_offset"] - 0.01)
    assert math.isclose(predicted, z[2] + step, rel_tol=1e-12)
    assert math.isclose(81.0 - y, (81.0 - P["ts"] * 120.0) + 0.01 - z[2], rel_tol=1e-9)


def test_the_yield_offset_is_the_admittance_inside_its_bound():
    """delta = beta (T_shaft - load_model), clamped to yield_share max(floor, |omega_ref|)."""
    k, beta = P["shaft_stiffness"], P["yield_admittance"]
    for omega_ref, load, twist in ((0.2, 0.0, 1e-6), (0.2, 0.0, -1e-6), (0.2, 30.0, 0.0),
                                   (300.0, 10.0, 0.0), (300.0, -40.0, 0.0), (-50.0, 0.0, 1e-5)):
        s = snpi_rbf_ff.initial_state(P, F)
        s["obs_z"] = (twist, 0.0, 0.0, 0.0)
        s["obs_eps"] = P["half_count"]                 # no innovation at rest
        _, _, new = snpi_rbf_ff.load_feedforward(_inputs(omega_ref, 0.0, 0.0, 3000.0, load),
                                                 s, P, F)
        t_shaft = k * new["obs_z"][0] + P["shaft_damping"] * (new["obs_z"][1] - new["obs_z"][2])
        bound = P["yield_share"] * max(abs(omega_ref), P["yield_speed_floor"])
        expected = min(max(beta * (t_shaft - load), -bound), bound)
        assert math.isclose(new["yield_offset"], expected, rel_tol=1e-12, abs_tol=1e-15)
    assert P["yield_share"] < TARGETS["speed_error_max_pct"] / 100.0


def test_the_feedforward_stays_inside_the_band_and_winds_nothing_up():
    """The shaft carrying 73 N*m where the tyre transmits 25 N*m (F_x,max R_w / G): the
    feedforward asks the dyno for about -73 N*m, the command is clamped to the band of
    (32) and, the error pushing outwards, the integral is held (the decision includes
    u_ff). With the encoder's speed for y, so the error is the one given, and without
    the yield."""
    p = _params(estimate_share=0.0, yield_admittance=0.0)
    fx = 500.0
    inputs = _inputs(50.0, 50.2, 0.0, fx, 25.0)
    s = snpi_rbf_ff.initial_state(p, F)
    for _ in range(3):
        s, _ = snpi_rbf_ff.step(s, inputs, p, F)       # the observer restarted at 50.2
    twist = 73.0 / p["shaft_stiffness"]
    s["obs_z"] = (twist,) + tuple(s["obs_z"][1:])
    s1, out = snpi_rbf_ff.step(s, inputs, p, F)
    _, u_ff, _ = snpi_rbf_ff.load_feedforward(inputs, s, p, F)
    assert u_ff < -60.0
    assert math.isclose(out["torque_cmd"], -fx * p["adhesion_lever"], rel_tol=1e-12)
    assert int(out["status"]) & STATUS_SATURATED
    # the PI part alone (|Kp e| <= 50 * 0.2) lies inside the band: only the whole
    # command, feedforward included, saturates
    assert abs(out["kp"] * 0.2) < fx * p["adhesion_lever"]
    assert s1["xi"] == s["xi"]


def test_a_bad_load_input_gives_zero_torque_and_holds_the_state():
    s = snpi_rbf_ff.initial_state(P, F)
    for _ in range(30):
        s, _ = snpi_rbf_ff.step(s, _inputs(50.0, 49.8, 10.0, 2000.0, 12.0), P, F)
    assert s["obs_t_dm"] != 0.0 and s["obs_z"][2] != 0.0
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


@pytest.mark.parametrize("scenario", ["dlc", "split-mu", "drive-cycle"])
def test_the_dyno_speed_is_within_one_percent_at_every_sample(scenario):
    """From t = 1 s, at every sample and on both sides, |omega_dyno - omega_ref| <=
    1 % of max(1 rad/s, |omega_ref|): below 1 rad/s that is 10 mrad/s, a tenth of the
    encoder's speed quantum, through the drive cycle's launches, stops and idling."""
    trace, m = scenario_run(scenario, "snpi-rbf-ff")
    assert m["finite"]
    assert per_sample_error(trace) <= TARGETS["speed_error_max_pct"] / 100.0


def test_speed_error_within_one_percent_over_the_whole_drive_cycle():
    trace, m = scenario_run("drive-cycle", "snpi-rbf-ff")
    assert m["speed_error_max_pct"] <= TARGETS["speed_error_max_pct"]
    assert _speed_error_pct(trace, trace["t"] >= 0.5) <= TARGETS["speed_error_max_pct"]
    for key in ("load_error_rms_nm", "work_error_pct"):
        assert m[key] <= TARGETS[key], key


def test_the_model_load_takes_the_first_launch_inside_one_percent():
    """The first launch with Table III's initial gains: the SNPI-RBF alone misses 1 %
    sample by sample; the variant is within it; fed load_model = 0 instead of the model's
    load (its observer then takes the DM torque for Jm domega_ref), it is not."""
    launch = lambda trace: per_sample_error(
        {k: v[(trace["t"] >= 1.0) & (trace["t"] <= FIRST_LAUNCH_END)] for k, v in trace.items()})
    ff, _ = scenario_run("drive-cycle", "snpi-rbf-ff")
    plain, _ = scenario_run("drive-cycle", "snpi-rbf")
    limit = TARGETS["speed_error_max_pct"] / 100.0
    assert launch(ff) <= limit < launch(plain)

    class WithoutLoad:
        def __init__(self):
            self.run = ControllerRunner("snpi-rbf-ff", CFG)

        def step(self, **signals):
            return self.run.step(**dict(signals, load_model=0.0))

    blind = simulate(build_scenario("drive-cycle", CFG), CFG, lambda side: WithoutLoad(),
                     duration=17.0)
    assert launch(blind) > limit


def _first_launch_load_error_bound(trace, share, side="l", samples=26):
    """Least max |T_shaft - T_theory| over the first `samples` samples of the first launch
    that any dyno command gives while the dyno speed stays within share * max(1 rad/s,
    |omega_ref|) at every sample: a linear program on the bench's exact sample model from
    rest (the model's DM torque and (22) do not depend on the controller), with the
    knowledge of the DM torque's whole rise. Returns (bound, samples used)."""
    import casadi
    rise = int(np.argmax(trace[f"T_dm_{side}"] > 0.0))
    k0 = rise - 1                                   # the last sample at rest
    sl = slice(k0, k0 + samples)
    t_dm, ref = trace[f"T_dm_{side}"][sl], trace[f"omega_ref_{side}"][sl]
    theory = trace[f"T_theory_{side}"][sl]
    bn = CFG.bench
    phi, gam = snpi_rbf_ff.bench_discrete(bn.dm_inertia, bn.dyno_inertia, bn.shaft_stiffness,
                                          P["shaft_damping"], bn.dyno_torque_time_constant,
                                          P["ts"])
    a, b_dm, b_u = phi[:4, :4], gam[:4, 0], gam[:4, 1]
    c_speed = np.array([0.0, 0.0, 1.0, 0.0])
    c_shaft = np.array([P["shaft_stiffness"], P["shaft_damping"], -P["shaft_damping"], 0.0])
    n = samples
    free, z = np.zeros((n, 2)), np.zeros(4)
    for k in range(n):
        z = a @ z + b_dm * t_dm[k]
        free[k] = (c_speed @ z, c_shaft @ z)
    resp, z = np.zeros((n, 2)), b_u.copy()
    for k in range(n):
        resp[k] = (c_speed @ z, c_shaft @ z)
        z = a @ z
    m_speed, m_shaft = np.zeros((n, n)), np.zeros((n, n))
    for k in range(n):
        m_speed[k:, k], m_shaft[k:, k] = resp[:n - k, 0], resp[:n - k, 1]
    allowed = share * np.maximum(1.0, np.abs(ref))
    # variables (u_0..u_n-1, s): min s, |free_shaft + M_shaft u - theory| <= s,
    # |free_speed + M_speed u - ref| <= allowed
    rows = np.block([[m_shaft, -np.ones((n, 1))], [m_shaft, np.ones((n, 1))],
                     [m_speed, np.zeros((n, 1))]])
    lower = np.concatenate([np.full(n, -np.inf), theory - free[:, 1], ref - free[:, 0] - allowed])
    upper = np.concatenate([theory - free[:, 1], np.full(n, np.inf), ref - free[:, 0] + allowed])
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    lp = casadi.conic("lp", "highs", {"a": casadi.DM(rows).sparsity()},
                      {"error_on_fail": True, "highs": {"output_flag": False}})
    sol = lp(g=cost, a=rows, lba=lower, uba=upper,
             lbx=np.concatenate([np.full(n, -np.inf), [0.0]]), ubx=np.full(n + 1, np.inf))
    return float(sol["x"][n])


def test_the_first_launch_forces_its_load_error_on_any_controller_within_one_percent():
    """The DM's own 44 N*m torque step rings the DM end of the shaft (94 Hz with the dyno
    end held); a dyno held within 10 mrad/s of the reference cannot absorb that in its
    first swing. Bound: whatever the dyno commands, its first 13 ms give a load error max
    vs (22) above 1.1 times the SNPI-RBF's over the whole cycle; the variant comes within
    3 % of the bound at its own speed bound."""
    trace, m = scenario_run("drive-cycle", "snpi-rbf-ff")
    _, plain = scenario_run("drive-cycle", "snpi-rbf")
    forced = _first_launch_load_error_bound(trace, TARGETS["speed_error_max_pct"] / 100.0)
    assert forced > 1.1 * plain["load_error_max_nm"]
    own = _first_launch_load_error_bound(trace, P["yield_share"])
    assert forced <= m["load_error_max_nm"] <= 1.03 * own


@pytest.mark.parametrize("scenario", ["dlc", "split-mu", "drive-cycle"])
def test_no_figure_more_than_ten_percent_worse_than_the_snpi_rbf(scenario):
    """Every figure of comparison.md; on the drive cycle the load errors, which its first
    launch decides (above), are compared outside the launch's shaft transient."""
    trace, ff = scenario_run(scenario, "snpi-rbf-ff")
    plain_trace, plain = scenario_run(scenario, "snpi-rbf")
    exempt = FIRST_LAUNCH_FIGURES if scenario == "drive-cycle" else ()
    worse = {key: (ff[key], plain[key]) for key in COMPARED
             if key not in exempt and ff[key] > 1.1 * plain[key]}
    assert worse == {}
    assert ff["max_lateral_deviation_m"] <= 1.1 * plain["max_lateral_deviation_m"]
    if exempt:
        def outside(tr, reference):
            keep = (tr["t"] >= 0.5) & ~((tr["t"] > LAUNCH[0]) & (tr["t"] < LAUNCH[1]))
            return max(float(np.sqrt(np.mean((tr[f"T_shaft_{s}"] - tr[f"{reference}_{s}"])[keep]
                                             ** 2))) for s in ("l", "r"))
        for reference in ("T_theory", "T_model"):
            assert outside(trace, reference) <= 1.1 * outside(plain_trace, reference), reference
