"""Health of the SNPI-RBF's own state: a non-finite or out-of-bounds update resets the
network to Table III, clears the integral, commands zero torque and sets STATE_RESET;
the same in the generated C, bit for bit; the baselines keep the bit's meaning."""
import dataclasses
import math

import numpy as np
import pytest

from dynogen import registry
from dynogen.config import ConfigError, load_config
from dynogen.config.loader import default_config_text, parse_config
from dynogen.controller import snpi_rbf
from dynogen.controller.input_guard import (STATUS_BITS, STATUS_DISABLED, STATUS_STATE_RESET,
                                            STATUS_TUNING_LOCKED)
from dynogen.model import params_in
from dynogen.ops import float_ops
from dynogen.verify.reference import compare_results, run_reference
from dynogen.verify.testing import generated_sources, model_build, model_vectors
from dynogen.verify.suite import QUICK_SCALE

#: the float32 reference computes with the corrupted values (numpy warns; C does not)
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

CFG = load_config()
SNPI = registry.get("snpi-rbf")
FF = registry.get("snpi-rbf-ff")
NAN, INF = math.nan, math.inf


def _inputs(model, omega_ref=50.0, omega_meas=49.5, enable=1.0):
    u = {"omega_ref": omega_ref, "domega_ref": 0.0, "omega_meas": omega_meas,
         "fx_max": 2000.0, "enable": enable}
    if model is FF:
        u["load_model"] = 1.0
    return u


def LOCKED(model):
    """Inputs with a speed error of 2 rad/s, beyond the tuning lock (1.05 rad/s)."""
    return _inputs(model, 50.0, 48.0)


_PARAMS = {m.name: m.params_from_config(CFG) for m in (SNPI, FF)}
SNPI_CFG_BOUNDS = {k: getattr(CFG.controller, k) for k in (
    "health_ki_max", "health_xi_max", "health_rbf_error_max", "health_width_max",
    "health_centre_max")}


def _setup(model, precision):
    ops = float_ops(precision)
    p = params_in(_PARAMS[model.name], ops)
    return ops, p, model.initial_state(p, ops)


def _corrupt(state, key, value, ops):
    """The state with the first element of `key` set to value."""
    v = state[key]
    if isinstance(v, tuple):
        if isinstance(v[0], tuple):
            v = ((ops.const(value),) + v[0][1:],) + v[1:]
        else:
            v = (ops.const(value),) + v[1:]
    else:
        v = ops.const(value)
    return dict(state, **{key: v})


def _same(a, b) -> bool:
    """Nested equality, bit for bit (NaN and the sign of zero included)."""
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_the_new_bit_is_shared_and_distinct():
    values = [b.value for b in STATUS_BITS]
    assert STATUS_STATE_RESET == 32 and values.count(32) == 1 and len(set(values)) == len(values)
    for model in registry.speed_controllers():       # every speed controller: same meanings
        assert {b.name: b.value for b in model.status_bits}["STATE_RESET"] == 32


def _assert_reset(model, p, s0, s1, out):
    assert int(out["status"]) & STATUS_STATE_RESET
    assert out["torque_cmd"] == 0.0 and out["dydu"] == 0.0
    assert out["kp"] == p["kp_initial"] and out["ki"] == p["ki_initial"]
    for k in snpi_rbf.HEALTH_KEYS:                   # Table III's network, zero history
        assert _same(s1[k], s0[k]), k


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("model", [SNPI, FF], ids=lambda m: m.name)
@pytest.mark.parametrize("index", [1.0000001, 2.0, NAN, INF], ids=["above", "2", "nan", "inf"])
def test_a_stored_index_above_one_resets_the_network_to_table_iii(model, precision, index):
    ops, p, s0 = _setup(model, precision)
    warm = s0
    for _ in range(5):
        warm, _ = model.step(warm, LOCKED(model), p, ops)
    assert 0.0 < warm["health"] < 1.0
    s1, out = model.step(dict(warm, health=ops.const(index)), LOCKED(model), p, ops)
    _assert_reset(model, p, s0, s1, out)
    # exactly 1 is healthy: the PI runs
    s1, out = model.step(dict(warm, health=ops.const(1.0)), LOCKED(model), p, ops)
    assert not int(out["status"]) & STATUS_STATE_RESET and out["torque_cmd"] != 0.0


