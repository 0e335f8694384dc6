"""ASan + UBSan (with float-divide-by-zero and float-cast-overflow) over every model's
vector set (the default model's whole set with gcc and clang, the others their reduced
set with clang)."""
import re

import pytest

from dynogen import registry
from dynogen.verify import sanitize
from dynogen.verify.suite import QUICK_SCALE
from dynogen.verify.testing import config_and_params, generated_sources, model_vectors, params_of, \
    perturbed_copy

DEFAULT = registry.get(registry.DEFAULT)
MODELS = {m.name: m for m in registry.models()}
CFG, PARAMS = config_and_params(DEFAULT)


@pytest.fixture(scope="module")
def vectors():
    return model_vectors(DEFAULT)


#: the default model with gcc and clang; the others with clang (`dynogen verify --quick`
#: takes gcc, the full run both compilers for every model; clang builds the DVRRT's
#: sanitized 3 600-line step in about 3 s, gcc in about 17)
RUNS = [(m.name, p, cc) for m in registry.models() for p in m.precisions
        for cc in (("gcc", "clang") if m.name == DEFAULT.name else ("clang",))]


@pytest.mark.parametrize("name, precision, cc", RUNS)
def test_whole_vector_set_is_clean_and_bit_identical(name, precision, cc):
    m = MODELS[name]
    vs = model_vectors(m, 1.0 if name == DEFAULT.name else QUICK_SCALE)
    res = sanitize.run_sanitized(m, generated_sources(), vs, precision, cc, None, params_of(m))
    assert "-fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow" in res["flags"]
    assert res["exit_status"] == 0, res["sanitizer_output"]
    assert res["sanitizer_output"].strip() == ""
    assert res["clean"]
    assert res["bit_identical_to_reference"], res.get("comparison")
    assert res["steps"] == vs.n_steps


def test_a_division_by_zero_is_caught(vectors):
    src = generated_sources()
    c_name = src.source(DEFAULT, "f64").name
    text = (src.generated / c_name).read_text()
    line = next(ln for ln in text.splitlines() if re.search(r"= \w+ / par_rbf_speed_scale;", ln))
    bad = perturbed_copy(src, c_name, line,
                         line.replace("/ par_rbf_speed_scale;", "/ (par_rbf_speed_scale - par_rbf_speed_scale);"))
    res = sanitize.run_sanitized(DEFAULT, bad, vectors.head(1500), "f64", "gcc", None, PARAMS)
    assert not res["clean"]
    assert res["exit_status"] != 0
    assert "division by zero" in res["sanitizer_output"]


def test_an_out_of_bounds_read_is_caught(vectors):
    src = generated_sources()
    bad = perturbed_copy(src, src.source(DEFAULT, "f64").name, "S->state.w[0];",
                         "S->state.w[0 - 1 + 1 * 1 - 1 + 6 * 12];")
    res = sanitize.run_sanitized(DEFAULT, bad, vectors.head(100), "f64", "gcc", None, PARAMS)
    assert not res["clean"]
    assert "AddressSanitizer" in res["sanitizer_output"] or "out of bounds" in res["sanitizer_output"]


def test_the_runner_refuses_another_models_vectors(tmp_path):
    """The runner checks the vector file's column names against the model's inputs."""
    import subprocess

    from dynogen.verify.testing import layout
    from dynogen.verify.vectors import write_vectors

    other = next(m for m in MODELS.values() if [s.name for s in m.inputs] != [s.name for s in DEFAULT.inputs])
    exe = sanitize.build_standalone(generated_sources(), layout(DEFAULT), "f64", tmp_path, flags=("-O0",))
    vec = write_vectors(tmp_path / "v.dgv", model_vectors(other, QUICK_SCALE).head(10), "f64")
    proc = subprocess.run([str(exe), str(vec), str(tmp_path / "r.dgr")], capture_output=True, text=True)
    assert proc.returncode == 2 and "vector file" in proc.stderr
