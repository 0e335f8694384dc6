"""Open-loop back-to-back: every model's generated C against its Python reference, 0 ULP.

The default model (snpi-rbf) on its whole vector set, plus hypothesis strategies over the
operating ranges of the three scenarios, the decision boundaries and bad values; every
other registered model on its reduced vector set (the one `dynogen verify --quick`
uses; `dynogen verify --model all` runs the whole sets): f64 and f32, gcc and clang at
-O0/-O2/-O3, the fault-handling check.
"""
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynogen import registry
from dynogen.verify import backtoback, cbuild, faults
from dynogen.verify.reference import compare_results, initial_state_row, run_reference, step_labeler
from dynogen.verify.suite import QUICK_SCALE
from dynogen.verify.testing import (config_and_params, generated_sources, layout, model_build,
                                    model_vectors, params_of, perturbed_copy)
from dynogen.verify.vectors import NAN_PATTERNS, VectorSet, exact_difference_pair

DEFAULT = registry.get(registry.DEFAULT)
MODELS = {m.name: m for m in registry.models()}
SPEED = [m.name for m in registry.speed_controllers()]
#: (model, precision) of every registered model in the precisions it is generated in
PAIRS = [(m.name, p) for m in registry.models() for p in m.precisions]
CFG, PARAMS = config_and_params(DEFAULT)
LOCK = PARAMS["lock_error"]
TORQUE_MAX = PARAMS["torque_max"]
LEVER = PARAMS["adhesion_lever"]
OMEGA_LIMIT = PARAMS["omega_limit"]


def _scale(name):
    return 1.0 if name == DEFAULT.name else QUICK_SCALE


@pytest.fixture(scope="module")
def sources():
    return generated_sources()


@pytest.fixture(scope="module")
def build():
    return model_build(DEFAULT)


@pytest.fixture(scope="module")
def vectors():
    return model_vectors(DEFAULT)


_REFERENCES: dict = {}


def reference(name, precision):
    if (name, precision) not in _REFERENCES:
        m = MODELS[name]
        _REFERENCES[(name, precision)] = run_reference(m, model_vectors(m, _scale(name)), precision,
                                                       params=params_of(m))
    return _REFERENCES[(name, precision)]


@pytest.fixture(scope="module")
def references():
    return {p: reference(DEFAULT.name, p) for p in ("f64", "f32")}


@pytest.mark.parametrize("name, precision", PAIRS)
def test_vector_set_is_bit_identical(name, precision):
    m = MODELS[name]
    b, vs = model_build(m), model_vectors(m, _scale(name))
    ol = backtoback.open_loop(b, vs, precision, reference(name, precision))
    assert ol.equal, ol.comparison.summary()
    assert ol.comparison.max_ulp == 0
    n_signals = len(b.layout.outputs) + len(b.layout.state_elements)
    assert len(ol.comparison.signals) == n_signals
    assert all(s.values == vs.n_steps for s in ol.comparison.signals)
    if name == DEFAULT.name:
        assert vs.n_steps > 14000 and n_signals == 74   # 7 outputs, 67 state elements


@pytest.mark.parametrize("name, precision", PAIRS)
def test_compiler_matrix_gives_the_same_bits(name, precision):
    m = MODELS[name]
    builds = cbuild.build_matrix(m, generated_sources(), (precision,), layout(m))
    m_ = backtoback.compiler_matrix(builds, model_vectors(m, _scale(name)), precision,
                                    reference(name, precision))
    assert set(m_["toolchains"]) == {tc.name for tc in cbuild.MATRIX}
    for tc, row in m_["toolchains"].items():
        assert row["equal_to_reference"], (tc, row["summary"])
        assert row["same_bytes_as"] == "gcc -O0", tc
    assert m_["all_equal"]


@pytest.mark.parametrize("name, precision", PAIRS)
def test_fault_behaviour_on_the_vector_set(name, precision):
    """Every model: each input made invalid; with an INPUT_FAULT bit: the flag alone, the
    state held, never a NaN or infinity, recovery on the next valid sample. Speed
    controllers: +0.0 torque, and DISABLED alone with the state held when disabled."""
    m = MODELS[name]
    vs = model_vectors(m, _scale(name))
    got = model_build(m).run(vs, precision)
    fb = faults.fault_behaviour(m, vs, got, params_of(m), initial_state_row(m, params_of(m), precision))
    assert fb["passed"], fb
    assert fb["every_input_made_invalid"] and fb["fault_steps"] > 10
    if faults.contract(m)["fault_bit"] is not None:
        assert fb["fault_steps"] == fb["fault_steps_ok"]
        assert fb["recovery_steps"] == fb["recovery_steps_ok"] > 10
    if m.role == "speed-controller":
        assert fb["contract"]["fault_bit"] == 8 and fb["contract"]["zero_output"] == "torque_cmd"
        assert fb["fault_steps"] == fb["fault_steps_ok"] > 100
        assert fb["recovery_steps"] == fb["recovery_steps_ok"] > 50
        assert fb["disabled_steps"] == fb["disabled_steps_ok"] > 10
    if name == DEFAULT.name:
        # the SNPI-RBF's network runs on every enabled step: each recovery updates the state
        assert fb["recovery_steps_state_updated"] == fb["recovery_steps"]