#: every element the index covers, directly or through its element one sample later
ELEMENTS = ("kp", "ki", "xi", "rbf_x", "w", "b", "c", "w_change", "c_change")


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("model", [SNPI, FF], ids=lambda m: m.name)
@pytest.mark.parametrize("key", ELEMENTS)
@pytest.mark.parametrize("value", [NAN, INF, -INF, 1e30], ids=["nan", "inf", "-inf", "huge"])
def test_a_bad_element_is_judged_and_reset_within_two_samples(model, precision, key, value):
    """state(k-1) corrupted after it was judged (as a memory fault would leave it): the
    sample's index judges it (or its element, for a change), the next sample resets;
    the torque stays inside its limits meanwhile."""
    ops, p, s0 = _setup(model, precision)
    state = _corrupt(s0, key, value, ops)
    for k in range(3):
        state, out = model.step(state, LOCKED(model), p, ops)
        assert abs(float(out["torque_cmd"])) <= p["torque_max"]
        if int(out["status"]) & STATUS_STATE_RESET:
            _assert_reset(model, p, s0, state, out)
            assert k in (1, 2), k
            return
    raise AssertionError(f"{key} = {value}: no reset in three samples")


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("model", [SNPI, FF], ids=lambda m: m.name)
@pytest.mark.parametrize("key, value", [("b_change", NAN),
                                        ("b_change", -INF), ("b", -INF)])
def test_what_the_clamps_heal_needs_no_reset(model, precision, key, value):
    """The widths of (28) pass through a select that passes no NaN: a NaN or -inf width
    or change lands on the floor (a -inf width's change is +inf, judged through its
    element the sample after)."""
    ops, p, s0 = _setup(model, precision)
    state = _corrupt(s0, key, value, ops)
    for _ in range(3):
        state, out = model.step(state, _inputs(model), p, ops)   # inside the tuning lock
        assert abs(float(out["torque_cmd"])) <= p["torque_max"]
    flat = [float(v) for k in snpi_rbf.HEALTH_KEYS for v in np.ravel(np.array(state[k], dtype=float))]
    if key.startswith("b") and not all(math.isfinite(v) for v in flat):
        # a -inf width's change is +inf: its element is judged the sample after
        state, out = model.step(state, _inputs(model), p, ops)
        state, out = model.step(state, _inputs(model), p, ops)
        flat = [float(v) for k in snpi_rbf.HEALTH_KEYS
                for v in np.ravel(np.array(state[k], dtype=float))]
    assert all(math.isfinite(v) for v in flat), key
    assert state["kp"] <= p["kp_max"] and min(state["b"]) >= p["rbf_base_width_min"]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_variants_own_state_is_held_on_a_reset(precision):
    ops, p, s0 = _setup(FF, precision)
    warm = s0
    for _ in range(20):
        warm, _ = FF.step(warm, _inputs(FF), p, ops)
    ok, _ = FF.step(warm, _inputs(FF), p, ops)
    s1, out = FF.step(dict(warm, health=ops.const(NAN)), _inputs(FF), p, ops)
    assert int(out["status"]) & STATUS_STATE_RESET
    for k in ("obs_z", "obs_eps", "obs_t_dm", "yield_offset"):
        assert _same(s1[k], warm[k]), k
    assert not _same(ok["obs_z"], warm["obs_z"])       # a healthy sample moves the observer


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_index_is_the_sum_of_the_squared_shares(precision):
    """xc_i at its bound alone gives a share of 1: with the rest of the index the state
    is unhealthy; at a tenth of it the share is 0.01."""
    ops, p, s0 = _setup(SNPI, precision)
    bound = SNPI_CFG_BOUNDS["health_xi_max"]
    s1, _ = SNPI.step(dict(s0, xi=ops.const(bound)), _inputs(SNPI, 50.0, 50.0), p, ops)
    base, _ = SNPI.step(s0, _inputs(SNPI, 50.0, 50.0), p, ops)
    assert s1["xi"] == ops.const(bound)
    assert s1["health"] > 1.0
    s2, out2 = SNPI.step(s1, _inputs(SNPI, 50.0, 50.0), p, ops)
    assert int(out2["status"]) & STATUS_STATE_RESET
    s1, _ = SNPI.step(dict(s0, xi=ops.const(0.1 * bound)), _inputs(SNPI, 50.0, 50.0), p, ops)
    assert math.isclose(float(s1["health"]) - float(base["health"]), 0.01, rel_tol=1e-4)


