"""Value ranges: which 2^k may skip the helper's range clamp.

Takes the graph (`SSA.nodes`, final: after `specialise`) and the operation nodes the
body computes. Gives the set of its pow2i nodes whose exponent a conservative interval
pass over the graph (`value_ranges`) proves a non-NaN value in [-128, 0] (the exp of
(25), whose exponent is a quotient of squares clamped from above): the writer calls the
helper's variant without the range clamp for them, which is cheaper, the result the
same.
"""
from __future__ import annotations

import math

import numpy as np

from .ir import Node, postorder

_TOP = (-math.inf, math.inf, True)       # (lowest, highest, may be NaN)

# dynogen_pow2i_nonpos_inline_* (one table in either precision) needs -128 <= k <= 0, not NaN
POW2I_NONPOS_LOWEST = -128.0


def value_ranges(nodes: list[Node], roots, precision: str) -> dict[int, tuple[float, float, bool]]:
    """Conservative (lowest, highest, may-be-NaN) of every real value reachable from roots.

    Endpoints are computed with the precision's own rounded arithmetic: rounding to
    nearest is monotonic, so the rounded result of an endpoint bounds the rounded results
    of the whole interval. Inputs, state and parameters are unbounded and may be NaN.
    A select c ? a : b whose condition compares a branch value with a constant bounds
    that branch by the comparison (e.g. fmax(x, m) = (m < x) ? x : m is >= m, not NaN).
    """
    rnd = (lambda v: float(np.float32(v))) if precision == "f32" else float
    out: dict[int, tuple[float, float, bool]] = {}

    def add(a, b):
        lo, hi = rnd(a[0] + b[0]), rnd(a[1] + b[1])
        if math.isnan(lo) or math.isnan(hi):
            return _TOP
        nan = a[2] or b[2] or (a[1] == math.inf and b[0] == -math.inf) \
            or (a[0] == -math.inf and b[1] == math.inf)
        return (lo, hi, nan)

    def refine(rng, cond: int, branch: int, taken: bool):
        c = nodes[cond]
        if c.op != "cmp" or c.sym not in ("<", "<=") or rng[0] > rng[1]:
            return rng
        p, q = c.args
        lo, hi, nan = rng
        if q == branch and nodes[p].op == "const":       # const < x
            m = nodes[p].value
            return (max(lo, m), hi, False) if taken else (lo, min(hi, m), nan)
        if p == branch and nodes[q].op == "const":       # x < const
            m = nodes[q].value
            return (lo, min(hi, m), False) if taken else (max(lo, m), hi, nan)
        return rng

    for i in postorder(nodes, roots):
        node = nodes[i]
        a = [out.get(x, _TOP) for x in node.args]
        if node.kind != "real":
            rng = _TOP
        elif node.op == "const":
            rng = (node.value, node.value, False)
        elif node.op == "neg":
            rng = (-a[0][1], -a[0][0], a[0][2])
        elif node.op == "select":
            c, x, y = node.args
            ra = refine(a[1], c, x, True)
            rb = refine(a[2], c, y, False)
            rng = (min(ra[0], rb[0]), max(ra[1], rb[1]), ra[2] or rb[2])
        elif node.op == "bin" and node.sym == "+":
            rng = add(a[0], a[1])
        elif node.op == "bin" and node.sym == "-":
            rng = add(a[0], (-a[1][1], -a[1][0], a[1][2]))
        elif node.op == "bin" and node.sym == "*" and node.args[0] == node.args[1]:
            lo, hi, nan = a[0]
            sq = [rnd(lo * lo), rnd(hi * hi)]
            rng = (0.0 if lo <= 0.0 <= hi else min(sq), max(sq), nan)
        elif node.op == "bin" and node.sym == "*":
            prods = [rnd(u * v) for u in a[0][:2] for v in a[1][:2]]
            rng = _TOP if any(math.isnan(v) for v in prods) else \
                (min(prods), max(prods), a[0][2] or a[1][2])
        elif node.op == "sqrt":              # monotonic, correctly rounded; NaN below 0
            lo, hi, nan = a[0]
            if lo >= 0.0:
                rng = (rnd(math.sqrt(lo)), rnd(math.sqrt(hi)), nan)
            elif hi >= 0.0:
                rng = (-0.0, rnd(math.sqrt(hi)), True)
            else:
                rng = _TOP
        elif node.op == "bin" and node.sym == "/" and a[0][0] >= 0.0 and a[1][0] >= 0.0:
            rng = (0.0, math.inf, True)      # 0/0 and inf/inf are NaN
        else:
            rng = _TOP
        out[i] = rng
    return out


def pow2i_nonpos(rng: tuple[float, float, bool]) -> bool:
    """May 2^k be computed without the range clamp (k proven in [-128, 0], not NaN)?"""
    lo, hi, nan = rng
    return not nan and lo >= POW2I_NONPOS_LOWEST and hi <= 0.0


def clamp_free_pow2i(nodes: list[Node], ops, precision: str) -> set[int]:
    """The pow2i nodes among `ops` whose exponent is proven in [-128, 0], not NaN."""
    pows = [i for i in ops if nodes[i].op == "pow2i"]
    rng = value_ranges(nodes, [nodes[i].args[0] for i in pows], precision)
    return {i for i in pows if pow2i_nonpos(rng[nodes[i].args[0]])}
