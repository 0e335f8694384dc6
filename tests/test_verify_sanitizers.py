"""ASan + UBSan (with float-divide-by-zero and float-cast-overflow) over the whole vector set."""
import re

import pytest

from dynogen.verify import sanitize
from dynogen.verify.reference import run_reference
from dynogen.verify.testing import config_and_params, generated_sources, perturbed_copy
from dynogen.verify.vectors import generate_vectors

CFG, PARAMS = config_and_params()


@pytest.fixture(scope="module")
def vectors():
    return generate_vectors(CFG)


@pytest.mark.parametrize("precision, cc", [("f64", "gcc"), ("f32", "gcc"), ("f64", "clang"),
                                           ("f32", "clang")])
def test_whole_vector_set_is_clean_and_bit_identical(vectors, precision, cc):
    ref = run_reference(vectors, precision, params=PARAMS)
    res = sanitize.run_sanitized(generated_sources(), vectors, precision, cc, ref, PARAMS, CFG)
    assert "-fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow" in res["flags"]
    assert res["exit_status"] == 0, res["sanitizer_output"]
    assert res["sanitizer_output"].strip() == ""
    assert res["clean"]
    assert res["bit_identical_to_reference"], res.get("comparison")
    assert res["steps"] == vectors.n_steps


def test_a_division_by_zero_is_caught(vectors):
    src = generated_sources()
    text = (src.generated / "dynogen_ctrl_f64.c").read_text()
    line = next(ln for ln in text.splitlines() if re.search(r"= \w+ / par_rbf_speed_scale;", ln))
    bad = perturbed_copy(src, "dynogen_ctrl_f64.c", line,
                         line.replace("/ par_rbf_speed_scale;", "/ (par_rbf_speed_scale - par_rbf_speed_scale);"))
    res = sanitize.run_sanitized(bad, vectors.head(1500), "f64", "gcc", None, PARAMS, CFG)
    assert not res["clean"]
    assert res["exit_status"] != 0
    assert "division by zero" in res["sanitizer_output"]


def test_an_out_of_bounds_read_is_caught(vectors):
    src = generated_sources()
    bad = perturbed_copy(src, "dynogen_ctrl_f64.c", "S->state.w[0];", "S->state.w[0 - 1 + 1 * 1 - 1 + 6 * 12];")
    res = sanitize.run_sanitized(bad, vectors.head(100), "f64", "gcc", None, PARAMS, CFG)
    assert not res["clean"]
    assert "AddressSanitizer" in res["sanitizer_output"] or "out of bounds" in res["sanitizer_output"]
