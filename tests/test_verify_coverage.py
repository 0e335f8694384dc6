"""Decision coverage: every select of every model's generated step taken both ways by
its vector set (the default model's whole set; the others their reduced set)."""
import numpy as np
import pytest

from dynogen import registry
from dynogen.verify import coverage, faults, instrument, intervals
from dynogen.verify.suite import QUICK_SCALE
from dynogen.verify.testing import (config_and_params, generated_sources, model_build,
                                    model_vectors, params_of)

DEFAULT = registry.get(registry.DEFAULT)
MODELS = {m.name: m for m in registry.models()}
PAIRS = [(m.name, p) for m in registry.models() for p in m.precisions]
CFG, PARAMS = config_and_params(DEFAULT)


@pytest.fixture(scope="module")
def sources():
    return generated_sources()


@pytest.fixture(scope="module")
def instrumented(sources):
    return model_build(DEFAULT, instrument=True)


@pytest.fixture(scope="module")
def vectors():
    return model_vectors(DEFAULT)


_CAMPAIGNS: dict = {}


def campaign(name, precision):
    if (name, precision) not in _CAMPAIGNS:
        m = MODELS[name]
        vs = model_vectors(m, 1.0 if name == DEFAULT.name else QUICK_SCALE)
        _CAMPAIGNS[(name, precision)] = coverage.campaign(model_build(m, instrument=True), vs,
                                                          precision, params_of(m), cfg=CFG)
    return _CAMPAIGNS[(name, precision)]


@pytest.fixture(scope="module")
def campaigns():
    return {p: campaign(DEFAULT.name, p) for p in ("f64", "f32")}


@pytest.mark.parametrize("name, precision", PAIRS)      # every model, none exempted
def test_every_select_is_taken_both_ways(name, precision):
    cov = campaign(name, precision)
    assert cov.passed, cov.summary()
    assert not cov.gaps() and not cov.errors
    assert len(cov.selects) > (30 if name == DEFAULT.name else 2)
    # every run of the campaign is itself bit-identical to the reference
    assert cov.runs_equal, cov.runs
    if name == DEFAULT.name:               # the configured parameters, three stress sets and
        assert len(cov.runs) == 4 + len(DEFAULT.coverage_params(CFG))   # the model's own
    # no select is dead either: even the strict gate, which accepts no exemption, passes
    assert cov.infeasible() == []
    strict = coverage.Coverage(cov.precision, cov.decisions, cov.steps, cov.file, cov.runs, strict=True)
    assert strict.passed


def test_each_dvrrt_corner_set_takes_a_way_no_other_run_takes():
    """The DVRRT's corner sets (plant.dvrrt_exercise.corner_params, each with its own
    short drive) are each the only run of the campaign that takes some select one way:
    none is dead weight, and without any of them the gate fails."""
    from dynogen.plant import dvrrt_exercise

    cov = campaign("dvrrt", "f64")
    corners = [name for name, *_ in dvrrt_exercise.corner_params(CFG)]
    assert len(corners) == 6 and set(corners) <= {r["name"] for r in cov.runs}
    for run in cov.runs:
        if run["name"] in corners:
            assert run["inputs"].startswith("own drives from reset: ") and run["steps"] <= 2000, run
    for name in corners:
        exclusive = [d["line"] for d in cov.selects for way in (0, 1)
                     if d["runs"][name][way] > 0 and
                     all(counts[way] == 0 for other, counts in d["runs"].items() if other != name)]
        assert exclusive, name


