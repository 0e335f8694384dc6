"""Integer outputs: uint32 output signals (the status word) in uint32_t arithmetic.

Takes the typed `SSA` (after `type_values`), the output layout (`ir.element_lists`)
and the names of known integer constants. Gives the same graph, in place, with each
uint32 output element whose value is a sum of selects between non-negative integer
constants rebuilt from "uint" nodes (uint32_t constants, selects and additions), and
the number of elements converted; every other output keeps its real value (the
writer casts it).
"""
from __future__ import annotations

import math

from .ir import SSA, Node


def integer_outputs(ssa: SSA, elements: set[tuple[int, int]], names: dict[int, str]) -> int:
    """Compute integer-typed outputs (e.g. the status word) in uint32_t arithmetic.

    An output element declared uint32 whose value is a sum of selects between
    non-negative integer constants (how `input_guard.status_word` builds the status)
    is rebuilt with uint32_t constants, selects and additions; `names` spells known
    constants as macros (the DYNOGEN_STATUS_* bits). The largest value reachable is
    checked to stay below 2^24, where the float sum of the reference is exact, so the
    integer result equals the reference's float value. Otherwise the output keeps a
    cast of the real value. Returns the number of outputs converted.
    """
    nodes = ssa.nodes
    memo: dict[int, tuple[int, int] | None] = {}
    consts: dict[int, int] = {}

    def const(v: int) -> int:
        if v not in consts:
            nodes.append(Node("const", value=float(v), kind="uint", text=names.get(v, f"{v}u"),
                              index=-1))
            consts[v] = len(nodes) - 1
        return consts[v]

    def build(i: int) -> tuple[int, int] | None:     # (node id, largest value)
        if i in memo:
            return memo[i]
        node = nodes[i]
        out = None
        if node.op == "const" and node.kind == "real":
            v = node.value
            if v == math.floor(v) and 0.0 <= v < 2.0 ** 32 and not math.copysign(1.0, v) < 0:
                out = (const(int(v)), int(v))
        elif node.op == "select" and node.kind == "real":
            a, b = build(node.args[1]), build(node.args[2])
            if a and b:
                nodes.append(Node("select", (node.args[0], a[0], b[0]), kind="uint",
                                  index=node.index, origin=node.origin))
                out = (len(nodes) - 1, max(a[1], b[1]))
        elif node.op == "bin" and node.sym == "+":
            a, b = build(node.args[0]), build(node.args[1])
            if a and b:
                nodes.append(Node("bin", (a[0], b[0]), sym="+", kind="uint",
                                  index=node.index, origin=node.origin))
                out = (len(nodes) - 1, a[1] + b[1])
        memo[i] = out
        return out

    converted = 0
    for key in sorted(elements):
        built = build(ssa.outputs[key])
        if built is not None and built[1] < 2 ** 24:
            ssa.outputs[key] = built[0]
            converted += 1
    return converted


def integer_signals(ssa: SSA, outs, integer_names: dict[str, dict[int, str]] | None) -> int:
    """`integer_outputs` on every uint32 signal of `outs`, its constants named by
    `integer_names[signal name]`; returns the number of elements converted."""
    converted = 0
    for o, (_role, _elems, sigs) in enumerate(outs):
        pos = 0
        for sig in sigs:
            if sig.ctype == "uint32":
                names = (integer_names or {}).get(sig.name, {})
                converted += integer_outputs(ssa, {(o, pos + e) for e in range(sig.size)}, names)
            pos += sig.size
    return converted
