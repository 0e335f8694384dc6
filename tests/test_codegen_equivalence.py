"""Every registered model's emitted C (built on the host, called with cffi) against the
float references and against CasADi's own C code generator run on the same traced
Function.

Policy (DESIGN.md): the emitted C equals the Python reference bit for bit, zero signs
and all, f64 against plain floats and f32 against numpy.float32 op by op. CasADi's C
evaluates if_else as IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b), so it must equal the
reference evaluated with that blend (`BlendOps`) bit for bit, and it may differ from our
C only by +0.0/-0.0 where the plain and blend references differ (a `where` selected
-0.0); nowhere else. Both counts are printed.
"""
from __future__ import annotations

import functools
import math
import random
from pathlib import Path

import casadi
import numpy as np
import pytest

from dynogen import registry
from dynogen.codegen import compilers, generate, harness, reference as R, trace
from dynogen.config import load_config
from dynogen.model import params_in
from dynogen.signals import element_names, flatten
from dynogen.ops import float_ops

CFG = load_config()
MODELS = {m.name: m for m in registry.models()}
DEFAULT = registry.DEFAULT
SPEED = [m.name for m in registry.speed_controllers()]
#: (model, precision) of every registered model in the precisions it is generated in
PAIRS = [(m.name, p) for m in registry.models() for p in m.precisions]
SPEED_PAIRS = [(n, p) for n, p in PAIRS if n in SPEED]
#: cases per precision: the default model as before, the others fewer (same code paths)
COUNT = {"f64": 3000, "f32": 1200}
COUNT_OTHER = {"f64": 800, "f32": 400}


@functools.lru_cache(maxsize=None)
def _params(model):
    return model.params_from_config(CFG)


@functools.lru_cache(maxsize=None)
def _names(model):
    iface = model.interface(_params(model))
    return list(element_names(iface.state)) + list(element_names(iface.outputs))


def _count(name, precision):
    return (COUNT if name == DEFAULT else COUNT_OTHER)[precision]


def _cases(model, precision, count, seed):
    return R.test_vectors(model, _params(model), count, seed=seed, precision=precision)


@pytest.fixture(scope="module")
def gen_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    generate.write_files(generate.generate(CFG, tuple(MODELS.values())).files, out)
    return out


@pytest.fixture(scope="module")
def ours(gen_dir, tmp_path_factory):
    build = tmp_path_factory.mktemp("build")
    return {(name, p): harness.GeneratedController.build(m, p, gen_dir, build,
                                                          m.interface(_params(m)))
            for name, m in MODELS.items() for p in m.precisions}


@pytest.fixture(scope="module")
def casadi_c(tmp_path_factory):
    build = tmp_path_factory.mktemp("casadi")
    return {(name, p): harness.CasadiC.build(trace.trace_model(m, CFG, p).step.function, p,
                                             build / name / p)
            for name, m in MODELS.items() for p in m.precisions}


def _params_flat(model, precision):
    params = _params(model)
    return [float(v) for v in flatten(model.interface(params).params,
                                      params_in(params, float_ops(precision)))]


def test_every_registered_model_is_checked():
    assert DEFAULT in MODELS and len(MODELS) >= 3
    assert set(SPEED) <= set(MODELS)


@pytest.mark.parametrize("name, precision", PAIRS)
def test_default_parameters_and_init_reset(ours, name, precision):
    model, ctl = MODELS[name], ours[(name, precision)]
    assert [R.bits(v, precision) for v in ctl.params_flat()] == \
        [R.bits(v, precision) for v in _params_flat(model, precision)]
    ops = float_ops(precision)
    params = _params(model)
    expected = flatten(ctl.state_sig, model.initial_state(params_in(params, ops), ops))
    state = ctl.init()
    assert [R.bits(v, precision) for v in state] == [R.bits(v, precision) for v in expected]
    s, u = _cases(model, precision, 60, 1)[-1]
    ctl.step(s, u)
    assert ctl.reset() == state


