"""The emitted C (built on the host, called with cffi) against the float references and
against CasADi's own C code generator run on the same traced Function.

Policy (DESIGN.md): the emitted C equals the Python reference bit for bit, zero signs
and all, f64 against plain floats and f32 against numpy.float32 op by op. CasADi's C
evaluates if_else as IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b), so it must equal the
reference evaluated with that blend (`BlendOps`) bit for bit, and it may differ from our
C only by +0.0/-0.0 where the plain and blend references differ (a `where` selected
-0.0); nowhere else. Both counts are printed.
"""
from __future__ import annotations

import math
import random
from pathlib import Path

import casadi
import numpy as np
import pytest

from dynogen.codegen import compilers, generate, harness, reference as R, trace
from dynogen.config import load_config
from dynogen.controller import snpi_rbf
from dynogen.signals import element_names, flatten
from dynogen.ops import float_ops

CFG = load_config()
M, N = CFG.controller.rbf_nodes, CFG.controller.rbf_inputs
PARAMS = snpi_rbf.params_from_config(CFG)
ST, IN, OUT, PAR = R.signals(M, N)
NAMES = list(element_names(ST)) + list(element_names(OUT))
COUNT = {"f64": 3000, "f32": 1200}


@pytest.fixture(scope="module")
def gen_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    generate.write_files(generate.generate(CFG).files, out)
    return out


@pytest.fixture(scope="module")
def ours(gen_dir, tmp_path_factory):
    build = tmp_path_factory.mktemp("build")
    return {p: harness.GeneratedController.build(p, gen_dir, build, M, N) for p in ("f64", "f32")}


@pytest.fixture(scope="module")
def casadi_c(tmp_path_factory):
    build = tmp_path_factory.mktemp("casadi")
    return {p: harness.CasadiC.build(trace.trace_controller(CFG, p).step.function, p, build / p)
            for p in ("f64", "f32")}


def _params_flat(precision):
    return [float(v) for v in flatten(PAR, snpi_rbf.params_in(PARAMS, float_ops(precision)))]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_default_parameters_and_init_reset(ours, precision):
    ctl = ours[precision]
    assert [R.bits(v, precision) for v in ctl.params_flat()] == \
        [R.bits(v, precision) for v in _params_flat(precision)]
    ops = float_ops(precision)
    expected = flatten(ST, snpi_rbf.initial_state(snpi_rbf.params_in(PARAMS, ops), ops))
    state = ctl.init()
    assert [R.bits(v, precision) for v in state] == [R.bits(v, precision) for v in expected]
    ctl.step(R.test_vectors(PARAMS, M, N, 60, precision=precision)[-1][0], [10.0, 0.0, 9.0, 100.0, 1.0])
    assert ctl.reset() == state


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_values_functions_give_the_reference_element_order(ours, precision):
    """dynogen_ctrl_{state,params,out}_values_*: every real element, in the order of the
    reference model's flatten (what the PIL records and any logger rely on)."""
    ctl, sfx = ours[precision], "_" + precision
    real = "float" if precision == "f32" else "double"

    def values(kind, struct, n):
        got = ctl.ffi.new(f"{real}[{n}]")
        getattr(ctl.lib, f"dynogen_ctrl_{kind}_values{sfx}")(struct, got)
        return [R.bits(v, precision) for v in got]

    def bits(flat):
        return [R.bits(v, precision) for v in flat]

    state = R.test_vectors(PARAMS, M, N, 30, precision=precision)[-1][0]
    ctl.set_state(state)
    assert values("state", ctl.ffi.addressof(ctl._inst.state), len(state)) == bits(state)
    params = _params_flat(precision)
    assert values("params", ctl.ffi.addressof(ctl._inst.params), len(params)) == bits(params)
    outs = ctl.step(state, [10.0, 0.0, 9.0, 100.0, 1.0])[len(state):]
    n_real = sum(1 for s in snpi_rbf.OUTPUTS if s.ctype != "uint32")
    assert n_real == 6 and snpi_rbf.OUTPUTS[-1].name == "status"
    assert values("out", ctl._out, n_real) == bits(outs[:n_real])


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_emitted_c_equals_reference_and_casadi_c(ours, casadi_c, precision):
    ops = float_ops(precision)
    pflat = _params_flat(precision)
    c_vs_ref, cas_vs_blend, cas_vs_c = R.Comparison(), R.Comparison(), R.Comparison()
    with np.errstate(all="ignore"):
        for case, (s, u) in enumerate(R.test_vectors(PARAMS, M, N, COUNT[precision], seed=7,
                                                     precision=precision)):
            plain = R.reference_step(s, u, PARAMS, M, N, ops)
            blend = R.reference_step(s, u, PARAMS, M, N, R.BLEND[precision])
            mask = R.zero_sign_mask(plain, blend, precision)
            got = ours[precision].step(s, u)
            cg = casadi_c[precision].eval([s, u, pflat])
            cg = cg[0] + cg[1]
            R.compare(got, plain, precision, case, NAMES, result=c_vs_ref)
            R.compare(cg, blend, precision, case, NAMES, result=cas_vs_blend)
            R.compare(cg, got, precision, case, NAMES, mask, result=cas_vs_c)
    assert not c_vs_ref.mismatches, c_vs_ref.mismatches[:10]
    assert not cas_vs_blend.mismatches, cas_vs_blend.mismatches[:10]
    assert not cas_vs_c.mismatches, cas_vs_c.mismatches[:10]
    print(f"\n{precision}: emitted C vs reference {c_vs_ref.exact} elements 0 ULP; CasADi C vs "
          f"emitted C {cas_vs_c.exact} 0 ULP + {cas_vs_c.zero_sign_allowed} +0/-0 (CasADi's "
          "if_else blend of a selected -0.0)")


