"""Front end: the SX algorithm of a traced casadi.Function -> SSA graph.

Takes a `TracedFunction`. Gives an `SSA`: one node per instruction output (the
work-vector slots CasADi reuses are renamed away), instructions that repeat an
operation on the same operands merged into one node (exact: IEEE operations are
deterministic; operand order is kept as written, so NaN payloads are unchanged), and
the node of every output element. Each operation node keeps its instruction index and
model-source origin.

Only + - * /, comparisons, logic, IF_ELSE_ZERO, OP_POW with the constant base 2 and
OP_SQRT (correctly rounded by IEEE 754, so the same everywhere) are accepted; any other
operation (it would need libm) is a `CodegenError` naming it.
"""
from __future__ import annotations

import casadi
import numpy as np

from ..trace import TracedFunction
from .ir import SSA, CodegenError, Node

OP_NAMES = {getattr(casadi, n): n for n in dir(casadi) if n.startswith("OP_")}

_BINARY = {casadi.OP_ADD: "+", casadi.OP_SUB: "-", casadi.OP_MUL: "*", casadi.OP_DIV: "/"}
_COMPARE = {casadi.OP_LT: "<", casadi.OP_LE: "<=", casadi.OP_EQ: "==", casadi.OP_NE: "!="}
_LOGIC = {casadi.OP_AND: "&&", casadi.OP_OR: "||"}


def to_ssa(tf: TracedFunction) -> SSA:
    """Rename the work-vector algorithm into SSA form with value numbering."""
    fn = tf.function
    nodes: list[Node] = []
    table: dict[tuple, int] = {}
    slot: dict[int, int] = {}
    outputs: dict[tuple[int, int], int] = {}

    def add(node: Node, key: tuple) -> int:
        if key in table:
            return table[key]
        nodes.append(node)
        table[key] = len(nodes) - 1
        return len(nodes) - 1

    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins = [int(i) for i in fn.instruction_input(k)]
        outs = [int(i) for i in fn.instruction_output(k)]
        origin = tf.origins.get(k)
        if op == casadi.OP_INPUT:
            ref = (ins[0], ins[1])
            slot[outs[0]] = add(Node("input", ref=ref, index=k), ("input", ref))
            continue
        if op == casadi.OP_CONST:
            value = float(fn.instruction_constant(k))
            bits = np.float64(value).tobytes()
            slot[outs[0]] = add(Node("const", value=value, index=k), ("const", bits))
            continue
        if op == casadi.OP_OUTPUT:
            outputs[(outs[0], outs[1])] = slot[ins[0]]
            continue
        args = tuple(slot[i] for i in ins)
        if op in _BINARY:
            node = Node("bin", args[:2], sym=_BINARY[op])
        elif op in _COMPARE:
            node = Node("cmp", args[:2], sym=_COMPARE[op], kind="bool")
        elif op in _LOGIC:
            node = Node("logic", args[:2], sym=_LOGIC[op], kind="bool")
        elif op == casadi.OP_NOT:
            node = Node("not", args[:1], kind="bool")
        elif op == casadi.OP_NEG:
            node = Node("neg", args[:1])
        elif op == casadi.OP_SQ:
            node = Node("bin", (args[0], args[0]), sym="*")
        elif op == casadi.OP_TWICE:
            node = Node("bin", (args[0], args[0]), sym="+")
        elif op == casadi.OP_SQRT:
            node = Node("sqrt", args[:1])
        elif op == casadi.OP_IF_ELSE_ZERO:
            node = Node("iez", args[:2])
        elif op == casadi.OP_POW:
            base = nodes[args[0]]
            if base.op != "const" or base.value != 2.0:
                raise CodegenError("OP_POW with a base other than the constant 2 needs libm pow; "
                                   "only 2**k (ops.pow2i) is supported")
            node = Node("pow2i", args[1:2])
        else:
            raise CodegenError(f"unsupported operation {OP_NAMES.get(op, op)} at instruction {k}: "
                               "it would need libm (only + - * /, comparisons, logic, if_else, "
                               "2**k and sqrt are emitted)")
        node.index = k
        node.origin = origin
        key = (node.op, node.sym, node.args)
        slot[outs[0]] = add(node, key)
    return SSA(nodes, outputs)
