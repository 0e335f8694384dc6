"""cffi host build of every model's generated C: flags, layout from the signal
declarations, one extension per model, the build cache."""
import json
import shutil
import uuid

import pytest

from dynogen import registry
from dynogen.verify import cbuild
from dynogen.verify.reference import flat_params
from dynogen.verify.testing import generated_sources, layout, model_build, params_of, perturbed_copy

MODELS = registry.models()
DEFAULT = registry.get(registry.DEFAULT)


@pytest.fixture(scope="module")
def sources():
    return generated_sources()


@pytest.fixture(scope="module")
def builds():
    return {m.name: model_build(m) for m in MODELS}


def test_every_compile_uses_the_numeric_flags(builds):
    for name, b in builds.items():
        info = json.loads((b.path / "build.json").read_text())
        for flag in ("-std=c99", "-ffp-contract=off", "-fno-fast-math", "-O2"):
            assert flag in info["flags"]
        assert "-ffast-math" not in info["flags"]
        assert info["toolchain"] == "gcc -O2"
        assert info["model"] == name and info["c_prefix"] == b.prefix


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_struct_layout_comes_from_the_signal_declarations(builds, model):
    b = builds[model.name]
    ffi, lay = b.ffi, b.layout
    for p, size in (("f64", 8), ("f32", 4)):
        if p not in model.precisions:
            continue
        assert ffi.sizeof(b.ctype("state", p)) == size * len(lay.state_elements)
        assert ffi.sizeof(b.ctype("params", p)) == size * len(lay.param_elements)
        assert ffi.sizeof(b.ctype("in", p)) == size * len(lay.inputs)
        fields = [f for f, _ in ffi.typeof(b.ctype("out", p)).fields]
        assert fields == list(lay.output_names)
        for name, kind in zip(lay.output_names, lay.output_kinds):
            ctype = dict(ffi.typeof(b.ctype("out", p)).fields)[name].type.cname
            assert ctype == ("uint32_t" if kind == "u" else {"f64": "double", "f32": "float"}[p])


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_default_parameters_are_the_configuration(builds, model):
    params = params_of(model)
    for p in model.precisions:
        assert builds[model.name].flat_params(p).tobytes() == flat_params(model, params, p).tobytes()


def test_one_extension_per_model_keyed_by_its_prefix(builds):
    keys = {b.key for b in builds.values()}
    assert len(keys) == len(builds)
    for b in builds.values():
        assert b.path.name.startswith(f"{b.prefix}-")
        assert b.precisions == b.model.precisions
        for p in b.precisions:                         # both precisions in one module
            assert b.fn("step", p) and b.fn("harness_run", p)


def test_a_build_is_reused_until_a_source_or_flag_changes(sources, builds):
    build = builds[DEFAULT.name]
    again = model_build(DEFAULT)
    assert again.reused and again.key == build.key and again.path == build.path
    o0 = model_build(DEFAULT, cbuild.Toolchain("gcc", "-O0"))
    assert o0.key != build.key
    token = uuid.uuid4().hex            # a change never built before
    c_name = sources.source(DEFAULT, "f64").name
    init = f"void {DEFAULT.c_prefix}_init_f64"
    changed = perturbed_copy(sources, c_name, init, f"/* {token} */\n{init}")
    rebuilt = model_build(DEFAULT, sources=changed)
    assert rebuilt.key != build.key and not rebuilt.reused
    assert rebuilt.path.parent == cbuild.BUILD_ROOT
    assert token in (rebuilt.path / c_name).read_text()
    shutil.rmtree(rebuilt.path)          # do not keep one-off builds


def test_missing_compiler_is_an_error_not_a_skip(sources):
    with pytest.raises(cbuild.ToolMissing, match="not installed"):
        model_build(DEFAULT, cbuild.Toolchain("dynogen-no-such-cc", "-O2"))


def test_missing_sources_are_named(tmp_path):
    with pytest.raises(cbuild.BuildError, match=f"{DEFAULT.c_prefix}_f64.c"):
        cbuild.build(DEFAULT, cbuild.Sources(tmp_path, cbuild.C_SRC), layout=layout(DEFAULT))


def test_build_takes_a_model():
    with pytest.raises(TypeError, match="Model"):
        cbuild.build(generated_sources())


def test_the_matrix_has_gcc_and_clang_at_three_levels():
    names = [tc.name for tc in cbuild.MATRIX]
    assert names == ["gcc -O0", "gcc -O2", "gcc -O3", "clang -O0", "clang -O2", "clang -O3"]


def test_one_cffi_declaration_of_the_generated_api():
    """codegen.compilers.cffi_cdef is the declaration both cffi users take (the codegen
    tests' ABI-mode libraries and these API-mode extensions)."""
    from dynogen.codegen import compilers

    for m in MODELS:
        lay = layout(m)
        p = m.precisions[0]
        text = cbuild.cdef(lay, (p,))
        assert compilers.cffi_cdef(m, lay.iface, p) in text
        assert f"void {m.c_prefix}_in_from_values_{p}(" in text
        assert f"{m.c_prefix}_harness_run_{p}(" in text