def test_a_held_state_on_recovery_or_a_wrong_fault_output_fails_the_check(build, vectors):
    got = build.run(vectors, "f64")
    init = initial_state_row(DEFAULT, PARAMS, "f64")
    valid, _ = faults.input_validity(DEFAULT, vectors, "f64", PARAMS)
    k = int(np.nonzero(~valid)[0][0])
    bad = backtoback.Results(got.precision, got.output_names, got.output_kinds, got.state_names,
                             {n: a.copy() for n, a in got.outputs.items()}, got.state.copy())
    bad.outputs["torque_cmd"][k] = -0.0                  # the fault command must be +0.0
    fb = faults.fault_behaviour(DEFAULT, vectors, bad, PARAMS, init)
    assert not fb["passed"] and fb["first_bad_fault_step"]["step"] == k
    bad = backtoback.Results(got.precision, got.output_names, got.output_kinds, got.state_names,
                             {n: a.copy() for n, a in got.outputs.items()}, got.state.copy())
    bad.outputs["status"][k + 1:] |= 8                   # never recovers
    assert not faults.fault_behaviour(DEFAULT, vectors, bad, PARAMS, init)["passed"]


def test_f32_against_f64_is_measured(build, vectors, references):
    keep = faults.comparable_steps(DEFAULT, vectors, PARAMS)
    assert 0.5 * vectors.n_steps < keep.sum() < vectors.n_steps
    got32 = build.run(vectors, "f32")
    dev = backtoback.f32_deviation(references["f64"], got32, keep)
    assert set(dev) == {name for name, _ in references["f64"].signals()}
    # a measured figure, not a tolerance: only sanity here (finite, not bit-identical)
    assert math.isfinite(dev["torque_cmd"]["max_abs"])
    assert dev["torque_cmd"]["bit_equal_share"] < 1.0
    assert dev["inertia_torque"]["max_ulp32"] <= 2       # one rounding of the input and one product


# ---------------------------------------------------------------------------------------
# a wrong C is caught, with its first mismatch
# ---------------------------------------------------------------------------------------
def test_one_changed_constant_is_detected_with_the_first_mismatch(sources, vectors, references):
    # the first polynomial coefficient of exp() in (25), node 0, one ULP lower, in the f64 step
    # (1/ln2 would not do: it only sets the integer k and a 1-ULP change flips k rarely)
    bad = perturbed_copy(sources, sources.source(DEFAULT, "f64").name, "= 0.16666666666666602 + ",
                         "= 0.16666666666666600 + ")
    b = model_build(DEFAULT, precisions=("f64",), sources=bad)
    ol = backtoback.open_loop(b, vectors, "f64", references["f64"])
    assert not ol.equal
    wrong = ol.comparison.mismatching()
    assert wrong
    first = min(wrong, key=lambda s: s.first_mismatch["step"])
    fm = first.first_mismatch
    assert fm["reference"] != fm["got"] and fm["ulp"] > 0
    assert "step" in fm["where"] and fm["reference_bits"] != fm["got_bits"]
    text = ol.comparison.summary()
    assert f"first at step {fm['step']}" in text


def test_a_swapped_select_is_detected(sources, vectors, references):
    # kp = where(locked, kp(k-1), kp_tuned) with the operands swapped
    c_name = sources.source(DEFAULT, "f32").name
    text = (sources.generated / c_name).read_text()
    pattern = re.compile(r"((?:\w+_)?sel_f32\((\w+), |(\w+) \? )st_kp(, | : )(\w+)")
    line = next(ln for ln in text.splitlines() if pattern.search(ln) and "st_kp" in ln.split(" = ")[1])
    m = pattern.search(line)
    swapped = line.replace(m.group(0), f"{m.group(1)}{m.group(5)}{m.group(4)}st_kp")
    assert swapped != line
    bad = perturbed_copy(sources, c_name, line, swapped)
    b = model_build(DEFAULT, precisions=("f32",), sources=bad)
    ol = backtoback.open_loop(b, vectors, "f32", references["f32"])
    assert not ol.equal
    assert "kp" in {s.name for s in ol.comparison.mismatching()}


# ---------------------------------------------------------------------------------------
# hypothesis: operating ranges, boundaries, bad values
# ---------------------------------------------------------------------------------------
def _f64(bits):
    return float(np.array([bits], dtype="<u8").view("<f8")[0])


BAD = st.sampled_from([_f64(b) for b in NAN_PATTERNS] + [
    math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072009e-308,
    1.0e-45, -1.4e-45, 1.1754942e-38, 1e300, -1e300, 1.7976931348623157e308, 3.4028235e38,
    3.5e38, OMEGA_LIMIT, -OMEGA_LIMIT, math.nextafter(OMEGA_LIMIT, math.inf),
    float(np.nextafter(np.float32(OMEGA_LIMIT), np.float32(math.inf)))]) \
    | st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)