def test_the_corner_sets_are_valid_configurations():
    """The corner sets change configuration fields only within the schema's ranges: the
    check refuses a value beyond a range end and accepts the ends themselves."""
    from dynogen.plant import dvrrt_exercise

    for bad in ({"tyre.slip_ratio_limit": 1.0 + 1e-9}, {"tyre.slip_speed_floor": 0.0},
                {"driver.integral_limit": -1.0}, {"tyre.mu_nominal": 0.0}):
        with pytest.raises(ValueError, match="outside its range"):
            dvrrt_exercise.configured(CFG, bad)
    p = dvrrt_exercise.configured(CFG, {"tyre.slip_ratio_limit": 1.0, "driver.integral_limit": 0.0})
    assert p["slip_ratio_limit"] == 1.0 and p["integral_limit"] == 0.0
    assert p["cx"] == params_of(MODELS["dvrrt"])["cx"]         # the rest as configured


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("name", [m.name for m in registry.speed_controllers()])
def test_the_speed_controllers_decisions_are_all_there_and_covered(name, precision):
    cats = campaign(name, precision).by_category()
    for cat in ("torque saturation clamp", "dyno limit / adhesion band (32)",
                "fault path: input range check / sanitising",
                "fault/disabled path: run, or hold the state", "conditional integration (anti-windup)",
                "status word bits"):
        assert cat in cats, (cat, sorted(cats))
        assert cats[cat]["both_ways"] == cats[cat]["selects"], (cat, cats[cat])


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_decisions_of_the_issue_are_all_there_and_covered(campaigns, precision):
    """The default model (snpi-rbf): the SNPI-RBF's own decisions too."""
    cats = campaigns[precision].by_category()
    assert "other" not in cats, [d["code"] for d in campaigns[precision].selects if d["category"] == "other"]
    for name in ("tuning lock: gains inherited", "gain clamp [min, max]", "torque saturation clamp",
                 "dyno limit / adhesion band (32)", "fault path: input range check / sanitising",
                 "fault/disabled path: run, or hold the state", "conditional integration (anti-windup)",
                 "status word bits"):
        assert name in cats, (name, sorted(cats))
        assert cats[name]["both_ways"] == cats[name]["selects"], (name, cats[name])
    # the tuning lock itself is a condition: seen true and false
    lock = [d for d in campaigns[precision].conditions if d["category"] == "tuning lock |e| > lock_error"]
    assert lock and all(d["true"] and d["false"] for d in lock)


def test_counts_match_an_independent_count_from_the_reference(instrumented, vectors):
    """The tuning-lock select count equals the steps where the Python reference runs
    (valid, enabled) and |e| > lock_error: the instrumentation counts the real thing."""
    from dynogen.verify.reference import run_reference

    cov, _ = coverage.measure(instrumented, vectors, "f64")
    ref = run_reference(DEFAULT, vectors, "f64", params=PARAMS)
    locked = (ref.outputs["status"] & 1) != 0
    valid, enabled = faults.input_validity(DEFAULT, vectors, "f64", PARAMS)
    run = valid & enabled
    # the run-or-hold decision (a select per state element, or one `if`) is true exactly on
    # the steps where the reference runs: valid and enabled inputs
    run_decisions = [d for d in cov.selects if d["category"] == "fault/disabled path: run, or hold the state"]
    assert run_decisions
    for d in run_decisions:
        assert d["true"] == np.count_nonzero(run) and d["false"] == vectors.n_steps - np.count_nonzero(run)
    # the tuning-lock select: evaluated on every step or on every running step, and true at
    # least on the running steps the reference reports as locked
    lock_select = next(d for d in cov.selects if d["category"] == "tuning lock: gains inherited")
    assert lock_select["true"] + lock_select["false"] in (vectors.n_steps, np.count_nonzero(run))
    assert np.count_nonzero(locked & run) <= lock_select["true"]


def test_a_vector_set_without_bad_values_fails_the_gate(instrumented, vectors):
    head = vectors.head(1200)                  # the first closed-loop-like sequence only
    assert head.n_steps <= 1200
    cov, _ = coverage.measure(instrumented, head, "f64")
    assert not cov.passed
    missing = {d["category"] for d in cov.gaps()}
    assert "fault path: input range check / sanitising" in missing
    assert "NEVER" in cov.summary()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_instrumentation_keeps_the_code_otherwise_unchanged(sources, name):
    m = MODELS[name]
    p = m.precisions[0]
    text = sources.source(m, p).read_text()
    new, decisions = instrument.instrument_source(text, p, m.c_prefix)
    hit = f"{m.c_prefix}_cov_hit_{p}("
    assert len(decisions) > (60 if name == DEFAULT.name else 3)
    changed = [d["line"] for d in decisions]
    old_lines, new_lines = text.split("\n"), new.split("\n")
    prologue = len(new_lines) - len(old_lines)
    assert prologue > 0
    first_inc = max(i for i, ln in enumerate(old_lines) if ln.startswith("#include"))
    for i, ln in enumerate(old_lines):
        j = i if i <= first_inc else i + prologue
        if (i + 1) in changed:
            assert hit in new_lines[j]
            assert new_lines[j].replace(hit, "").count("(") == ln.count("(")
        else:
            assert new_lines[j] == ln


