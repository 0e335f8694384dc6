"""SNPI-RBF controller (23)-(32): gain bounds, tuning lock, gradients, limits, faults."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from dynogen.config import load_config
from dynogen.controller import ControllerRunner, snpi_rbf
from dynogen.controller.input_guard import (STATUS_ADHESION_LIMITED, STATUS_INPUT_FAULT,
                                            STATUS_SATURATED, STATUS_TUNING_LOCKED)
from dynogen.ops import FLOAT64 as F

CFG = load_config()
P = snpi_rbf.params_in(snpi_rbf.params_from_config(CFG), F)
LOCK = P["lock_error"]


def _inputs(omega_ref, omega_meas, domega_ref=0.0, fx_max=2000.0, enable=1.0):
    return {"omega_ref": omega_ref, "domega_ref": domega_ref, "omega_meas": omega_meas,
            "fx_max": fx_max, "enable": enable}


def _warm_state(n=200):
    """State after a short run near 50 rad/s, so the network and gains have moved."""
    s = snpi_rbf.initial_state(P, F)
    for k in range(n):
        s, _ = snpi_rbf.step(s, _inputs(50.0 + 0.01 * k, 50.0 + 0.01 * k - 0.3), P, F)
    return s


def test_lock_error_is_ten_rpm():
    assert math.isclose(LOCK, 10.0 * 2.0 * math.pi / 60.0, rel_tol=1e-15)


def test_tuning_locks_beyond_ten_rpm_and_runs_inside():
    s0 = _warm_state()
    for e in (LOCK * 1.0001, -LOCK * 1.0001, 5.0, -40.0):
        s1, out = snpi_rbf.step(s0, _inputs(60.0 + e, 60.0), P, F)
        assert (s1["kp"], s1["ki"]) == (s0["kp"], s0["ki"]), e
        assert int(out["status"]) & STATUS_TUNING_LOCKED
    for e in (LOCK * 0.999, -LOCK * 0.999, 0.5):
        s1, out = snpi_rbf.step(s0, _inputs(60.0 + e, 60.0), P, F)
        assert s1["kp"] != s0["kp"], e
        assert not int(out["status"]) & STATUS_TUNING_LOCKED


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-300.0, 1100.0), st.floats(-20.0, 20.0),
                          st.floats(-20000.0, 20000.0), st.floats(0.0, 5000.0)),
                min_size=5, max_size=60))
def test_gains_stay_within_bounds(seq):
    s = snpi_rbf.initial_state(P, F)
    for omega, err, domega, fx in seq:
        s, out = snpi_rbf.step(s, _inputs(omega + err, omega, domega, fx), P, F)
        assert CFG.controller.kp_min <= out["kp"] <= P["kp_max"]
        assert P["ki_min"] <= out["ki"] <= P["ki_max"]
        assert all(b >= P["rbf_base_width_min"] for b in s["b"])
        assert math.isfinite(out["torque_cmd"])
        assert abs(out["torque_cmd"]) <= P["torque_max"]
        lo = max(-P["torque_max"], -P["j_emulated"] * domega - fx * P["adhesion_lever"])
        hi = min(P["torque_max"], -P["j_emulated"] * domega + fx * P["adhesion_lever"])
        if lo <= hi:
            assert lo <= out["torque_cmd"] <= hi


def _loss(s, x, yout):
    m = len(s["w"])
    ym = 0.0
    for j in range(m):
        d2 = sum((x[i] - s["c"][j][i]) ** 2 for i in range(3))
        ym += s["w"][j] * math.exp(-d2 / (2.0 * s["b"][j] ** 2))
    return 0.5 * (yout - ym) ** 2, ym


def test_rbf_updates_are_the_gradient_descent_of_J_including_h_in_delta_c():
    """(27),(28) without momentum equal -eta_rbf * dJ/dtheta, checked by central differences."""
    p = dict(P, alpha=0.0, eta_rbf=1e-3, rbf_base_width_min=1e-9)
    s = snpi_rbf.initial_state(p, F)
    x, yout = (0.4, 1.1, 0.9), 2.0
    w, b, c, _, _ = snpi_rbf.rbf_identify(s, x, yout, p, F)
    h = 1e-6

    def grad(field, j, i=None):
        def bumped(delta):
            t = {k: (tuple(tuple(r) for r in v) if k.startswith("c") else v) for k, v in s.items()}
            if i is None:
                vec = list(t[field]); vec[j] += delta; t[field] = tuple(vec)
            else:
                rows = [list(r) for r in t[field]]; rows[j][i] += delta
                t[field] = tuple(tuple(r) for r in rows)
            return _loss(t, x, yout)[0]
        return (bumped(h) - bumped(-h)) / (2 * h)

    for j in range(6):
        assert math.isclose((w[j] - s["w"][j]) / p["eta_rbf"], -grad("w", j), rel_tol=1e-5, abs_tol=1e-9)
        assert math.isclose((b[j] - s["b"][j]) / p["eta_rbf"], -grad("b", j), rel_tol=1e-5, abs_tol=1e-9)
        for i in range(3):
            assert math.isclose((c[j][i] - s["c"][j][i]) / p["eta_rbf"], -grad("c", j, i),
                                rel_tol=1e-5, abs_tol=1e-9)


def test_jacobian_29_is_the_derivative_of_the_network_output_in_u():
    p = dict(P, alpha=0.0, eta_rbf=0.0)
    s = snpi_rbf.initial_state(p, F)
    x, h = (0.4, 1.1, 0.9), 1e-6
    _, _, _, _, dydu = snpi_rbf.rbf_identify(s, x, 0.0, p, F)
    up = _loss(s, (x[0] + h, x[1], x[2]), 0.0)[1]
    down = _loss(s, (x[0] - h, x[1], x[2]), 0.0)[1]
    assert math.isclose(dydu, (up - down) / (2 * h), rel_tol=1e-6)


def test_adhesion_limit_bounds_the_load_and_sets_its_flag():
    s = _warm_state()
    fx = 100.0  # N: a wheel on ice
    s1, out = snpi_rbf.step(s, _inputs(40.0, 60.0, 0.0, fx), P, F)   # big negative error: braking demand
    assert math.isclose(out["torque_cmd"], -fx * P["adhesion_lever"], rel_tol=1e-12)
    assert int(out["status"]) & STATUS_ADHESION_LIMITED and int(out["status"]) & STATUS_SATURATED
    s1, out = snpi_rbf.step(s, _inputs(50.0, 50.0, 0.0, 3000.0), P, F)
    assert not int(out["status"]) & STATUS_ADHESION_LIMITED


def test_no_integration_into_saturation():
    s = _warm_state()
    xi0 = s["xi"]
    for _ in range(50):
        s, out = snpi_rbf.step(s, _inputs(60.0, 40.0, 0.0, 10.0), P, F)
        assert int(out["status"]) & STATUS_SATURATED
    assert s["xi"] == xi0


def test_bad_inputs_give_zero_torque_hold_state_and_recover():
    s = _warm_state()
    for bad in (math.nan, math.inf, -math.inf, 1e300, -1e5):
        for field in ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable"):
            inputs = _inputs(50.0, 49.0)
            inputs[field] = bad
            s1, out = snpi_rbf.step(s, inputs, P, F)
            assert out["torque_cmd"] == 0.0 and int(out["status"]) & STATUS_INPUT_FAULT, (field, bad)
            assert s1 == s, (field, bad)
            assert all(math.isfinite(v) for v in out.values())
    s1, out = snpi_rbf.step(s, _inputs(50.0, 49.0), P, F)
    assert int(out["status"]) & STATUS_INPUT_FAULT == 0 and out["torque_cmd"] > 0.0


def test_disabled_gives_zero_torque_and_holds_state():
    s = _warm_state()
    s1, out = snpi_rbf.step(s, _inputs(50.0, 40.0, enable=0.0), P, F)
    assert out["torque_cmd"] == 0.0 and s1 == s


def test_controls_a_rigid_inertia_through_the_plant_agnostic_runner():
    """The runner against a plant it knows nothing about: J domega = T + T_load."""
    run = ControllerRunner("snpi-rbf", CFG)
    j, omega, dt = 0.084, 0.0, CFG.controller.sample_time
    errors = []
    for k in range(int(round(3.0 / dt))):
        ref = 100.0 * min(1.0, k * dt / 0.5)
        out = run.step(omega_ref=ref, domega_ref=0.0, omega_meas=omega, fx_max=3000.0)
        omega += dt * (out["torque_cmd"] - 5.0) / j
        errors.append(ref - omega)
    last = errors[-int(round(0.5 / dt)):]
    assert abs(np.mean(last)) < 0.02
    assert np.max(np.abs(last)) < 0.1


def test_command_stays_inside_the_dyno_limit_when_the_adhesion_band_lies_outside_it():
    s = _warm_state()
    for domega, fx in ((20000.0, 2000.0), (-20000.0, 2000.0), (20000.0, 0.0)):
        for omega_ref in (40.0, 60.0):
            _, out = snpi_rbf.step(s, _inputs(omega_ref, 50.0, domega, fx), P, F)
            assert abs(out["torque_cmd"]) <= P["torque_max"], (domega, fx, out["torque_cmd"])


def test_exp_neg_is_exp_of_the_clamped_negated_argument():
    from dynogen import elementary
    from dynogen.ops import FLOAT32
    rng = np.random.default_rng(7)
    q_max = elementary.EXP_NEG_ARGUMENT_MAX
    qs = [0.0, 1e-300, math.nextafter(q_max, 0.0), q_max] + list(rng.exponential(20.0, 2000))
    floors = {}
    for ops in (F, FLOAT32):
        floors[ops] = elementary.exp_neg(ops.const(q_max), ops)
        assert math.isclose(float(floors[ops]), math.exp(-q_max), rel_tol=1e-6)
        assert float(floors[ops]) > 1e6 * float(np.finfo(np.float32).tiny)   # far from subnormal
    for q in qs:
        for ops in (F, FLOAT32):
            got, qo = elementary.exp_neg(ops.const(q), ops), ops.const(q)
            assert got == (elementary.exp(-qo, ops) if qo < q_max else floors[ops]), (q, ops)
    for q in (50.5, 87.5, 708.0, 1e30, math.inf, math.nan):
        for ops in (F, FLOAT32):
            assert elementary.exp_neg(ops.const(q), ops) == floors[ops], (q, ops)
