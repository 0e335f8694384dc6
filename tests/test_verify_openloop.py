"""Open-loop back-to-back: generated C against the Python reference, 0 ULP.

The vector set of dynogen.verify.vectors, plus hypothesis strategies over the
operating ranges of the three scenarios, the decision boundaries and bad values.
"""
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynogen.verify import backtoback, cbuild
from dynogen.verify.reference import compare_results, run_reference, step_labeler
from dynogen.verify.testing import config_and_params, generated_sources, interface, perturbed_copy
from dynogen.verify.vectors import (INPUT_NAMES, NAN_PATTERNS, VectorSet, exact_difference_pair,
                                    generate_vectors)

CFG, PARAMS = config_and_params()
LOCK = PARAMS["lock_error"]
TORQUE_MAX = PARAMS["torque_max"]
LEVER = PARAMS["adhesion_lever"]
OMEGA_LIMIT = PARAMS["omega_limit"]


@pytest.fixture(scope="module")
def sources():
    return generated_sources()


@pytest.fixture(scope="module")
def build(sources):
    return cbuild.build(sources, cbuild.DEFAULT_TOOLCHAIN, iface=interface())


@pytest.fixture(scope="module")
def vectors():
    return generate_vectors(CFG)


@pytest.fixture(scope="module")
def references(vectors):
    return {p: run_reference(vectors, p, params=PARAMS) for p in ("f64", "f32")}


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_vector_set_is_bit_identical(build, vectors, references, precision):
    ol = backtoback.open_loop(build, vectors, precision, references[precision])
    assert ol.equal, ol.comparison.summary()
    assert ol.comparison.max_ulp == 0
    n_signals = len(build.iface.outputs) + len(build.iface.elements("state"))
    assert len(ol.comparison.signals) == n_signals
    assert all(s.values == vectors.n_steps for s in ol.comparison.signals)


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_compiler_matrix_gives_the_same_bits(sources, vectors, references, precision):
    builds = cbuild.build_matrix(sources, (precision,), interface())
    m = backtoback.compiler_matrix(builds, vectors, precision, references[precision])
    assert set(m["toolchains"]) == {tc.name for tc in cbuild.MATRIX}
    for name, row in m["toolchains"].items():
        assert row["equal_to_reference"], (name, row["summary"])
        assert row["same_bytes_as"] == "gcc -O0", name
    assert m["all_equal"]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_fault_behaviour_on_the_vector_set(build, vectors, precision):
    """input_guard: NaN/Inf/out of range -> INPUT_FAULT alone, +0.0 torque, state held;
    no NaN/Inf in any state or output; recovery on the next valid sample."""
    got = backtoback.run_c(build, vectors, precision)
    fb = backtoback.fault_behaviour(vectors, got, PARAMS)
    assert fb["passed"], fb
    assert fb["fault_steps"] > 100 and fb["recovery_steps"] > 50 and fb["disabled_steps"] > 10


def test_f32_against_f64_is_measured(build, vectors, references):
    keep = backtoback.comparable_steps(vectors, PARAMS)
    assert 0.5 * vectors.n_steps < keep.sum() < vectors.n_steps
    got32 = backtoback.run_c(build, vectors, "f32")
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
    bad = perturbed_copy(sources, "dynogen_ctrl_f64.c", "= 0.16666666666666602 + ",
                         "= 0.16666666666666600 + ")
    b = cbuild.build(bad, cbuild.DEFAULT_TOOLCHAIN, ("f64",), interface())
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
    text = (sources.generated / "dynogen_ctrl_f32.c").read_text()
    pattern = re.compile(r"(dynogen_sel_f32\((\w+), |(\w+) \? )st_kp(, | : )(\w+)")
    line = next(ln for ln in text.splitlines() if pattern.search(ln) and "st_kp" in ln.split(" = ")[1])
    m = pattern.search(line)
    swapped = line.replace(m.group(0), f"{m.group(1)}{m.group(5)}{m.group(4)}st_kp")
    assert swapped != line
    bad = perturbed_copy(sources, "dynogen_ctrl_f32.c", line, swapped)
    b = cbuild.build(bad, cbuild.DEFAULT_TOOLCHAIN, ("f32",), interface())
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


@st.composite
def bad_point(draw):
    row = draw(operating_point())
    for col in draw(st.sets(st.integers(0, 4), min_size=1, max_size=5)):
        row[col] = draw(BAD)
    return row


@st.composite
def sequence(draw, precision):
    """A run of segments, each a point held for 1-40 samples (so gains drift into their
    clamps and the state is held and recovers around bad values)."""
    point = operating_point() | boundary_point(precision) | bad_point()
    rows = []
    for _ in range(draw(st.integers(1, 8))):
        p = draw(point)
        rows += [list(p)] * draw(st.integers(1, 40))
    return np.array(rows, dtype=np.float64)


def _check(build, rows, precision):
    vs = VectorSet(INPUT_NAMES, rows, [("hypothesis", rows.shape[0])])
    ref = run_reference(vs, precision, params=PARAMS)
    got = backtoback.run_c(build, vs, precision)
    cmp = compare_results(ref, got, step_labeler(vs))
    assert cmp.equal, cmp.summary() + f"\ninputs: {rows.tolist()}"


SETTINGS = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@SETTINGS
@given(rows=sequence("f64"))
def test_hypothesis_sequences_f64(build, rows):
    _check(build, rows, "f64")


@SETTINGS
@given(rows=sequence("f32"))
def test_hypothesis_sequences_f32(build, rows):
    _check(build, rows, "f32")