# ---------------------------------------------------------------------------------------
# the interval analysis that separates dead code from gaps of the vector set
# ---------------------------------------------------------------------------------------
def _step(body: str) -> str:
    return ("void dynogen_ctrl_step_f64(dynogen_ctrl_f64_t *S, const dynogen_ctrl_in_f64_t *in,\n"
            "                           dynogen_ctrl_out_f64_t *out)\n{\n" + body + "\n}\n")


def test_intervals_prove_a_square_nonnegative_and_nothing_feasible():
    text = _step("""
    const float64_t in_x = in->omega_ref;
    const float64_t par_b = S->params.ts;
    const float64_t t1 = in_x * in_x;
    const float64_t t2 = par_b * par_b;
    const float64_t t3 = 2.0 * t2;
    const float64_t t4 = t1 / t3;
    const float64_t t5 = -t4;
    const bool c6 = ((-708.0) < t5);
    const float64_t t7 = dynogen_sel_f64(c6, t5, (-708.0));
    const bool c8 = (t7 < 709.0);
    const bool c9 = (in_x < 709.0);
    const float64_t t10 = in_x * par_b;
    const bool c11 = ((-1.0) < t10);
    const bool c12 = (t1 < 0.0);""")
    proved = intervals.constant_conditions(text, "f64")
    assert proved["c8"]["value"] is True
    assert proved["c12"]["value"] is False          # a square is never below zero
    assert "c6" not in proved and "c9" not in proved and "c11" not in proved


def test_intervals_keep_nan_and_the_sign_of_zero():
    text = _step("""
    const float64_t in_x = in->omega_ref;
    const float64_t t1 = in_x * in_x;
    const float64_t t2 = -t1;
    const bool c3 = (t2 < 0.0);
    const bool c4 = (t2 <= 0.0);
    const float64_t t5 = t1 - t1;
    const bool c6 = (t5 <= 0.0);""")
    proved = intervals.constant_conditions(text, "f64")
    assert "c3" not in proved                        # -(+0) = -0 is not < 0
    assert "c4" not in proved                        # x = NaN gives NaN, and NaN <= 0 is false
    assert "c6" not in proved                        # inf - inf = NaN


def test_intervals_keep_the_zeros_of_an_unbounded_product():
    """x * 0.0 of an unbounded x is a zero (or NaN): the corners inf * 0 are NaN, and the
    zeros next to them must stay in the interval (no proof that 1.0 < x * 0.0 / y)."""
    text = _step("""
    const float64_t in_x = in->omega_ref;
    const float64_t par_y = S->params.ts;
    const float64_t t1 = in_x * 0.0;
    const float64_t t2 = t1 + in_x;
    const float64_t t3 = t2 / par_y;
    const bool c4 = (1.0 < t3);
    const bool c5 = (t1 < 0.0);
    const bool c6 = (t1 <= 0.0);""")
    proved = intervals.constant_conditions(text, "f64")
    assert "c4" not in proved and "c6" not in proved        # NaN: not always true either
    assert proved["c5"]["value"] is False                      # a zero is never below zero


def test_a_wrong_proof_is_reported(instrumented, vectors):
    cov, _ = coverage.measure(instrumented, vectors.head(1200), "f64")
    d = next(d for d in cov.selects if d["true"] and d["false"])
    coverage.apply_proofs(cov, {d["condition"]: {"value": True, "why": "deliberately wrong"}})
    assert cov.errors and "interval proof wrong" in cov.errors[0]
    assert not cov.passed
