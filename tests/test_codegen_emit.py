"""The emitter on small graphs: literals, select recognition, refused operations, comments."""
from __future__ import annotations

import math
import random

import casadi
import numpy as np
import pytest

from dynogen.codegen import emit
from dynogen.codegen.trace import SXOps, TracedFunction
from dynogen.signals import Signal


def _traced(inputs: list[str], outputs: dict, build) -> TracedFunction:
    """TracedFunction of `build(dict of SX inputs)` with on-the-fly simplification off."""
    before = casadi.GlobalOptions.getSimplificationOnTheFly()
    casadi.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        vec = casadi.SX.sym("in", len(inputs))
        values = build({name: vec[i] for i, name in enumerate(inputs)})
        outs = casadi.vertcat(*[values[name] for name in outputs])
        fn = casadi.Function("toy", [vec], [outs])
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly(before)
    in_sig = tuple(Signal(n) for n in inputs)
    out_sig = tuple(Signal(n, ctype=ct) for n, ct in outputs.items())
    return TracedFunction("toy", fn, (("in", in_sig),), (("out", out_sig),))


def _body(tf, precision="f64", **kw) -> str:
    return "\n".join(emit.emit_function(tf, precision, **kw).lines)


def test_f64_literals_round_trip():
    rng = random.Random(5)
    values = [0.0, -0.0, 1.0, 0.1, 1e-5, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
              123456789012345678.0, 2.0 ** 52 + 1]
    values += [rng.uniform(-1e3, 1e3) for _ in range(200)]
    values += [math.ldexp(rng.random(), rng.randrange(-1070, 1020)) for _ in range(200)]
    for v in values:
        text = emit.c_literal(v, "f64")
        assert "." in text, text
        assert float(text) == v and math.copysign(1, float(text)) == math.copysign(1, v), text


def test_f32_literals_are_float32_and_typed():
    rng = random.Random(6)
    for _ in range(300):
        v = float(np.float32(math.ldexp(rng.random(), rng.randrange(-140, 120))))
        text = emit.c_literal(v, "f32")
        assert text.endswith("f") and "." in text
        assert float(np.float32(text[:-1])) == v, text
    assert emit.c_literal(0.5, "f32") == "0.5f"
    with pytest.raises(emit.CodegenError, match="not a float32"):
        emit.c_literal(0.1, "f32")


def test_special_literals():
    assert emit.c_literal(math.inf, "f64") == "((float64_t)INFINITY)"
    assert emit.c_literal(-math.inf, "f32") == "(-(float32_t)INFINITY)"
    with pytest.raises(emit.CodegenError, match="NaN"):
        emit.c_literal(math.nan, "f64")


def test_if_else_becomes_a_select_with_fixed_operand_order():
    ops = SXOps("f64")
    tf = _traced(["x", "y"], {"lo": "real", "hi": "real", "z": "real"},
                 lambda v: {"lo": ops.fmin(v["x"], v["y"]), "hi": ops.fmax(v["x"], v["y"]),
                            "z": ops.where(v["x"] < v["y"], v["x"], ops.const(0.0))})
    em = emit.emit_function(tf, "f64")
    body = "\n".join(em.lines)
    assert em.selects_fused == 3
    assert "dynogen_sel_f64(c1, in_x, in_y)" in body           # fmin: x < y ? x : y
    assert "dynogen_sel_f64(c" in body and "in_y, in_x)" not in body.split("fmax")[0]
    assert "?" not in body and "IF_ELSE" not in body
    assert em.local_helpers == ["sel"]
    for line in em.lines:      # single-assignment typed locals
        if "=" in line and not line.strip().startswith(("/*", "out->")):
            assert line.strip().startswith(("const float64_t ", "const bool "))


def test_duplicate_operations_are_computed_once():
    tf = _traced(["a", "b"], {"s": "real"}, lambda v: {"s": v["a"] * v["b"] + v["a"] * v["b"]})
    em = emit.emit_function(tf, "f64")
    assert em.op_counts == {"add": 1, "mul": 1}


def test_dead_code_is_removed():
    def build(v):
        unused = v["a"] / v["b"]          # noqa: F841  (never reaches an output)
        return {"s": v["a"] + v["b"]}
    tf = _traced(["a", "b"], {"s": "real"}, build)
    assert emit.emit_function(tf, "f64").op_counts == {"add": 1}