def test_a_held_state_is_held_as_it_is_and_a_running_step_resets_it():
    """While disabled the state is held as it is (no reset: the inputs say nothing about
    the bench); the first sample with good inputs judges it, the next resets."""
    ops, p, s0 = _setup(SNPI, "f64")
    bad = _corrupt(s0, "c", NAN, ops)
    held, out = SNPI.step(bad, _inputs(SNPI, enable=0.0), p, ops)
    assert int(out["status"]) == STATUS_DISABLED and out["torque_cmd"] == 0.0
    assert _same(held["c"], bad["c"])
    s2, out2 = SNPI.step(held, _inputs(SNPI), p, ops)      # judges it
    assert not int(out2["status"]) & STATUS_STATE_RESET and not s2["health"] <= 1.0
    s3, out3 = SNPI.step(s2, _inputs(SNPI), p, ops)         # resets
    assert int(out3["status"]) & STATUS_STATE_RESET and _same(s3["c"], s0["c"])


def test_the_shipped_scenario_like_vectors_never_reset():
    """The configured bounds are far from the vector set's closed-loop-like runs: the
    reset never fires there (it would change the paper figures)."""
    vs = model_vectors(SNPI, QUICK_SCALE)
    head = vs.head(3000)
    ref = run_reference(SNPI, head, "f64", params=SNPI.params_from_config(CFG))
    assert head.n_steps > 1000
    assert not np.any(ref.outputs["status"] & STATUS_STATE_RESET)


# ------------------------------------------------------------------ the generated C
@pytest.fixture(scope="module")
def builds():
    sources = generated_sources((SNPI, FF))
    return {m.name: model_build(m, sources=sources) for m in (SNPI, FF)}


def _c_step(build, precision, state_from: dict, inputs: dict):
    """One C step from the given state: init with the default parameters, the state
    elements written, then one step; (state values, outputs)."""
    from dynogen.signals import flatten

    ffi, lib = build.ffi, build.lib
    S = ffi.new(f"{build.ctype('', precision)} *")
    build.fn("init", precision)(S, build.params_pointer(precision))
    lay = build.layout
    flat = flatten(lay.iface.state, state_from)
    from dynogen.verify.cbuild import _set_element
    for name, value in zip(lay.state_elements, flat):
        _set_element(S.state, name, float(value))
    u = ffi.new(f"{build.ctype('in', precision)} *")
    for name, value in inputs.items():
        setattr(u, name, value)
    out = ffi.new(f"{build.ctype('out', precision)} *")
    build.fn("step", precision)(S, u, out)
    real = np.float64 if precision == "f64" else np.float32
    values = np.zeros(len(lay.state_elements), dtype=real)
    build.fn("state_values", precision)(ffi.addressof(S[0], "state"), ffi.from_buffer(
        "double[]" if precision == "f64" else "float[]", values))
    return values, out


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("model", [SNPI, FF], ids=lambda m: m.name)
@pytest.mark.parametrize("key, value", [("health", NAN), ("health", 1.5), ("w", NAN),
                                        ("b", INF), ("ki", 1e30), ("xi", 1e6), ("c", -INF),
                                        ("kp", NAN), ("rbf_x", NAN), ("w_change", INF)])
