"""Typing: every value a condition (`bool`) or a real (`float64_t`/`float32_t`).

Takes the `SSA` after `fuse_selects`. Gives the same graph, in place, with each
node's `kind` final ("bool" for comparisons, logic and selects of conditions, "real"
otherwise) and a conversion node wherever a condition is used as a number
(`c ? 1 : 0`) or a number as a condition (`x != 0`); output elements are real.
"""
from __future__ import annotations

from .ir import SSA, Node


def type_values(ssa: SSA, precision: str) -> None:
    """Insert conversions where a condition is used as a real or a real as a condition."""
    nodes = ssa.nodes
    cache: dict[tuple[str, int], int] = {}
    consts: dict[float, int] = {}

    def const(v: float) -> int:
        if v not in consts:
            nodes.append(Node("const", value=v, index=-1))
            consts[v] = len(nodes) - 1
        return consts[v]

    def as_kind(i: int, want: str, user: Node) -> int:
        if nodes[i].kind == want:
            return i
        key = (want, i)
        if key not in cache:
            if want == "real":       # condition used as a number: c ? 1 : 0
                conv = Node("select", (i, const(1.0), const(0.0)))
            else:                    # number used as a condition: x != 0
                conv = Node("cmp", (i, const(0.0)), sym="!=", kind="bool")
            conv.index, conv.origin = user.index, user.origin
            nodes.append(conv)
            cache[key] = len(nodes) - 1
        return cache[key]

    n0 = len(nodes)
    for node in nodes[:n0]:
        if node.op in ("bin", "neg", "pow2i", "sqrt", "cmp"):
            node.args = tuple(as_kind(a, "real", node) for a in node.args)
        elif node.op in ("logic", "not"):
            node.args = tuple(as_kind(a, "bool", node) for a in node.args)
        elif node.op == "select":
            c, a, b = node.args
            kind = "bool" if nodes[a].kind == "bool" and nodes[b].kind == "bool" else "real"
            node.kind = kind
            node.args = (as_kind(c, "bool", node), as_kind(a, kind, node), as_kind(b, kind, node))
    for key, i in list(ssa.outputs.items()):
        ssa.outputs[key] = as_kind(i, "real", nodes[i])
