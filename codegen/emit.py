"""Emitter: CasADi SX algorithm -> SSA -> straight-line MISRA-style C99.

The SX algorithm of a casadi.Function is a list of instructions over a work vector whose
slots CasADi reuses. The emitter
1. renames it into SSA form (one value per instruction output), merging instructions
   that repeat an operation on the same operands (exact: IEEE operations are
   deterministic; operand order is kept as written, so NaN payloads are unchanged);
2. recognises CasADi's `if_else(c, a, b)` = IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b)
   and turns it into a real select `c ? a : b` (the sum turns -0.0 into +0.0, the
   select does not, as the float reference does not);
3. types every value as a condition (`bool`) or a real (`float64_t`/`float32_t`);
4. removes dead code; when the next state is held under one condition
   (`where_tree(run, new, s)`), splits the body into the common part and
   `if (run) { ... } else { ... }`, each branch the graph specialised on the condition
   (`hold_condition`, `specialise`): a held state element is not stored;
5. orders the statements of each block to keep few values live (`pressure_schedule`:
   model-source order, each statement as late as it is needed, inputs read at their
   first use, state stored as soon as computed), so blocks still carry the source line
   and the paper's equations;
6. prints one single-assignment `const` local per operation, constants exact with
   round-trip digits (float32-rounded with an `f` suffix in f32).
Every real operation keeps its operands through all of this, so the results are the
reference's, bit for bit.
Only + - * /, comparisons, logic, selects and one exact helper from c_src/dynogen_math.h
(OP_POW with constant base 2) are accepted; any other operation (it would
need libm) is an error naming the operation. 2^k calls the helper's variant without the
range clamp where a conservative interval pass over the graph (`value_ranges`) proves k
a non-NaN value in [-128, 0] (the exp of (25), whose exponent is a quotient of squares
clamped from above); that variant is cheaper, the result the same.
"""
from __future__ import annotations

import linecache
import math
import re
from collections import Counter
from dataclasses import dataclass, field

import casadi
import numpy as np

from dynogen import signals as sigmod

from .trace import SOURCE_FILES, Origin, TracedFunction


class CodegenError(RuntimeError):
    """The traced graph cannot be emitted as portable C (names the operation)."""


OP_NAMES = {getattr(casadi, n): n for n in dir(casadi) if n.startswith("OP_")}

_BINARY = {casadi.OP_ADD: "+", casadi.OP_SUB: "-", casadi.OP_MUL: "*", casadi.OP_DIV: "/"}
_COMPARE = {casadi.OP_LT: "<", casadi.OP_LE: "<=", casadi.OP_EQ: "==", casadi.OP_NE: "!="}
_LOGIC = {casadi.OP_AND: "&&", casadi.OP_OR: "||"}

CTYPE = {"f64": "float64_t", "f32": "float32_t"}

# C access paths of the signal groups, per role of a traced function's input/output
ACCESS = {"state": "S->state.", "params": "S->params.", "in": "in->", "out": "out->"}
LOCAL_PREFIX = {"state": "st_", "params": "par_", "in": "in_"}


# --------------------------------------------------------------------------------------
# literals
# --------------------------------------------------------------------------------------
def _normalise_digits(text: str) -> str:
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        return f"{mant}e{exp}"
    if "." not in text:
        return text + ".0"
    return text


def c_literal(value: float, precision: str) -> str:
    """Exact C literal of `value` for the precision (round-trip digits, typed)."""
    value = float(value)
    ctype = CTYPE[precision]
    if math.isnan(value):
        raise CodegenError("a NaN constant cannot be emitted")
    if math.isinf(value):
        return f"(({ctype})INFINITY)" if value > 0 else f"(-({ctype})INFINITY)"
    if precision == "f64":
        return _normalise_digits(repr(value))
    single = np.float32(value)
    if float(single) != value:
        raise CodegenError(f"constant {value!r} of the f32 graph is not a float32 value")
    return _normalise_digits(str(single)) + "f"