def test_the_c_judges_and_resets_as_the_reference_does(builds, model, precision, key, value):
    """Three samples from a corrupted state, in the C (one step call each) and the
    reference: every state element and output bit for bit, one reset (a change is
    judged through its element, one sample later)."""
    from dynogen.signals import flatten

    ops, p, s0 = _setup(model, precision)
    real = np.float64 if precision == "f64" else np.float32
    ref, c_state, resets = _corrupt(s0, key, value, ops), None, 0
    for _ in range(3):
        c_state, c_out = _c_step(builds[model.name], precision, ref, LOCKED(model))
        ref, out = model.step(ref, LOCKED(model), p, ops)
        ref_state = np.array(flatten(builds[model.name].layout.iface.state, ref), dtype=real)
        assert ref_state.tobytes() == c_state.tobytes()
        assert int(c_out.status) == int(out["status"])
        assert np.array(c_out.torque_cmd, dtype=real).tobytes() == \
            np.array(out["torque_cmd"], dtype=real).tobytes()
        resets += bool(int(c_out.status) & STATUS_STATE_RESET)
    assert resets == 1


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_tight_bounds_reset_in_the_c_as_in_the_reference_over_a_vector_set(builds, precision):
    """The coverage campaign's tight-bounds parameter set: the reset fires many times in
    a vector run and the C follows the reference through every reset, bit for bit."""
    (name, _desc, tight), = SNPI.coverage_params(CFG)
    head = model_vectors(SNPI, QUICK_SCALE).head(4000)
    ref = run_reference(SNPI, head, precision, params=tight)
    got = builds["snpi-rbf"].run(head, precision, tight)
    resets = np.count_nonzero(ref.outputs["status"] & STATUS_STATE_RESET)
    assert 0 < resets < head.n_steps, name
    assert compare_results(ref, got).equal
    reset_rows = (ref.outputs["status"] & STATUS_STATE_RESET) != 0
    assert np.all(ref.outputs["torque_cmd"][reset_rows] == 0.0)
    assert not np.any(ref.outputs["status"][reset_rows] & STATUS_TUNING_LOCKED)


def test_the_baselines_never_set_the_bit():
    for name in ("pi", "smc"):
        m = registry.get(name)
        head = model_vectors(m, QUICK_SCALE).head(3000)
        ref = run_reference(m, head, "f64", params=m.params_from_config(CFG))
        assert not np.any(ref.outputs["status"] & STATUS_STATE_RESET), name


# ------------------------------------------------------------------ configuration
def _with(text_key: str, value: str) -> str:
    lines = default_config_text().splitlines()
    out = []
    for line in lines:
        if line.startswith(text_key + " = "):
            unit = line.split('unit = "')[1].split('"')[0]
            line = f'{text_key} = {{ value = {value}, unit = "{unit}", assumed = "test" }}'
        out.append(line)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("key", ["health_ki_max", "health_xi_max", "health_rbf_error_max",
                                 "health_width_max", "health_centre_max"])
def test_a_health_bound_must_be_finite_and_positive(key):
    for bad in ("inf", "0.0", "-1.0"):
        with pytest.raises(ConfigError, match=key):
            parse_config(_with(key, bad))
    assert getattr(parse_config(_with(key, "123.0")).controller, key) == 123.0


@pytest.mark.parametrize("key, group", [("health_rbf_error_max", "rbf_weights"),
                                        ("health_width_max", "rbf_base_widths"),
                                        ("health_centre_max", "rbf_centres"),
                                        ("health_ki_max", "ki_initial")])
def test_table_iii_itself_must_be_healthy(key, group):
    """A bound below Table III's initial network would reset every sample: refused."""
    cfg = parse_config(_with(key, "0.5"))
    with pytest.raises(ConfigError, match=f"{key}.*{group}"):
        snpi_rbf.params_from_config(cfg)