def test_integer_output_is_computed_in_uint32():
    ops = SXOps("f32")

    def build(v):
        flag = ops.where(v["x"] > ops.const(0.0), ops.const(4.0), ops.const(0.0))
        return {"status": flag + ops.where(v["x"] < ops.const(-1.0), ops.const(1.0), ops.const(0.0))}
    tf = _traced(["x"], {"status": "uint32"}, build)
    body = _body(tf, "f32", integer_names={"status": {4: "FOUR"}})
    assert "const uint32_t" in body and "dynogen_selu_f32(c" in body and "FOUR, 0u)" in body
    assert "out->status = u" in body and "(uint32_t)" not in body


def test_unsupported_operations_are_refused_with_their_name():
    for fn, name in ((casadi.sin, "OP_SIN"), (casadi.cos, "OP_COS"), (casadi.exp, "OP_EXP"),
                     (casadi.fabs, "OP_FABS")):
        tf = _traced(["x"], {"y": "real"}, lambda v, fn=fn: {"y": fn(v["x"])})
        with pytest.raises(emit.CodegenError, match=name):
            emit.emit_function(tf, "f64")
    tf = _traced(["x"], {"y": "real"}, lambda v: {"y": 3.0 ** v["x"]})
    with pytest.raises(emit.CodegenError, match="OP_POW"):
        emit.emit_function(tf, "f64")


def test_sqrt_is_the_correctly_rounded_helper():
    """OP_SQRT (IEEE 754 rounds it correctly, so it is the same everywhere) is emitted as
    dynogen_math.h's sqrt helper, in both precisions."""
    for precision in ("f64", "f32"):
        tf = _traced(["x"], {"y": "real"}, lambda v: {"y": casadi.sqrt(v["x"])})
        em = emit.emit_function(tf, precision)
        assert any(f"dynogen_sqrt_inline_{precision}(" in line for line in em.lines)
        assert em.op_counts == {"sqrt": 1} and em.helpers == [f"dynogen_sqrt_inline_{precision}"]


def test_floor_is_refused_and_pow2_uses_the_portable_helper():
    tf = _traced(["x"], {"y": "real"}, lambda v: {"y": casadi.floor(v["x"])})
    with pytest.raises(emit.CodegenError, match="OP_FLOOR"):
        emit.emit_function(tf, "f32")
    ops = SXOps("f32")
    tf = _traced(["x"], {"y": "real"}, lambda v: {"y": ops.pow2i(v["x"])})
    em = emit.emit_function(tf, "f32")
    assert em.helpers == ["dynogen_pow2i_inline_f32"]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_pow2_drops_its_clamp_only_where_the_graph_bounds_k(precision):
    ops = SXOps(precision)
    c = ops.const

    shift = c(12582912.0 if precision == "f32" else 6755399441055744.0)

    def nearest(v):        # exp's k: x / ln2 rounded to an integer
        return (v * c(1.4426950216e+00) + shift) - shift

    def bounded(v):        # exp_nonpositive's k: of fmax(-(x*x / (2*b*b)), x_min)
        x = -((v["x"] * v["x"]) / (c(2.0) * (v["b"] * v["b"])))
        return {"y": ops.pow2i(nearest(ops.fmax(x, c(-87.0))))}

    def unbounded(v):      # no upper bound on k
        return {"y": ops.pow2i(nearest(ops.fmax(v["x"], c(-87.0))))}

    def too_low(v):        # lower bound outside the tables
        return {"y": ops.pow2i(nearest(ops.fmax(-(v["x"] * v["x"]), c(-1.0e6))))}

    helper = f"dynogen_pow2i_nonpos_inline_{precision}"
    em = emit.emit_function(_traced(["x", "b"], {"y": "real"}, bounded), precision)
    assert helper in em.helpers
    for fn in (unbounded, too_low):
        em = emit.emit_function(_traced(["x"], {"y": "real"}, fn), precision)
        assert helper not in em.helpers and f"dynogen_pow2i_inline_{precision}" in em.helpers


def test_comment_text_is_safe_inside_a_c_comment():
    text = emit.c_comment_text("a */ b /* c // d ??= e \u00e9")
    assert "*/" not in text and "/*" not in text and "//" not in text and "??" not in text
    assert text.isascii()
    assert emit.equations("# (25)-(29) and (32), not (100)") == ["(25)-(29)", "(32)"]