@pytest.mark.parametrize("precision,steps", [("f64", 600), ("f32", 200)])
def test_emitted_c_closed_loop_in_place(ours, precision, steps):
    """Many steps with the state kept inside the C instance (in-place update), fed back
    through a small inertia plant, against the reference carrying its own state."""
    ops = float_ops(precision)
    ctl = ours[precision]
    ctl.init()
    p = snpi_rbf.params_in(PARAMS, ops)
    state = snpi_rbf.initial_state(p, ops)
    c = ops.const
    omega, rng = c(0.0), random.Random(3)
    for k in range(steps):
        ref_w = c(50.0 * math.sin(k * 0.01) + (20.0 if k > steps // 2 else 0.0))
        inputs = {"omega_ref": ref_w, "domega_ref": c(rng.uniform(-50, 50)), "omega_meas": omega,
                  "fx_max": c(3000.0), "enable": c(0.0 if k % 97 == 96 else 1.0)}
        state, out = snpi_rbf.step(state, inputs, p, ops)
        got = ctl.step_in_place([float(inputs[s.name]) for s in IN])
        expected = flatten(ST, state) + flatten(OUT, out)
        cmp = R.compare(got, expected, precision, k, NAMES)
        assert not cmp.mismatches, cmp.mismatches[:5]
        omega = omega + c(0.0005) * out["torque_cmd"] / c(0.084)


def test_simplified_trace_is_caught(tmp_path):
    """Negative control: C emitted from a graph built with CasADi's on-the-fly
    simplification differs from the reference. CasADi rewrites (-a) - b into -(a + b)
    (adhesion_limit.torque_band, lo_adh), which flips the sign of an exact zero; the
    tracer turns that simplification off."""
    saved = casadi.GlobalOptions.setSimplificationOnTheFly
    casadi.GlobalOptions.setSimplificationOnTheFly = staticmethod(lambda flag: None)
    try:
        files = generate.generate(CFG, ("f64",)).files
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly = saved
    generate.write_files(files, tmp_path / "gen")
    ctl = harness.GeneratedController.build("f64", tmp_path / "gen", tmp_path / "b", M, N)
    cmp = R.Comparison()
    for case, (s, u) in enumerate(R.test_vectors(PARAMS, M, N, 100, seed=7)):
        R.compare(ctl.step(s, u), R.reference_step(s, u, PARAMS, M, N, float_ops("f64")), "f64",
                  case, NAMES, result=cmp)
    assert {name for _, name, _, _ in cmp.mismatches} >= {"torque_cmd", "rbf_x[0]"}


# -- the hand-written helpers against their Python twins ---------------------------------
@pytest.fixture(scope="module")
def math_lib(tmp_path_factory):
    import cffi
    out = tmp_path_factory.mktemp("math")
    lib = compilers.build_shared([compilers.C_SRC / "dynogen_math.c"], out / "libdynogen_math.so",
                                 compilers.include_flags())
    ffi = cffi.FFI()
    ffi.cdef("double dynogen_pow2i_f64(double); float dynogen_pow2i_f32(float);"
             "double dynogen_pow2i_nonpos_f64(double); float dynogen_pow2i_nonpos_f32(float);")
    return ffi.dlopen(str(lib))


def test_pow2i_matches_ldexp_on_its_domain(math_lib):
    for k in range(-1022, 1024):
        assert math_lib.dynogen_pow2i_f64(float(k)) == math.ldexp(1.0, k), k
    for k in range(-126, 128):
        assert math_lib.dynogen_pow2i_f32(float(k)) == float(np.float32(math.ldexp(1.0, k))), k
    assert R.bits(math_lib.dynogen_pow2i_f64(-0.0), "f64") == R.bits(1.0, "f64")
    # documented clamps outside the domain
    assert math_lib.dynogen_pow2i_f64(5000.0) == math.ldexp(1.0, 1023)
    assert math_lib.dynogen_pow2i_f64(-5000.0) == math.ldexp(1.0, -1024)
    assert math_lib.dynogen_pow2i_f32(500.0) == math.ldexp(1.0, 127)
    assert math_lib.dynogen_pow2i_f32(-500.0) == math.ldexp(1.0, -128)


def test_pow2i_nonpos_matches_ldexp_on_its_whole_domain(math_lib):
    for k in range(-128, 1):
        assert math_lib.dynogen_pow2i_nonpos_f64(float(k)) == math.ldexp(1.0, k), k
    for k in range(-128, 1):
        assert math_lib.dynogen_pow2i_nonpos_f32(float(k)) == float(np.float32(math.ldexp(1.0, k))), k
    for zero in (0.0, -0.0):       # exp's k of a tiny argument may be a zero of either sign
        assert math_lib.dynogen_pow2i_nonpos_f64(zero) == 1.0
        assert math_lib.dynogen_pow2i_nonpos_f32(zero) == 1.0


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_conditional_state_store_taken_both_ways(ours, precision):
    """The step's `if (run)` block: with run true the new state is stored, with run false
    (invalid input or disabled) the state is held and the outputs take their held/zero
    values; both ways equal the reference bit for bit, and the held state is unchanged."""
    ops = float_ops(precision)
    held_bits = int(snpi_rbf.STATUS_INPUT_FAULT) | int(snpi_rbf.STATUS_DISABLED)
    n_state = len(list(element_names(ST)))
    taken = {True: 0, False: 0}
    with np.errstate(all="ignore"):
        for case, (s, u) in enumerate(R.test_vectors(PARAMS, M, N, 400, seed=11,
                                                     precision=precision)):
            for enable in (u[4], 0.0):
                uu = list(u[:4]) + [enable]
                plain = R.reference_step(s, uu, PARAMS, M, N, ops)
                got = ours[precision].step(s, uu)
                cmp = R.compare(got, plain, precision, case, NAMES)
                assert not cmp.mismatches, cmp.mismatches[:5]
                run = not (int(plain[-1]) & held_bits)
                taken[run] += 1
                if not run:
                    assert [R.bits(v, precision) for v in got[:n_state]] == \
                        [R.bits(v, precision) for v in s]
    assert taken[True] > 100 and taken[False] > 100, taken
