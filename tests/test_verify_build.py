"""cffi host build of the generated C: flags, layout from the signal declarations, cache."""
import json
import shutil
import uuid

import pytest

from dynogen.verify import cbuild
from dynogen.verify.testing import generated_sources, interface, perturbed_copy


@pytest.fixture(scope="module")
def sources():
    return generated_sources()


@pytest.fixture(scope="module")
def build(sources):
    return cbuild.build(sources, cbuild.DEFAULT_TOOLCHAIN, iface=interface())


def test_every_compile_uses_the_numeric_flags(build):
    info = json.loads((build.path / "build.json").read_text())
    for flag in ("-std=c99", "-ffp-contract=off", "-fno-fast-math", "-O2"):
        assert flag in info["flags"]
    assert "-ffast-math" not in info["flags"]
    assert info["toolchain"] == "gcc -O2"


def test_struct_layout_comes_from_the_signal_declarations(build):
    ffi, iface = build.ffi, build.iface
    for p, size in (("f64", 8), ("f32", 4)):
        assert ffi.sizeof(f"dynogen_ctrl_state_{p}_t") == size * len(iface.elements("state"))
        assert ffi.sizeof(f"dynogen_ctrl_params_{p}_t") == size * len(iface.elements("params"))
        assert ffi.sizeof(f"dynogen_ctrl_in_{p}_t") == size * len(iface.inputs)
        fields = [f for f, _ in ffi.typeof(f"dynogen_ctrl_out_{p}_t").fields]
        assert fields == [s.name for s in iface.outputs]
        assert ffi.typeof(f"dynogen_ctrl_out_{p}_t").fields[-1][1].type.cname == "uint32_t"


def test_default_parameters_are_the_configuration(build):
    from dynogen.verify.reference import flat_params
    from dynogen.verify.testing import config_and_params

    _, params = config_and_params()
    for p in ("f64", "f32"):
        assert build.flat_params(p).tobytes() == flat_params(params, p).tobytes()


def test_a_build_is_reused_until_a_source_or_flag_changes(sources, build):
    again = cbuild.build(sources, cbuild.DEFAULT_TOOLCHAIN, iface=interface())
    assert again.reused and again.key == build.key and again.path == build.path
    o0 = cbuild.build(sources, cbuild.Toolchain("gcc", "-O0"), iface=interface())
    assert o0.key != build.key
    token = uuid.uuid4().hex            # a change never built before
    changed = perturbed_copy(sources, "dynogen_ctrl_f64.c", "void dynogen_ctrl_init_f64",
                             f"/* {token} */\nvoid dynogen_ctrl_init_f64")
    rebuilt = cbuild.build(changed, cbuild.DEFAULT_TOOLCHAIN, iface=interface())
    assert rebuilt.key != build.key and not rebuilt.reused
    assert rebuilt.path.parent == cbuild.BUILD_ROOT
    assert token in (rebuilt.path / "dynogen_ctrl_f64.c").read_text()
    shutil.rmtree(rebuilt.path)          # do not keep one-off builds


def test_missing_compiler_is_an_error_not_a_skip(sources):
    with pytest.raises(cbuild.ToolMissing, match="not installed"):
        cbuild.build(sources, cbuild.Toolchain("dynogen-no-such-cc", "-O2"), iface=interface())


def test_missing_sources_are_named(tmp_path):
    with pytest.raises(cbuild.BuildError, match="dynogen_ctrl_f64.c"):
        cbuild.build(cbuild.Sources(tmp_path, cbuild.C_SRC), iface=interface())


def test_the_matrix_has_gcc_and_clang_at_three_levels():
    names = [tc.name for tc in cbuild.MATRIX]
    assert names == ["gcc -O0", "gcc -O2", "gcc -O3", "clang -O0", "clang -O2", "clang -O3"]