@pytest.mark.parametrize("name, precision", PAIRS)
def test_values_functions_give_the_reference_element_order(ours, name, precision):
    """<prefix>_{state,params,out}_values_* and _in_from_values_*: every real element, in
    the order of the reference model's flatten (what the PIL records and any logger rely on)."""
    model, ctl = MODELS[name], ours[(name, precision)]
    real = "float" if precision == "f32" else "double"

    def values(kind, struct, n):
        got = ctl.ffi.new(f"{real}[{n}]")
        ctl.fn(f"{kind}_values")(struct, got)
        return [R.bits(v, precision) for v in got]

    def bits(flat):
        return [R.bits(v, precision) for v in flat]

    state, u = _cases(model, precision, 30, 1)[-1]
    ctl.set_state(state)
    assert values("state", ctl.ffi.addressof(ctl._inst.state), len(state)) == bits(state)
    params = _params_flat(model, precision)
    assert values("params", ctl.ffi.addressof(ctl._inst.params), len(params)) == bits(params)
    outs = ctl.step(state, u)[len(state):]
    real_out = [i for i, s in enumerate(ctl.out_sig) if s.ctype != "uint32"]
    assert values("out", ctl._out, len(real_out)) == bits([outs[i] for i in real_out])
    # inputs from an array of reals
    arr = ctl.ffi.new(f"{real}[{len(u)}]", u)
    dst = ctl.ffi.new(f"{model.c_prefix}_in_{precision}_t *")
    ctl.fn("in_from_values")(arr, dst)
    assert [R.bits(getattr(dst, s.name), precision) for s in ctl.in_sig] == bits(u)


@pytest.mark.parametrize("name, precision", PAIRS)
def test_emitted_c_equals_reference_and_casadi_c(ours, casadi_c, name, precision):
    model = MODELS[name]
    ops = float_ops(precision)
    params = _params(model)
    pflat = _params_flat(model, precision)
    names = _names(model)
    c_vs_ref, cas_vs_blend, cas_vs_c = R.Comparison(), R.Comparison(), R.Comparison()
    with np.errstate(all="ignore"):
        for case, (s, u) in enumerate(_cases(model, precision, _count(name, precision), 7)):
            plain = R.reference_step(model, s, u, params, ops)
            blend = R.reference_step(model, s, u, params, R.BLEND[precision])
            mask = R.zero_sign_mask(plain, blend, precision)
            got = ours[(name, precision)].step(s, u)
            cg = casadi_c[(name, precision)].eval([s, u, pflat])
            cg = cg[0] + cg[1]
            R.compare(got, plain, precision, case, names, result=c_vs_ref)
            R.compare(cg, blend, precision, case, names, result=cas_vs_blend)
            R.compare(cg, got, precision, case, names, mask, result=cas_vs_c)
    assert not c_vs_ref.mismatches, c_vs_ref.mismatches[:10]
    assert not cas_vs_blend.mismatches, cas_vs_blend.mismatches[:10]
    assert not cas_vs_c.mismatches, cas_vs_c.mismatches[:10]
    assert c_vs_ref.exact == _count(name, precision) * len(names)
    print(f"\n{name} {precision}: emitted C vs reference {c_vs_ref.exact} elements 0 ULP; CasADi C "
          f"vs emitted C {cas_vs_c.exact} 0 ULP + {cas_vs_c.zero_sign_allowed} +0/-0 (CasADi's "
          "if_else blend of a selected -0.0)")


