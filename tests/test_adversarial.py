"""A short adversarial run (the long one: benchmarks/adversarial_run.py): hostile but
valid input sequences through the generated C (f64, f32) and the Python reference; the
state stays finite, the torque inside its limits, the C equal to the reference; the
checker itself catches what it must."""
import math

import numpy as np
import pytest

from dynogen import registry
from dynogen.config import load_config
from dynogen.controller.input_guard import STATUS_STATE_RESET
from dynogen.model import input_ranges
from dynogen.verify import adversarial
from dynogen.verify.testing import generated_sources, model_build
from dynogen.verify.vectors import VectorSet

CFG = load_config()
MODELS = [registry.get("snpi-rbf"), registry.get("snpi-rbf-ff")]
#: 8 sequences of 2500 samples: 2e4 C steps per model and precision
EXAMPLES, STEPS = 8, 2500
#: the Python reference on the first 200 samples of every other sequence (it is slow)
REF_STEPS = 200


@pytest.fixture(scope="module")
def builds():
    sources = generated_sources(tuple(MODELS))
    return {m.name: model_build(m, sources=sources) for m in MODELS}


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_a_short_adversarial_run_keeps_the_state_finite_and_the_torque_in_its_limits(builds, model):
    params = model.params_from_config(CFG)
    b = builds[model.name]
    camp = adversarial.run_campaign(model, {"f64": b, "f32": b}, params, EXAMPLES, STEPS,
                                    reference_every=2, reference_steps=REF_STEPS,
                                    derandomize=True)
    assert camp.passed, camp.failures[-1:] or camp.as_dict()
    for p in ("f64", "f32"):
        c, py = camp.c[p], camp.python[p]
        assert c.steps >= EXAMPLES * STEPS and py.steps >= (EXAMPLES // 2) * REF_STEPS
        assert c.nonfinite_state_steps == 0 and c.torque_out_of_limits == 0
        assert camp.reference_mismatches[p] == 0
        # the hostile inputs move the network: every group seen, some far from Table III
        assert set(c.worst_abs) >= {"kp", "ki", "xi", "rbf_x", "w", "b", "c"}
        assert c.worst_norm["w"] > 2.0 * math.sqrt(sum(w * w for w in params["w_initial"]))
        assert 0.0 < c.worst_share            # the largest health index seen
    assert camp.worst_example["sequence"]["lengths"]


def _sequence(model, params, names, rows):
    return VectorSet(names, rows, [("case", rows.shape[0])])


def test_the_sequences_stay_inside_the_declared_ranges():
    from hypothesis import given, settings

    model = MODELS[1]
    params = model.params_from_config(CFG)
    ranges = input_ranges(model, params)
    names = tuple(s.name for s in model.inputs)

    @settings(max_examples=15, deadline=None, database=None)
    @given(adversarial.sequences(model, params, 3000))
    def check(seq):
        rows = seq.rows(names, ranges, float(params["ts"]), float(params["lock_error"]))
        assert rows.shape == (3000, len(names)) and np.isfinite(rows).all()
        for i, name in enumerate(names):
            lo, hi = ranges[name]
            assert rows[:, i].min() >= lo and rows[:, i].max() <= hi, name
            # in float32 as well (what the f32 build reads)
            r32 = rows[:, i].astype(np.float32)
            assert r32.min() >= np.float32(lo) and r32.max() <= np.float32(hi)
    check()


def test_the_checker_counts_what_it_must(builds):
    """A run with a NaN state, a torque beyond its limit, a torque outside the band and
    a non-zero torque while disabled is counted as such (so a passing run means something)."""
    model = MODELS[0]
    params = model.params_from_config(CFG)
    names = tuple(s.name for s in model.inputs)
    rows = np.tile([[50.0, 0.0, 49.5, 2000.0, 1.0]], (6, 1))
    rows[4, names.index("enable")] = 0.0
    res = builds[model.name].run(_sequence(model, params, names, rows), "f64", params)
    tally = adversarial.Tally()
    v = adversarial.check_run(res, rows, names, params, STATUS_STATE_RESET, tally)
    assert v["nonfinite_state"] == v["torque_out_of_limits"] == v["torque_out_of_band"] == 0
    res.state[1, 0] = np.nan
    res.outputs["torque_cmd"][2] = 1.5 * params["torque_max"]
    lo, hi = adversarial.torque_band(rows, names, params)
    res.outputs["torque_cmd"][3] = hi[3] + 1.0
    res.outputs["torque_cmd"][4] = 0.25
    v = adversarial.check_run(res, rows, names, params, STATUS_STATE_RESET, tally)
    assert v["nonfinite_state"] == 1 and v["torque_out_of_limits"] == 1
    assert v["torque_out_of_band"] == 2 and v["torque_not_zero_when_off"] == 1
    assert tally.steps == 12


def test_hypothesis_finds_a_sequence_that_fires_the_reset_under_tight_bounds(builds):
    """With the coverage campaign's tight bounds the search finds a hostile sequence that
    fires the reset (not shrunk here: the benchmark shrinks); the C and the reference
    agree on it."""
    from dynogen.verify.reference import compare_results, run_reference

    model = MODELS[0]
    (_name, _desc, tight), = model.coverage_params(CFG)
    seq = adversarial.first_reset(model, builds[model.name], tight, 600, max_examples=40,
                                  shrink=False)
    assert seq is not None
    names = tuple(s.name for s in model.inputs)
    rows = seq.rows(names, input_ranges(model, tight), float(tight["ts"]),
                    float(tight["lock_error"]))
    vs = _sequence(model, tight, names, rows)
    ref = run_reference(model, vs, "f64", params=tight)
    assert np.any(ref.outputs["status"] & STATUS_STATE_RESET)
    assert compare_results(ref, builds[model.name].run(vs, "f64", tight)).equal
