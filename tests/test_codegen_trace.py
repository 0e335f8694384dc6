"""Tracing the controller with casadi.SX, and the CasADi Function against the float reference.

The numeric comparison evaluates the traced Function with CasADi (no C compiled) on
random and edge-case vectors. CasADi's if_else is IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b),
which turns a selected -0.0 into +0.0; the plain reference (`where` is a real select)
therefore differs from CasADi exactly where a `where` selects -0.0. The test checks:
- CasADi == the reference evaluated with CasADi's if_else semantics (`BlendOps`), every
  element, bit for bit (0 ULP, zero signs included);
- CasADi == the plain reference bit for bit, except +0.0/-0.0 at the elements where
  the two references differ (counted and printed);
so any inexact rewrite of the graph shows as a mismatch.
"""
from __future__ import annotations

import inspect

import casadi
import numpy as np
import pytest

from dynogen.codegen import reference as R
from dynogen.codegen import trace
from dynogen.config import load_config
from dynogen import registry
from dynogen.controller import snpi_rbf
from dynogen.signals import element_names, flatten
from dynogen.ops import FloatOps, float_ops

CFG = load_config()
M, N = CFG.controller.rbf_nodes, CFG.controller.rbf_inputs
PARAMS = snpi_rbf.params_from_config(CFG)
SNPI = registry.get("snpi-rbf")


@pytest.fixture(scope="module")
def traced64():
    return trace.trace_model(SNPI, CFG, "f64")


def test_sxops_offers_every_floatops_method():
    public = {n for n, v in inspect.getmembers(FloatOps) if callable(v) and not n.startswith("_")}
    ops = trace.SXOps("f64")
    missing = sorted(n for n in public if not callable(getattr(ops, n, None)))
    assert not missing, f"SXOps lacks {missing}"
    # the number-system specific ones are overridden, not inherited
    for name in ("const", "where", "where_tree", "logic_and", "logic_or", "logic_not", "pow2i"):
        assert getattr(trace.SXOps, name) is not getattr(FloatOps, name), name
    with pytest.raises(ValueError):
        trace.SXOps("f16")


def test_sxops_builds_the_documented_operations():
    ops = trace.SXOps("f64")
    x, y = casadi.SX.sym("x"), casadi.SX.sym("y")
    sel = ops.where(x < y, x, y)
    assert sel.op() == casadi.OP_ADD and sel.dep(0).op() == casadi.OP_IF_ELSE_ZERO
    p = ops.pow2i(x)
    assert p.op() == casadi.OP_POW and p.dep(0).is_constant() and float(p.dep(0)) == 2.0
    assert ops.fmin(x, y).op() == casadi.OP_ADD          # a select, not OP_FMIN
    tree = ops.where_tree(x < y, {"a": (x, y)}, {"a": (y, x)})
    assert set(tree) == {"a"} and len(tree["a"]) == 2
    assert float(trace.SXOps("f32").const(0.1)) == float(np.float32(0.1))
    assert float(trace.SXOps("f64").const(0.1)) == 0.1
    with pytest.raises(TypeError):
        ops.to_float(x)


def test_trace_restores_casadi_simplification_setting():
    before = casadi.GlobalOptions.getSimplificationOnTheFly()
    trace.trace_model(SNPI, CFG, "f32")
    assert casadi.GlobalOptions.getSimplificationOnTheFly() == before


def test_trace_records_model_source_lines(traced64):
    fn = traced64.step.function
    ops = [k for k in range(fn.n_instructions())
           if fn.instruction_id(k) not in (casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST)]
    missing = [k for k in ops if k not in traced64.step.origins]
    assert not missing, f"{len(missing)} operations without a model-source line"
    modules = {f[0] for k in ops for f in traced64.step.origins[k].stack}
    assert {"snpi_rbf", "elementary", "adhesion_limit", "input_guard"} <= modules
    # every chain starts in snpi_rbf.step
    assert all(traced64.step.origins[k].stack[0][:2] == ("snpi_rbf", "step") for k in ops)


def test_reset_function_is_initial_state(traced64):
    iface = SNPI.interface(PARAMS)
    st_sig, par_sig = iface.state, iface.params
    expected = flatten(st_sig, snpi_rbf.initial_state(PARAMS, float_ops("f64")))
    got = np.array(traced64.reset.function(flatten(par_sig, PARAMS))).ravel().tolist()
    assert [R.bits(v, "f64") for v in got] == [R.bits(v, "f64") for v in expected]


def _casadi_eval(fn, state, inputs, params_flat):
    r = fn(state, inputs, params_flat)
    return np.array(r[0]).ravel().tolist() + np.array(r[1]).ravel().tolist()


def test_casadi_function_equals_float_reference(traced64):
    iface = SNPI.interface(PARAMS)
    st_sig, out_sig, par_sig = iface.state, iface.outputs, iface.params
    names = list(element_names(st_sig)) + list(element_names(out_sig))
    pflat = flatten(par_sig, PARAMS)
    ops = float_ops("f64")
    vs_blend, vs_plain = R.Comparison(), R.Comparison()
    for case, (state, inputs) in enumerate(R.test_vectors(SNPI, PARAMS, 4000, seed=11)):
        got = _casadi_eval(traced64.step.function, state, inputs, pflat)
        plain = R.reference_step(SNPI, state, inputs, PARAMS, ops)
        blend = R.reference_step(SNPI, state, inputs, PARAMS, R.BLEND["f64"])
        R.compare(got, blend, "f64", case, names, result=vs_blend)
        R.compare(got, plain, "f64", case, names, R.zero_sign_mask(plain, blend, "f64"),
                  result=vs_plain)
    assert not vs_blend.mismatches, vs_blend.mismatches[:10]
    assert not vs_plain.mismatches, vs_plain.mismatches[:10]
    print(f"\nCasADi Function vs float reference: {vs_plain.exact} elements 0 ULP, "
          f"{vs_plain.zero_sign_allowed} +0/-0 where the reference's where selected -0.0")


def test_numeric_check_catches_a_wrong_graph(traced64):
    """Negative control: a graph that differs by one rounding is detected."""
    iface = SNPI.interface(PARAMS)
    st_sig, out_sig, par_sig = iface.state, iface.outputs, iface.params
    x = casadi.SX.sym("state", traced64.step.function.nnz_in(0))
    u = casadi.SX.sym("inputs", traced64.step.function.nnz_in(1))
    p = casadi.SX.sym("params", traced64.step.function.nnz_in(2))
    ns, out = traced64.step.function(x, u, p)
    wrong = casadi.Function("wrong", [x, u, p], [ns, out * (1.0 + 2.0 ** -52)])
    names = list(element_names(st_sig)) + list(element_names(out_sig))
    pflat = flatten(par_sig, PARAMS)
    cmp = R.Comparison()
    for case, (state, inputs) in enumerate(R.test_vectors(SNPI, PARAMS, 100, seed=2)):
        got = _casadi_eval(wrong, state, inputs, pflat)
        R.compare(got, R.reference_step(SNPI, state, inputs, PARAMS, float_ops("f64")), "f64",
                  case, names, result=cmp)
    assert cmp.mismatches