@st.composite
def operating_point(draw):
    """Inputs from the operating ranges of the scenarios: dlc/split-mu at about 112
    rad/s (20 km/h), the drive cycle 0-1000 rad/s; errors around the lock threshold,
    accelerations, adhesion forces up to 3000 N (mu drops included)."""
    scenario = draw(st.sampled_from(["dlc", "split-mu", "drive-cycle"]))
    if scenario == "drive-cycle":
        omega = draw(st.floats(0.0, 1000.0))
        domega = draw(st.floats(-600.0, 600.0))
    else:
        omega = draw(st.floats(100.0, 160.0))
        domega = draw(st.floats(-50.0, 120.0))
    e = draw(st.floats(-3.0 * LOCK, 3.0 * LOCK) | st.floats(-60.0, 60.0))
    mu = draw(st.sampled_from([0.03, 0.2, 0.4, 0.8]) | st.floats(0.0, 1.0))
    fx = mu * draw(st.floats(2500.0, 7000.0))
    return [omega + e, domega, omega, fx, 1.0]


@st.composite
def boundary_point(draw, precision):
    """|e| exactly at the lock threshold (and one ulp either side), torque saturation at
    the dyno limit, the adhesion band just wider or narrower than it, enable at 0.5."""
    kind = draw(st.sampled_from(["lock", "saturation", "adhesion", "enable"]))
    y = draw(st.sampled_from([0.0, 37.5, 111.8, 733.0]) | st.floats(0.0, 1000.0))
    if precision == "f32":
        y = float(np.float32(y))
    if kind == "lock":
        lock = float(np.float32(LOCK)) if precision == "f32" else LOCK
        sign = draw(st.sampled_from([1.0, -1.0]))
        step = draw(st.sampled_from([0, 1, -1]))
        target = lock
        for _ in range(abs(step)):
            target = (float(np.nextafter(np.float32(target), np.float32(step * math.inf)))
                      if precision == "f32" else math.nextafter(target, step * math.inf))
        r = exact_difference_pair(y, sign * target, precision)
        return [r if r is not None else y + sign * target, 0.0, y, 2000.0, 1.0]
    if kind == "saturation":
        e = draw(st.floats(20.0, 500.0)) * draw(st.sampled_from([1.0, -1.0]))
        return [y + e, 0.0, y, 1.5 * TORQUE_MAX / LEVER, 1.0]
    if kind == "adhesion":
        band = draw(st.sampled_from([0.999, 1.0, 1.001, 0.2, 5.0])) * TORQUE_MAX / LEVER
        return [y + draw(st.floats(-30.0, 30.0)), draw(st.floats(-2000.0, 2000.0)), y, band, 1.0]
    en = draw(st.sampled_from([0.5, math.nextafter(0.5, 1.0), math.nextafter(0.5, 0.0), 0.0, -0.0, 1.0]))
    return [y + 0.5, 0.0, y, 2000.0, en]


#: the columns of the points above: the signals a speed controller is offered
COLUMNS = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable", "load_model")


def _with_load(point):
    """A point of the strategies above with a model DM load (the feedforward's input)."""
    return st.tuples(point, st.floats(-200.0, 200.0)).map(lambda pl: pl[0] + [pl[1]])


@st.composite
def bad_point(draw):
    row = draw(_with_load(operating_point()))
    for col in draw(st.sets(st.integers(0, 5), min_size=1, max_size=6)):
        row[col] = draw(BAD)
    return row


@st.composite
def sequence(draw, precision):
    """A run of segments, each a point held for 1-40 samples (so gains drift into their
    clamps and the state is held and recovers around bad values)."""
    point = _with_load(operating_point() | boundary_point(precision)) | bad_point()
    rows = []
    for _ in range(draw(st.integers(1, 8))):
        p = draw(point)
        rows += [list(p)] * draw(st.integers(1, 40))
    return np.array(rows, dtype=np.float64)


def _check(name, rows, precision):
    m = MODELS[name]
    cols = [COLUMNS.index(s.name) for s in m.inputs]
    vs = VectorSet(tuple(s.name for s in m.inputs), rows[:, cols], [("hypothesis", rows.shape[0])])
    ref = run_reference(m, vs, precision, params=params_of(m))
    got = model_build(m).run(vs, precision)
    cmp = compare_results(ref, got, step_labeler(vs))
    assert cmp.equal, cmp.summary() + f"\ninputs: {rows.tolist()}"


SETTINGS = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.mark.parametrize("name", SPEED)
@SETTINGS
@given(rows=sequence("f64"))
def test_hypothesis_sequences_f64(name, rows):
    _check(name, rows, "f64")


@pytest.mark.parametrize("name", SPEED)
@SETTINGS
@given(rows=sequence("f32"))
def test_hypothesis_sequences_f32(name, rows):
    _check(name, rows, "f32")
