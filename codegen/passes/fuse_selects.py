"""Select recognition: CasADi's if_else sums -> real selects.

Takes the `SSA` of `ssa.to_ssa`. Gives the same graph, rewritten in place, without
IF_ELSE_ZERO nodes: `if_else(c, a, b)` is traced as IF_ELSE_ZERO(c, a) +
IF_ELSE_ZERO(!c, b), which becomes the select `c ? a : b` (the sum turns -0.0 into
+0.0, the select does not, as the float reference does not); a lone IF_ELSE_ZERO(c, a)
becomes `c ? a : 0`. Returns the number of sums fused.
"""
from __future__ import annotations

from .ir import SSA, Node


def fuse_selects(ssa: SSA) -> int:
    """IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b) -> select(c, a, b); lone IEZ -> c ? a : 0."""
    nodes = ssa.nodes
    fused = 0

    def negation_of(x: int, y: int) -> bool:      # is node x == !y ?
        return nodes[x].op == "not" and nodes[x].args[0] == y

    for node in nodes:
        if node.op == "bin" and node.sym == "+":
            a, b = (nodes[i] for i in node.args)
            if a.op == "iez" and b.op == "iez":
                ca_, cb = a.args[0], b.args[0]
                if negation_of(cb, ca_):
                    node.op, node.sym, node.args = "select", "", (ca_, a.args[1], b.args[1])
                    fused += 1
                elif negation_of(ca_, cb):
                    node.op, node.sym, node.args = "select", "", (cb, b.args[1], a.args[1])
                    fused += 1
    zero = None
    for i, node in enumerate(nodes):
        if node.op == "iez":
            if zero is None:
                nodes.append(Node("const", value=0.0, index=-1))
                zero = len(nodes) - 1
            node.op, node.args = "select", (node.args[0], node.args[1], zero)
    return fused