# --------------------------------------------------------------------------------------
# SSA form
# --------------------------------------------------------------------------------------
@dataclass
class Node:
    op: str                      # input, const, bin, cmp, logic, not, neg, select, pow2i
    args: tuple[int, ...] = ()
    sym: str = ""                # C operator for bin/cmp/logic
    value: float = 0.0           # const
    ref: tuple[int, int] = (0, 0)  # input: (input index, element)
    index: int = 0               # instruction index (ordering key)
    origin: Origin | None = None
    kind: str = "real"           # real | bool | uint
    text: str = ""               # const: C spelling of a named integer constant


@dataclass
class SSA:
    nodes: list[Node]
    outputs: dict[tuple[int, int], int]       # (output index, element) -> node id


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
                               "and 2**k are emitted)")
        node.index = k
        node.origin = origin
        key = (node.op, node.sym, node.args)
        slot[outs[0]] = add(node, key)
    return SSA(nodes, outputs)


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
        if node.op in ("bin", "neg", "pow2i", "cmp"):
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


def live_order(ssa: SSA) -> list[int]:
    """Live operation nodes in a topological order grouped by source line."""
    nodes = ssa.nodes
    live: set[int] = set()
    todo = list(ssa.outputs.values())
    while todo:
        i = todo.pop()
        if i in live:
            continue
        live.add(i)
        todo.extend(nodes[i].args)
    ops = [i for i in live if nodes[i].op not in ("input", "const")]

    # sort by discovery order of the source line, then by instruction index; nodes
    # without an origin inherit the latest origin among their operands
    def key(i: int) -> tuple[int, int, int]:
        o = nodes[i].origin
        return (o.seq if o else 0, nodes[i].index, i)
    ops.sort(key=key)
    # verify the order is topological (it is by construction; fail loudly otherwise)
    placed: set[int] = set()
    for i in ops:
        for a in nodes[i].args:
            if nodes[a].op not in ("input", "const") and a not in placed:
                raise CodegenError("internal error: statement order is not topological")
        placed.add(i)
    return ops


def _postorder(nodes: list[Node], roots, visit_args=True) -> list[int]:
    """Nodes reachable from `roots`, every node after its operands (iterative DFS)."""
    out: list[int] = []
    seen: set[int] = set()
    for root in roots:
        if root in seen:
            continue
        stack = [(root, False)]
        while stack:
            i, expanded = stack.pop()
            if expanded:
                out.append(i)
                continue
            if i in seen:
                continue
            seen.add(i)
            stack.append((i, True))
            for a in reversed(nodes[i].args):
                if a not in seen:
                    stack.append((a, False))
    return out


def reachable(nodes: list[Node], roots) -> set[int]:
    return set(_postorder(nodes, roots))


def schedule(nodes: list[Node], roots) -> list[int]:
    """Operation nodes reachable from `roots` in statement order.

    The order is that of the model source (source line of discovery, then instruction
    index), so blocks carry the line and the paper's equations; a node is moved down
    only as far as needed to follow its operands (a topological order).
    """
    live = [i for i in reachable(nodes, roots) if nodes[i].op not in ("input", "const")]

    def key(i: int) -> tuple[int, int, int]:
        o = nodes[i].origin
        return (o.seq if o else 0, nodes[i].index, i)
    live.sort(key=key)
    placed: set[int] = set()
    order: list[int] = []
    for i in live:
        for j in _postorder(nodes, [i]):
            if j not in placed and nodes[j].op not in ("input", "const"):
                placed.add(j)
                order.append(j)
    return order


