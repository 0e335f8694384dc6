"""The portable elementary functions through the code generator: a probe model
(tests/data/elementary_probe.py: sin, cos, atan, sqrt, floor, |x|, the remainder) is
traced, emitted, compiled strictly, gated (no libm symbol, MISRA) and run against the
float reference bit for bit, NaN and +-0 included, in both precisions and at -O0 and -O2
with gcc and clang.
"""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dynogen.codegen import compilers as C
from dynogen.codegen.emit import CodegenError
from dynogen.config import load_config

import model_gates as G

_spec = importlib.util.spec_from_file_location(
    "elementary_probe", Path(__file__).parent / "data" / "elementary_probe.py")
probe = importlib.util.module_from_spec(_spec)
sys.modules["elementary_probe"] = probe
_spec.loader.exec_module(probe)

CFG = load_config()


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory):
    return G.generate_c(probe.MODEL, CFG, tmp_path_factory.mktemp("probe") / "c")


def _rows(precision: str) -> list[tuple[float, float]]:
    rng = np.random.default_rng(5)
    xs = [0.0, -0.0, 1.0, -1.0, math.pi / 4, 0.5, 7.0 / 16, 11.0 / 16, 19.0 / 16, 39.0 / 16,
          1e-300, 5e-324, -5e-324, 1e300, -1e300, math.inf, -math.inf, math.nan, 2.0 ** 52]
    xs += list(rng.uniform(-0.7, 0.7, 300)) + list(rng.uniform(-4.0, 4.0, 300))
    xs += list(rng.uniform(-1e4, 1e4, 200)) + list(rng.uniform(-60.0, 60.0, 200))
    xs += list(np.round(rng.uniform(-100.0, 100.0, 100)) + 0.5)
    ys = list(rng.uniform(-1e3, 1e3, len(xs)))
    ys[:4] = [0.0, -0.0, math.inf, math.nan]
    if precision == "f32":
        xs = [float(np.float32(x)) if abs(x) < 3e38 else x for x in xs]
        ys = [float(np.float32(y)) for y in ys]
    return list(zip(xs, ys))


def test_the_step_calls_only_the_helpers_of_dynogen_math(c_dir):
    import re
    for precision in ("f64", "f32"):
        text = (c_dir / f"elementary_probe_{precision}.c").read_text()
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        assert f"dynogen_sqrt_inline_{precision}(" in code
        calls = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", code)) - {"if", "sizeof", "return"}
        assert all(name.startswith(("dynogen_", "elementary_probe_")) for name in calls), calls


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("cc,opt", [("gcc", "-O0"), ("gcc", "-O2"), ("clang", "-O0"), ("clang", "-O2")])
@pytest.mark.filterwarnings("ignore:invalid value encountered")
@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_c_equals_the_reference_bit_for_bit(c_dir, tmp_path, precision, cc, opt):
    ffi, lib, iface = G.load(probe.MODEL, CFG, c_dir, precision, tmp_path, opt=opt, cc=cc)
    params = probe.MODEL.params_from_config(CFG)
    rows = _rows(precision)
    with np.errstate(all="ignore"):
        ref = G.run_python(probe.MODEL, iface, precision, params, rows)
    got = G.run_c(ffi, lib, probe.MODEL, iface, precision, params, rows)
    assert G.same_bits(ref, got, precision, G.column_names(iface)) == []


@pytest.mark.parametrize("target", ["gcc", "clang", "cortex-m4f", "cortex-m7"])
def test_strict_compilers_and_no_libm_symbol(c_dir, tmp_path, target):
    assert G.gate_objects(probe.MODEL, c_dir, target, tmp_path) == []


def test_without_no_math_errno_the_symbol_gate_sees_sqrt(c_dir, tmp_path):
    """Why -fno-math-errno (in compilers.BASE_FLAGS): without it gcc calls the library's
    sqrt for a negative argument (to set errno), and the symbol gate reports it."""
    import subprocess
    flags = [f for f in C.BASE_FLAGS if f != "-fno-math-errno"]
    obj = tmp_path / "probe.o"
    subprocess.run(["gcc", *flags, "-O2", *C.include_flags(c_dir), "-c",
                    str(c_dir / "elementary_probe_f64.c"), "-o", str(obj)], check=True)
    problems = C.check_symbols(C.TARGETS["gcc"], [obj])
    assert problems and all("sqrt" in p for p in problems)


def test_misra_finds_nothing(c_dir, tmp_path):
    srcs = G.sources(probe.MODEL, c_dir, ("f64", "f32"))
    findings = C.run_misra(srcs, tmp_path, C.include_flags(c_dir))
    assert findings == [], "\n".join(map(str, findings))


def test_other_library_operations_are_still_refused():
    import casadi
    from dynogen.codegen.passes.ssa import to_ssa
    from dynogen.codegen.trace import TracedFunction
    x = casadi.SX.sym("x")
    for op in (casadi.sin, casadi.floor, casadi.atan):
        fn = casadi.Function("f", [x], [op(x)])
        with pytest.raises(CodegenError, match="would need libm"):
            to_ssa(TracedFunction("f", fn, (), ()))