def _random_stateful(rng: random.Random) -> TracedFunction:
    """A random small graph over a 3-element state and a few inputs: arithmetic,
    selects, comparisons, 2^k; the next state picks random values (state elements
    included, so stores move state around), held under a condition or not."""
    before = casadi.GlobalOptions.getSimplificationOnTheFly()
    casadi.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        st, x = casadi.SX.sym("s", 3), casadi.SX.sym("x", rng.randrange(1, 5))
        pool = [st[i] for i in range(3)] + [x[i] for i in range(x.numel())]
        pool += [casadi.SX(c) for c in (0.0, 1.0, -2.5, 0.5)]
        for _ in range(rng.randrange(1, 40)):
            a, b = rng.choice(pool), rng.choice(pool)
            k = rng.randrange(7)
            pool.append([a + b, a - b, a * b, a / b, casadi.if_else(a < b, a, b),
                         2 ** casadi.if_else(a < casadi.SX(0.0), a, casadi.SX(0.0)), -a][k])
        run = pool[-1] > 0
        held = rng.random() < 0.6
        new = casadi.vertcat(*[casadi.if_else(run, rng.choice(pool), st[i]) if held
                               else rng.choice(pool) for i in range(3)])
        fn = casadi.Function("toy", [st, x], [new, casadi.vertcat(rng.choice(pool))])
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly(before)
    ss = (Signal("s", shape=(3,)),)
    ins = tuple(Signal(f"x{i}") for i in range(x.numel()))
    return TracedFunction("toy", fn, (("state", ss), ("in", ins)), (("state", ss), ("out", (Signal("y"),))))


def test_random_graphs_never_read_a_state_element_after_its_store():
    """Stores may wait on each other (s1' = s2 while s2' is computed, ...): the element a
    store overwrites is read into its local first. 400 random graphs, both precisions'
    schedules are the same, f64 checked."""
    import re

    rng = random.Random(20261216)
    for case in range(400):
        lines = emit.emit_function(_random_stateful(rng), "f64").lines
        written: set[str] = set()
        for line in lines:
            code = re.sub(r"/\*.*?\*/", "", line)
            m = re.match(r"\s*S->state\.(s\[\d\]) = (.*);", code)
            reads = re.findall(r"S->state\.(s\[\d\])", m.group(2) if m else code)
            assert not written & set(reads), f"case {case}: {line!r} reads an overwritten element"
            if m:
                written.add(m.group(1))


_NEXT_STATE = {
    "swap": lambda s, u: (s[1], s[0], s[2]),
    "rotate": lambda s, u: (s[1], s[2], s[0]),
    "shift in": lambda s, u: (s[1] + u, s[2], u),
}


@pytest.mark.parametrize("held", [False, True])
@pytest.mark.parametrize("case", sorted(_NEXT_STATE))
def test_stores_that_wait_on_each_other_read_what_they_overwrite_first(case, held):
    """The next state moves state elements around (s1' = s2 while s2 is overwritten, ...),
    held or not under a condition: the element a store overwrites is read into its local
    first; nothing reads a state element after its store."""
    import re

    from dynogen.codegen import trace
    from dynogen.model import Model
    from dynogen.signals import Signal as Sig

    names = ("s0", "s1", "s2")
    state = tuple(Sig(n) for n in names)

    def step(s, u, p, ops):
        new = dict(zip(names, _NEXT_STATE[case](tuple(s[n] for n in names), u["u"])))
        if held:
            new = ops.where_tree(u["u"] > ops.const(0.0), new, s)
        return new, {"y": p["g"] * u["u"] + s["s0"]}

    model = Model(
        name="moves", c_prefix="moves", doc="state moves", algorithm="see the test",
        inputs=(Sig("u", range=(-1.0, 1.0)),), outputs=(Sig("y"),),
        state_signals=lambda p: state, param_signals=lambda p: (Sig("g"),),
        params_from_config=lambda cfg: {"g": 2.0},
        initial_state=lambda p, ops: {n: ops.const(0.0) for n in names},
        step=step, traced_modules=())
    tm = trace.trace_model(model, None, "f64")
    lines = emit.emit_function(tm.step, "f64").lines
    written: set[str] = set()
    for line in lines:
        code = re.sub(r"/\*.*?\*/", "", line)
        m = re.match(r"\s*S->state\.(\w+) = (.*);", code)
        reads = re.findall(r"S->state\.(\w+)", m.group(2) if m else code)
        assert not written & set(reads), f"{line!r} reads an overwritten element"
        if m:
            written.add(m.group(1))
    assert written, "no state stored"