def hold_condition(ssa: SSA, ins, outs) -> tuple[int, int, int] | None:
    """The condition under which the function updates its state, if it has one.

    A next-state element of the form `c ? new : old`, `old` the same element of the
    input state (how `ops.where_tree(run, new, s)` holds the state), votes for `c`; the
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

    for i in _postorder(nodes, list(ssa.outputs.values())):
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


def _source_key(nodes: list[Node], i: int) -> tuple[int, int, int]:
    o = nodes[i].origin
    return (o.seq if o else 0, nodes[i].index, i)


def pressure_schedule(nodes: list[Node], ops, stores, live_out: set[int],
                      loaded: set[int]) -> list[tuple[str, object]]:
    """Order of the statements of one block that keeps few values live at a time.

    `ops` are the operation nodes of the block, `stores` (key, value node, nodes that
    must be read before) its stores, `live_out` the values used after the block and
    `loaded` the inputs already read. A greedy list scheduler: of the statements whose
    operands are computed, the one that adds the fewest live values (its result, minus
    the operands it uses for the last time, plus inputs it reads first and needs again)
    comes next, ties in model-source order; a store comes as soon as its value is
    computed and the state element it overwrites has been read (an input is read into a
    local at its first use). Reordering independent operations does not change any
    result: every operation keeps its operands. Returns events ("op", node) and
    ("store", key).
    """
    opset = set(ops)
    loaded = set(loaded)
    remaining: Counter = Counter()          # users not yet emitted (ops and stores)
    consumers: dict[int, list[int]] = {}
    waiting: dict[int, int] = {}
    for i in opset:
        args = set(nodes[i].args)
        waiting[i] = sum(1 for a in args if a in opset)
        for a in args:
            remaining[a] += 1
            consumers.setdefault(a, []).append(i)
    for _k, v, _after in stores:
        remaining[v] += 1
    done: set[int] = set()
    ready = {i for i in opset if waiting[i] == 0}
    pending = list(stores)
    events: list[tuple[str, object]] = []

    def available(v: int) -> bool:
        return v not in opset or v in done

    def read_done(x: int) -> bool:          # input x read, or nobody left to read it
        return x in loaded or remaining[x] == 0

    def use(v: int) -> None:
        remaining[v] -= 1
        if nodes[v].op == "input":
            loaded.add(v)

    def flush() -> None:
        progress = True
        while progress:
            progress = False
            for entry in list(pending):
                key, v, after = entry
                if available(v) and all(read_done(x) for x in after if x != v):
                    pending.remove(entry)
                    use(v)
                    events.append(("store", key))
                    progress = True

    def score(i: int) -> int:
        s = 1
        for a in set(nodes[i].args):
            if nodes[a].op == "const":
                continue
            last = remaining[a] == 1 and a not in live_out
            if nodes[a].op == "input" and a not in loaded:
                s += 0 if last else 1
            elif last:
                s -= 1
        return s

    # as-late-as-possible rank in model-source order: a statement ranks with the
    # earliest of its users (a store with its value), so it waits until it is needed
    rank: dict[int, tuple] = {}
    users: dict[int, list] = {}
    for key, v, _after in stores:
        if v in opset:
            users.setdefault(v, []).append(_source_key(nodes, v))
    topo = [i for i in _postorder(nodes, sorted(opset)) if i in opset]
    for i in reversed(topo):
        mine = users.get(i, [])
        rank[i] = min(mine) if mine else _source_key(nodes, i)
        for a in set(nodes[i].args):
            if a in opset:
                users.setdefault(a, []).append(rank[i])

    flush()
    while ready:
        # first what frees or keeps the number of live values, then the next needed
        i = min(ready, key=lambda j: (score(j) > 0, rank[j], _source_key(nodes, j)))
        ready.remove(i)
        done.add(i)
        for a in set(nodes[i].args):
            use(a)
        events.append(("op", i))
        for u in consumers.get(i, ()):
            waiting[u] -= 1
            if waiting[u] == 0:
                ready.add(u)
        flush()
    if pending or len(done) != len(opset):     # pragma: no cover - cannot happen
        raise CodegenError("internal error: statements left unscheduled")
    return events


# --------------------------------------------------------------------------------------
# comments from the model source
# --------------------------------------------------------------------------------------
_EQ = re.compile(r"\((\d{1,2})\)(?:\s*-\s*\((\d{1,2})\))?")


def c_comment_text(text: str) -> str:
    """ASCII text safe inside a C block comment (no comment delimiters, no trigraphs)."""
    text = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text)
    text = text.replace("*/", "* /").replace("/*", "/ *").replace("//", "/ /")
    while "??" in text:
        text = text.replace("??", "? ?")
    return text.rstrip()


def _source_line(module: str, line: int) -> str:
    return linecache.getline(SOURCE_FILES[module], line).rstrip("\n")


def _section_comment(module: str, line: int) -> str:
    """Nearest full-line comment above `line` inside the same function (or '')."""
    for ln in range(line - 1, 0, -1):
        text = _source_line(module, ln).strip()
        if text.startswith("def ") or text.startswith("class "):
            return ""
        if text.startswith("#"):
            return text.lstrip("#").strip()
    return ""


def equations(text: str) -> list[str]:
    tags = []
    for a, b in _EQ.findall(text):
        if 1 <= int(a) <= 40 and (not b or 1 <= int(b) <= 40):
            tags.append(f"({a})-({b})" if b else f"({a})")
    return tags


def _frames(stack) -> list[tuple[str, str, int]]:
    """The chain of named model functions (comprehension frames folded into their parent)."""
    frames = [f for f in stack if not f[1].startswith("<")]
    return frames or list(stack[:1])


def frame_comment(frame: tuple[str, str, int]) -> str:
    """'(eq) module.function line N: code' for one model-source line."""
    mod, fn, ln = frame
    code, _, note = _source_line(mod, ln).partition("#")
    tags = []
    for t in equations(note):
        if t not in tags:
            tags.append(t)
    head = (" ".join(tags) + " " if tags else "") + f"{mod}.{fn} line {ln}"
    code = code.strip()
    return c_comment_text(f"{head}: {code}" if code else head)


def origin_comments(previous, stack) -> list[str]:
    """Comment lines for a block whose model-source chain is `stack`.

    Comments are hierarchical: only the frames that differ from the previous block are
    printed, outermost first, each with its equation tags; a new section comment of the
    outermost function (e.g. "# single-neuron tuning (24)") is printed when it changes.
    """
    if stack is None:
        return ["generated glue (no model source line)"]
    new = _frames(stack)
    old = _frames(previous) if previous else []
    common = 0
    while common < min(len(new), len(old)) and new[common] == old[common]:
        common += 1
    if common == len(new):          # same chain as before (e.g. the next loop pass)
        common = len(new) - 1
    out = []
    if common == 0:
        mod, _fn, ln = new[0]
        section = _section_comment(mod, ln)
        old_section = _section_comment(old[0][0], old[0][2]) if old else None
        if section and section != old_section:
            out.append("-- " + c_comment_text(section) + " --")
    for depth, frame in enumerate(new[common:], start=common):
        out.append(("> " * depth) + frame_comment(frame))
    return out


# --------------------------------------------------------------------------------------
# printing
# --------------------------------------------------------------------------------------
# Local helpers of a generated source file. Selects and logic are small static functions
# (inlined by any optimising compiler) rather than inline operators: cppcheck's value-flow
# analysis (run by the MISRA gate) is superlinear in the number of inline ?:, && and ||
# in one function and takes minutes on the step; with the helpers it takes about a
# second. The select is a real `c ? a : b` with a fixed operand order (no arithmetic, so
# -0.0 stays -0.0, unlike CasADi's IF_ELSE_ZERO sum).
HELPER_ORDER = ("sel", "selu", "selc", "and", "or", "not")


# --------------------------------------------------------------------------------------
# value ranges (to drop a helper's range clamp where the graph bounds its argument)
# --------------------------------------------------------------------------------------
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

    for i in _postorder(nodes, roots):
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


def helper_name(kind: str, precision: str) -> str:
    return f"dynogen_{kind}_{precision}"


def helper_definition(kind: str, precision: str) -> list[str]:
    real = CTYPE[precision]
    name = helper_name(kind, precision)
    spec = {
        "sel": (real, f"bool c, {real} a, {real} b", "c ? a : b",
                "select c ? a : b (the model's where / if_else)"),
        "selu": ("uint32_t", "bool c, uint32_t a, uint32_t b", "c ? a : b",
                 "select c ? a : b of unsigned integers (status bits)"),
        "selc": ("bool", "bool c, bool a, bool b", "c ? a : b", "select c ? a : b of conditions"),
        "and": ("bool", "bool a, bool b", "a && b", "logical and (both operands are plain values)"),
        "or": ("bool", "bool a, bool b", "a || b", "logical or (both operands are plain values)"),
        "not": ("bool", "bool a", "!a", "logical not"),
    }[kind]
    ret, args, expr, doc = spec
    return [f"/* {doc} */", f"static {ret} {name}({args})", "{", f"    return {expr};", "}"]


@dataclass
class Emitted:
    """One emitted C function body and its statistics."""
    lines: list[str]
    n_operations: int
    op_counts: dict[str, int]
    casadi_instructions: int
    casadi_operations: int
    selects_fused: int
    integer_outputs: int = 0
    uses_infinity: bool = False
    helpers: list[str] = field(default_factory=list)         # dynogen_math.h functions used
    local_helpers: list[str] = field(default_factory=list)   # kinds of HELPER_ORDER used


def _element_lists(signals_by_role):
    return [(role, list(sigmod.element_names(sigs)), sigs) for role, sigs in signals_by_role]


def _c_ident(element: str) -> str:
    return element.replace("][", "_").replace("[", "_").replace("]", "")


def emit_function(tf: TracedFunction, precision: str, indent: str = "    ",
                  integer_names: dict[str, dict[int, str]] | None = None) -> Emitted:
    """C statements of the function body (loads, operations, stores).

    `integer_names` maps an integer (uint32) output signal to names of its constants,
    e.g. {"status": {1: "DYNOGEN_STATUS_TUNING_LOCKED", ...}}.

    Inputs, state and parameters are read into `const` locals just before their first
    use. When the next state is held under a condition (`ops.where_tree(run, new, s)`,
    see `hold_condition`), the body is split on it: the statements both cases need,
    then `if (run) { ... } else { ... }` with, in each branch, the statements only that
    case needs (the graph specialised on the condition, `specialise`) and its stores; a
    held state element is not stored at all. Outputs equal in both cases are stored
    after the branches.
    """
    ctype = CTYPE[precision]
    fn = tf.function
    ssa = to_ssa(tf)
    fused = fuse_selects(ssa)
    type_values(ssa, precision)
    ins = _element_lists(tf.in_signals)
    outs = _element_lists(tf.out_signals)
    n_int = 0
    for o, (_role, _elems, sigs) in enumerate(outs):
        pos = 0
        for sig in sigs:
            if sig.ctype == "uint32":
                names_ = (integer_names or {}).get(sig.name, {})
                n_int += integer_outputs(ssa, {(o, pos + e) for e in range(sig.size)}, names_)
            pos += sig.size
    nodes = ssa.nodes
    hold = hold_condition(ssa, ins, outs)

    names: dict[int, str] = {}
    uses_inf = False
    helpers: set[str] = set()
    local: set[str] = set()
    counts: Counter = Counter()
    serial = 0

    def operand(i: int) -> str:
        nonlocal uses_inf
        node = nodes[i]
        if node.op == "const":
            if node.kind in ("uint", "bool"):
                return node.text
            text = c_literal(node.value, precision)
            uses_inf = uses_inf or "INFINITY" in text
            return f"({text})" if text.startswith("-") else text
        return names[i]

    def ranges(i: int) -> tuple[float, float, bool]:
        return value_ranges(nodes, [i], precision)[i]

    def call(kind: str, args: list[str]) -> str:
        local.add(kind)
        return f"{helper_name(kind, precision)}({', '.join(args)})"

    def statement(i: int) -> str:
        nonlocal serial
        node = nodes[i]
        serial += 1
        name, typ = {"bool": (f"c{serial}", "bool"), "uint": (f"u{serial}", "uint32_t"),
                     "real": (f"t{serial}", ctype)}[node.kind]
        a = [operand(x) for x in node.args]
        if node.op == "bin":
            expr = f"{a[0]} {node.sym} {a[1]}"
            counts[{"+": "add", "-": "sub", "*": "mul", "/": "div"}[node.sym]] += 1
        elif node.op == "cmp":
            expr = f"({a[0]} {node.sym} {a[1]})"
            counts["compare"] += 1
        elif node.op == "logic":
            expr = call("and" if node.sym == "&&" else "or", a)
            counts["logic"] += 1
        elif node.op == "not":
            expr = call("not", a)
            counts["logic"] += 1
        elif node.op == "neg":
            expr = f"-{a[0]}"
            counts["neg"] += 1
        elif node.op == "select":
            expr = call({"real": "sel", "uint": "selu", "bool": "selc"}[node.kind], a)
            counts["select"] += 1
        elif node.op == "pow2i":
            helper = f"dynogen_pow2i_inline_{precision}"
            if pow2i_nonpos(ranges(node.args[0])):
                helper = f"dynogen_pow2i_nonpos_inline_{precision}"
            helpers.add(helper)
            expr = f"{helper}({a[0]})"
            counts[node.op] += 1
        else:     # pragma: no cover - every kind is handled above
            raise CodegenError(f"internal error: node kind {node.op}")
        names[i] = name
        return f"const {typ} {name} = {expr};"

    def store_lines(keys, values: dict[tuple[int, int], int], pad: str, title: str) -> list[str]:
        """Stores of the output elements `keys` (in signal order), a comment per signal."""
        wanted = set(keys)
        out: list[str] = []
        for o, (role, elems, sigs) in enumerate(outs):
            pos, head = 0, False
            for sig in sigs:
                chosen = [e for e in range(sig.size) if (o, pos + e) in wanted]
                if chosen and not head:
                    out.append(f"{pad}/* {title(role)} */")
                    head = True
                if chosen:
                    note = c_comment_text(f"{sig.name}: {sig.doc}" if sig.doc else sig.name)
                    out.append(f"{pad}/* {note} */")
                for e in chosen:
                    elem = elems[pos + e]
                    vid = values[(o, pos + e)]
                    value = operand(vid)
                    if sig.ctype == "uint32" and nodes[vid].kind != "uint":
                        value = f"(uint32_t){value}"
                    elif sig.ctype != "uint32" and nodes[vid].kind != "real":
                        raise CodegenError(f"output {elem} is not real-valued")
                    out.append(f"{pad}{ACCESS[role]}{elem} = {value};")
                pos += sig.size
        return out

    input_node = {node.ref: k for k, node in enumerate(nodes) if node.op == "input"}
    in_nodes = {k for k, node in enumerate(nodes)
                if node.op == "input" and ins[node.ref[0]][0] not in ("state", "params")}
    signal_of: dict[tuple[int, int], tuple[str, object]] = {}
    for o, (role, elems, sigs) in enumerate(outs):
        pos = 0
        for sig in sigs:
            for e in range(sig.size):
                signal_of[(o, pos + e)] = (role, sig)
            pos += sig.size

    def old_value(key: tuple[int, int]) -> int | None:
        """Input node of the element an output overwrites (a state element), if read."""
        role, elems, _sigs = outs[key[0]]
        for k, (r, e_in, _s) in enumerate(ins):
            if r == role and e_in == elems:
                return input_node.get((k, key[1]))
        return None

    def block(ops: list[int], pad: str, loaded: set[int], keys, values, live_out: set[int],
              tail_values=()) -> list[str]:
        """Statements of `ops` and the stores of `keys` that are not outputs, scheduled by
        `pressure_schedule`; each input is read into a local just before its first use."""
        out: list[str] = []
        last_stack = None
        last_signal = None
        first = True

        def load(i: int) -> None:
            if nodes[i].op != "input" or i in loaded:
                return
            role, elems, _ = ins[nodes[i].ref[0]]
            elem = elems[nodes[i].ref[1]]
            names[i] = LOCAL_PREFIX[role] + _c_ident(elem)
            out.append(f"{pad}const {ctype} {names[i]} = {ACCESS[role]}{elem};")
            loaded.add(i)

        stores = []
        for key in keys:
            after = set(in_nodes)
            old = old_value(key)
            if old is not None:
                after.add(old)
            stores.append((key, values[key], after))
        for kind, what in pressure_schedule(nodes, ops, stores, live_out, loaded):
            if kind == "store":
                key = what
                role, sig = signal_of[key]
                elem = outs[key[0]][1][key[1]]
                if (key[0], sig.name) != last_signal:
                    note = c_comment_text(f"{sig.name}: {sig.doc}" if sig.doc else sig.name)
                    out.append(f"{pad}/* {title(role)}: {note} */")
                    last_signal = (key[0], sig.name)
                    last_stack = None
                vid = values[key]
                load(vid)
                if nodes[vid].kind != "real":
                    raise CodegenError(f"state element {elem} is not real-valued")
                out.append(f"{pad}{ACCESS[role]}{elem} = {operand(vid)};")
                continue
            i = what
            node = nodes[i]
            stack = node.origin.stack if node.origin else None
            if stack != last_stack or first:
                comments = origin_comments(last_stack, stack)
                last_stack = stack
                last_signal = None
                if comments and not comments[0].startswith(">") and not first:
                    out.append("")
                for text in comments:
                    out.append(f"{pad}/* {text} */")
                first = False
            for a in node.args:
                load(a)
            out.append(pad + statement(i))
        pending = [v for v in tail_values if nodes[v].op == "input" and v not in loaded]
        if pending:
            if out:
                out.append("")
            out.append(f"{pad}/* inputs, state and parameters stored unchanged */")
            for v in pending:
                load(v)
        return out

    def title(role: str) -> str:
        return "next state" if role == "state" else "outputs"

    lines: list[str] = []
    keys = sorted(ssa.outputs)

    def is_early(key) -> bool:          # stored as soon as computed (not an output)
        return outs[key[0]][0] != "out"

    if hold is None:
        roots = [ssa.outputs[k] for k in keys]
        ops = [i for i in reachable(nodes, roots) if nodes[i].op not in ("input", "const")]
        lines += block(ops, indent, set(), [k for k in keys if is_early(k)], ssa.outputs, set(),
                       [ssa.outputs[k] for k in keys if not is_early(k)])
        late = [k for k in keys if not is_early(k)]
        if late:
            lines.append("")
            lines += store_lines(late, ssa.outputs, indent, title)
    else:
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
        is_op = [i for i in common if nodes[i].op not in ("input", "const")]
        # values of the common part used later: by either branch or the shared stores
        later = {a for v in (True, False) for i in live[v] - common for a in nodes[i].args}
        later |= {vals[v][k] for v in (True, False) for k in branch[v]}
        later |= {vals[True][k] for k in shared} | {cond}
        loaded: set[int] = set()
        lines += block(is_op, indent, loaded, [k for k in shared if is_early(k)], vals[True],
                       later & common, [vals[True][k] for k in shared if not is_early(k)])
        lines.append("")
        for text in origin_comments(None, nodes[first_select].origin.stack
                                    if nodes[first_select].origin else None):
            lines.append(f"{indent}/* {text} */")
        lines.append(f"{indent}/* {len(branch[True])} stores when {operand(cond)} holds; otherwise "
                     f"{len(held)} state elements held (not stored), {len(branch[False])} stores */")
        pad = indent * 2
        for v in (True, False):
            lines.append(f"{indent}if ({operand(cond)}) {{" if v else f"{indent}}} else {{")
            ops_v = [i for i in live[v] - common if nodes[i].op not in ("input", "const")]
            late = [k for k in branch[v] if not is_early(k)]
            body = block(ops_v, pad, set(loaded), [k for k in branch[v] if is_early(k)], vals[v],
                         set(), [vals[v][k] for k in late])
            if body and late:
                body.append("")
            body += store_lines(late, vals[v], pad, title)
            if not v and held:
                body.append(f"{pad}/* next state: held ({len(held)} elements) */")
            lines += body
        lines.append(f"{indent}}}")
        late = [k for k in shared if not is_early(k)]
        if late:
            lines.append("")
            lines += store_lines(late, vals[True], indent, title)

    casadi_ops = sum(1 for k in range(fn.n_instructions())
                     if fn.instruction_id(k) not in (casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST))
    return Emitted(lines, sum(counts.values()), dict(sorted(counts.items())), fn.n_instructions(),
                   casadi_ops, fused, n_int, uses_inf, sorted(helpers),
                   [k for k in HELPER_ORDER if k in local])
