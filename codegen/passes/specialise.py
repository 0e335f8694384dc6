"""Dead code and specialisation: the blocks of the function body.

Takes the typed `SSA` (after `integer_outputs`) and the input and output layouts
(`ir.element_lists`). Gives a `Body`: the live operations split into blocks. Without a
hold condition the body is one block. When the next state is held under one condition
(`ops.where_tree(run, new, s)`, found by `hold_condition`), the body is the part both
cases need, then `if (run) { ... } else { ... }` with, in each branch, the operations
only that case needs: the graph specialised on the condition (`specialise`, which
appends the rebuilt nodes to `SSA.nodes`). A held state element is not stored; outputs
equal in both cases are stored after the branches.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from .ir import SSA, Key, Node, is_operation, postorder, reachable


@dataclass
class Block:
    """Straight-line statements and the stores they feed."""
    ops: list[int]               # operation nodes computed in the block
    values: dict[Key, int]       # value node of every output element, as the block sees it
    early: list[Key]             # stores of non-outputs (state), scheduled with the statements
    late: list[Key]              # stores of outputs, written after the statements
    live_out: set[int]           # values used after the block

    @property
    def tail(self) -> list[int]:
        """Values of the late stores (an input among them is read at the block end)."""
        return [self.values[k] for k in self.late]


@dataclass
class Hold:
    """The split on the condition under which the state is updated."""
    cond: int                    # condition node
    first_select: int            # value node of the first next-state element (its comment)
    held: list[Key]              # next-state elements not stored when `cond` is false
    branches: dict[bool, Block]  # the body when `cond` holds (True) and when not (False);
    #                              a branch's late stores are written inside the branch


@dataclass
class Body:
    common: Block                # all of the body, or the part before the branches (whose
    #                              late stores then follow the branches)
    hold: Hold | None = None

    def blocks(self) -> list[Block]:
        """The blocks in the order they are written."""
        if self.hold is None:
            return [self.common]
        return [self.common, self.hold.branches[True], self.hold.branches[False]]


def hold_condition(ssa: SSA, ins, outs) -> tuple[int, int, int] | None:
    """The condition under which the function updates its state, if it has one.

    A next-state element of the form `c ? new : old`, `old` the same element of the
    input state (how `ops.where_tree(run, new, s)` holds the state), or
    `c ? new : (d ? other : old)` with c = d && h (a reset under d when h fails),
    votes for `c`; the
    condition with the most votes (at least two) is returned with the indices of the
    state input and output, as (node id, input index, output index), else None.
    """
    state_in = [k for k, (role, _e, _s) in enumerate(ins) if role == "state"]
    state_out = [k for k, (role, _e, _s) in enumerate(outs) if role == "state"]
    if len(state_in) != 1 or len(state_out) != 1:
        return None
    si, so = state_in[0], state_out[0]
    if ins[si][1] != outs[so][1]:
        return None
    votes: Counter = Counter()
    for e in range(len(outs[so][1])):
        node = ssa.nodes[ssa.outputs[(so, e)]]
        if node.op == "select" and node.kind == "real":
            c, _new, old = node.args
            # `c ? new : (d ? other : old)` with c = d && h votes for c too: the state is
            # reset under d when h fails (the SNPI-RBF's health reset); the false branch
            # stores the inner select
            cn = ssa.nodes[c]
            conjuncts = cn.args if cn.op == "logic" and cn.sym == "&&" else ()
            inner = ssa.nodes[old]
            if inner.op == "select" and inner.kind == "real" and inner.args[0] in conjuncts:
                old = inner.args[2]
            if ssa.nodes[old].op == "input" and ssa.nodes[old].ref == (si, e):
                votes[c] += 1
    if not votes:
        return None
    cond, n = votes.most_common(1)[0]
    return (cond, si, so) if n >= 2 else None


def specialise(ssa: SSA, cond: int, value: bool) -> dict[int, int]:
    """The graph under the assumption `cond == value`, as a map old node -> new node.

    Only conditions and selects are simplified: `cond` becomes a constant (and so do
    the conditions it implies: both operands of a true `&&` or of a false `||`), a select on
    a constant condition becomes its chosen operand, `x && false`, `x || true`,
    `x && true`, `!constant` and `c ? x : x` fold, and unsigned integer sums with a
    constant zero (the status word) fold. A real operation is never folded or
    rewritten: it is rebuilt with the same (possibly renamed) operands, whose values
    are unchanged, so every real result is bit for bit the one of the original graph
    on the inputs where `cond == value` holds.
    """
    nodes = ssa.nodes
    table: dict[tuple, int] = {}
    memo: dict[int, int] = {}

    def const(kind: str, v: int) -> int:
        for k, node in enumerate(nodes):        # reuse an existing (e.g. named) constant
            if node.op == "const" and node.kind == kind and node.value == float(v):
                return k
        text = {"bool": "true" if v else "false", "uint": f"{v}u"}[kind]
        nodes.append(Node("const", value=float(v), kind=kind, text=text, index=-1))
        return len(nodes) - 1

    def const_value(i: int, kind: str) -> int | None:
        node = nodes[i]
        if node.op == "const" and node.kind == kind:
            return int(node.value)
        return None

    def fold(node: Node, args: tuple[int, ...]) -> int | None:
        if node.op == "select":
            c, a, b = args
            cv = const_value(c, "bool")
            if cv is not None:
                return a if cv else b
            if a == b:
                return a
            if node.kind == "bool" and const_value(a, "bool") == 1 and const_value(b, "bool") == 0:
                return c
        elif node.op == "logic":
            a, b = args
            av, bv = const_value(a, "bool"), const_value(b, "bool")
            absorbing = 0 if node.sym == "&&" else 1
            if absorbing in (av, bv):
                return const("bool", absorbing)
            if av is not None:
                return b
            if bv is not None:
                return a
        elif node.op == "not":
            av = const_value(args[0], "bool")
            if av is not None:
                return const("bool", 1 - av)
        elif node.op == "bin" and node.kind == "uint" and node.sym == "+":
            a, b = args
            av, bv = const_value(a, "uint"), const_value(b, "uint")
            if av is not None and bv is not None:
                return const("uint", av + bv)
            if av == 0:
                return b
            if bv == 0:
                return a
        return None

    # what else the assumption implies: a && b true -> both true, a || b false -> both
    # false, !a -> a the other way
    facts: dict[int, bool] = {}
    todo = [(cond, value)]
    while todo:
        i, v = todo.pop()
        if i in facts:
            continue
        facts[i] = v
        node = nodes[i]
        if node.op == "logic" and v == (node.sym == "&&"):
            todo.extend((a, v) for a in node.args)
        elif node.op == "not":
            todo.append((node.args[0], not v))

    for i in postorder(nodes, list(ssa.outputs.values())):
        node = nodes[i]
        if i in facts:
            memo[i] = const("bool", int(facts[i]))
            continue
        if node.op in ("input", "const"):
            memo[i] = i
            continue
        args = tuple(memo[a] for a in node.args)
        r = fold(node, args)
        if r is None:
            if args == node.args:
                r = i
            else:
                key = (node.op, node.sym, node.kind, args)
                if key not in table:
                    nodes.append(Node(node.op, args, sym=node.sym, index=node.index,
                                      origin=node.origin, kind=node.kind))
                    table[key] = len(nodes) - 1
                r = table[key]
        memo[i] = r
    return memo


def split_body(ssa: SSA, ins, outs) -> Body:
    """The live operations of the function in blocks (see the module docstring)."""
    nodes = ssa.nodes
    keys = sorted(ssa.outputs)

    def is_early(key) -> bool:          # stored as soon as computed (not an output)
        return outs[key[0]][0] != "out"

    hold = hold_condition(ssa, ins, outs)
    if hold is None:
        roots = [ssa.outputs[k] for k in keys]
        ops = [i for i in reachable(nodes, roots) if is_operation(nodes[i])]
        return Body(Block(ops, ssa.outputs, [k for k in keys if is_early(k)],
                          [k for k in keys if not is_early(k)], set()))

    cond, s_in, s_out = hold
    first_select = ssa.outputs[min(k for k in keys if k[0] == s_out)]
    spec = {v: specialise(ssa, cond, v) for v in (True, False)}
    vals = {v: {k: spec[v][ssa.outputs[k]] for k in keys} for v in (True, False)}
    live = {v: reachable(nodes, list(vals[v].values())) for v in (True, False)}
    common = (live[True] & live[False]) | reachable(nodes, [cond])
    shared = [k for k in keys if vals[True][k] == vals[False][k]]
    held = [k for k in keys if k[0] == s_out and k not in shared
            and nodes[vals[False][k]].op == "input" and nodes[vals[False][k]].ref == (s_in, k[1])]
    branch = {True: [k for k in keys if k not in shared],
              False: [k for k in keys if k not in shared and k not in held]}
    is_op = [i for i in common if is_operation(nodes[i])]
    # values of the common part used later: by either branch or the shared stores
    later = {a for v in (True, False) for i in live[v] - common for a in nodes[i].args}
    later |= {vals[v][k] for v in (True, False) for k in branch[v]}
    later |= {vals[True][k] for k in shared} | {cond}
    first = Block(is_op, vals[True], [k for k in shared if is_early(k)],
                  [k for k in shared if not is_early(k)], later & common)
    branches = {v: Block([i for i in live[v] - common if is_operation(nodes[i])], vals[v],
                         [k for k in branch[v] if is_early(k)],
                         [k for k in branch[v] if not is_early(k)], set())
                for v in (True, False)}
    return Body(first, Hold(cond, first_select, held, branches))