@pytest.mark.parametrize("precision,steps", [("f64", 600), ("f32", 200)])
@pytest.mark.parametrize("name", SPEED)
def test_emitted_c_closed_loop_in_place(ours, name, precision, steps):
    """Many steps with the state kept inside the C instance (in-place update), fed back
    through a small inertia plant, against the reference carrying its own state."""
    model = MODELS[name]
    ops = float_ops(precision)
    ctl = ours[(name, precision)]
    ctl.init()
    p = params_in(_params(model), ops)
    state = model.initial_state(p, ops)
    c = ops.const
    omega, rng = c(0.0), random.Random(3)
    names = _names(model)
    for k in range(steps):
        ref_w = c(50.0 * math.sin(k * 0.01) + (20.0 if k > steps // 2 else 0.0))
        offered = {"omega_ref": ref_w, "domega_ref": c(rng.uniform(-50, 50)), "omega_meas": omega,
                   "fx_max": c(3000.0), "load_model": c(rng.uniform(-40, 40)),
                   "enable": c(0.0 if k % 97 == 96 else 1.0)}
        inputs = {s.name: offered[s.name] for s in ctl.in_sig}
        state, out = model.step(state, inputs, p, ops)
        got = ctl.step_in_place([float(inputs[s.name]) for s in ctl.in_sig])
        expected = flatten(ctl.state_sig, state) + flatten(ctl.out_sig, out)
        cmp = R.compare(got, expected, precision, k, names)
        assert not cmp.mismatches, cmp.mismatches[:5]
        omega = omega + c(0.0005) * out["torque_cmd"] / c(0.084)


def test_simplified_trace_is_caught(tmp_path):
    """Negative control: C emitted from a graph built with CasADi's on-the-fly
    simplification differs from the reference. CasADi rewrites (-a) - b into -(a + b)
    (adhesion_limit.torque_band, lo_adh), which flips the sign of an exact zero; the
    tracer turns that simplification off."""
    model = MODELS[DEFAULT]
    saved = casadi.GlobalOptions.setSimplificationOnTheFly
    casadi.GlobalOptions.setSimplificationOnTheFly = staticmethod(lambda flag: None)
    try:
        files = generate.generate(CFG, (model,), ("f64",)).files
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly = saved
    generate.write_files(files, tmp_path / "gen")
    params = _params(model)
    ctl = harness.GeneratedController.build(model, "f64", tmp_path / "gen", tmp_path / "b",
                                            model.interface(params))
    cmp = R.Comparison()
    for case, (s, u) in enumerate(_cases(model, "f64", 100, 7)):
        R.compare(ctl.step(s, u), R.reference_step(model, s, u, params, float_ops("f64")), "f64",
                  case, _names(model), result=cmp)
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


@pytest.mark.parametrize("name, precision", SPEED_PAIRS)
def test_conditional_state_store_taken_both_ways(ours, name, precision):
    """The run-or-hold decision of the step: with run true the new state is stored, with
    run false (invalid input or disabled) the state is held and the outputs take their
    held/zero values; both ways equal the reference bit for bit, and the held state is
    unchanged."""
    model = MODELS[name]
    ops = float_ops(precision)
    params = _params(model)
    bits = {b.name: b.value for b in model.status_bits}
    held_bits = bits["INPUT_FAULT"] | bits["DISABLED"]
    n_state = len(list(element_names(ours[(name, precision)].state_sig)))
    enable = [s.name for s in model.inputs].index("enable")
    taken = {True: 0, False: 0}
    with np.errstate(all="ignore"):
        for case, (s, u) in enumerate(_cases(model, precision, 400, 11)):
            for en in (u[enable], 0.0):
                uu = list(u)
                uu[enable] = en
                plain = R.reference_step(model, s, uu, params, ops)
                got = ours[(name, precision)].step(s, uu)
                cmp = R.compare(got, plain, precision, case, _names(model))
                assert not cmp.mismatches, cmp.mismatches[:5]
                run = not (int(plain[-1]) & held_bits)
                taken[run] += 1
                if not run:
                    assert [R.bits(v, precision) for v in got[:n_state]] == \
                        [R.bits(v, precision) for v in s]
    assert taken[True] > 100 and taken[False] > 100, taken
