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
4. removes dead code and orders the statements by the model-source line that produced
   them (a topological order), so blocks can carry the line and the paper's equations;
5. prints one single-assignment `const` local per operation, constants exact with
   round-trip digits (float32-rounded with an `f` suffix in f32).
Only + - * /, comparisons, logic, selects and two exact helpers from c_src/dynogen_math.c
(OP_FLOOR and OP_POW with constant base 2) are accepted; any other operation (it would
need libm) is an error naming the operation.
"""
from __future__ import annotations

import linecache
import math
import re
from collections import Counter
from dataclasses import dataclass, field

import casadi
import numpy as np

from dynogen.controller import signals as sigmod

from .trace import _TRACED_FILES, Origin, TracedFunction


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
    op: str                      # input, const, bin, cmp, logic, not, neg, select, floor, pow2i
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
        elif op == casadi.OP_FLOOR:
            node = Node("floor", args[:1])
        elif op == casadi.OP_POW:
            base = nodes[args[0]]
            if base.op != "const" or base.value != 2.0:
                raise CodegenError("OP_POW with a base other than the constant 2 needs libm pow; "
                                   "only 2**k (ops.pow2i) is supported")
            node = Node("pow2i", args[1:2])
        else:
            raise CodegenError(f"unsupported operation {OP_NAMES.get(op, op)} at instruction {k}: "
                               "it would need libm (only + - * /, comparisons, logic, if_else, "
                               "floor and 2**k are emitted)")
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
        if node.op in ("bin", "neg", "floor", "pow2i", "cmp"):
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


# --------------------------------------------------------------------------------------
# comments from the model source
# --------------------------------------------------------------------------------------
_EQ = re.compile(r"\((\d{1,2})\)(?:\s*-\s*\((\d{1,2})\))?")
_FILE_OF = {module: path for path, module in _TRACED_FILES.items()}


def c_comment_text(text: str) -> str:
    """ASCII text safe inside a C block comment (no comment delimiters, no trigraphs)."""
    text = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text)
    text = text.replace("*/", "* /").replace("/*", "/ *").replace("//", "/ /")
    while "??" in text:
        text = text.replace("??", "? ?")
    return text.rstrip()


def _source_line(module: str, line: int) -> str:
    return linecache.getline(_FILE_OF[module], line).rstrip("\n")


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
    order = live_order(ssa)
    nodes = ssa.nodes

    names: dict[int, str] = {}
    uses_inf = False
    helpers: set[str] = set()
    local: set[str] = set()

    def operand(i: int) -> str:
        nonlocal uses_inf
        node = nodes[i]
        if node.op == "const":
            if node.kind == "uint":
                return node.text
            text = c_literal(node.value, precision)
            uses_inf = uses_inf or "INFINITY" in text
            return f"({text})" if text.startswith("-") else text
        return names[i]

    def call(kind: str, args: list[str]) -> str:
        local.add(kind)
        return f"{helper_name(kind, precision)}({', '.join(args)})"

    lines: list[str] = []
    used_inputs = sorted({a for i in order for a in nodes[i].args if nodes[a].op == "input"}
                         | {i for i in ssa.outputs.values() if nodes[i].op == "input"},
                         key=lambda i: nodes[i].ref)
    if used_inputs:
        lines.append(f"{indent}/* inputs, state and parameters read by this function */")
    for i in used_inputs:
        role, elems, _ = ins[nodes[i].ref[0]]
        elem = elems[nodes[i].ref[1]]
        names[i] = LOCAL_PREFIX[role] + _c_ident(elem)
        lines.append(f"{indent}const {ctype} {names[i]} = {ACCESS[role]}{elem};")

    counts: Counter = Counter()
    last_stack = None
    serial = 0
    for i in order:
        node = nodes[i]
        stack = node.origin.stack if node.origin else None
        if stack != last_stack or i == order[0]:
            comments = origin_comments(last_stack, stack)
            last_stack = stack
            if comments and not comments[0].startswith(">"):
                lines.append("")
            for text in comments:
                lines.append(f"{indent}/* {text} */")
        serial += 1
        name, typ = {"bool": (f"c{serial}", "bool"), "uint": (f"u{serial}", "uint32_t"),
                     "real": (f"t{serial}", ctype)}[node.kind]
        names[i] = name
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
        elif node.op in ("floor", "pow2i"):
            helper = f"dynogen_{node.op}_{precision}"
            helpers.add(helper)
            expr = f"{helper}({a[0]})"
            counts[node.op] += 1
        else:     # pragma: no cover - every kind is handled above
            raise CodegenError(f"internal error: node kind {node.op}")
        lines.append(f"{indent}const {typ} {name} = {expr};")

    # stores, grouped by signal
    for o, (role, elems, sigs) in enumerate(outs):
        lines.append("")
        lines.append(f"{indent}/* {'next state' if role == 'state' else 'outputs'} */")
        pos = 0
        for sig in sigs:
            note = c_comment_text(f"{sig.name}: {sig.doc}" if sig.doc else sig.name)
            lines.append(f"{indent}/* {note} */")
            for e in range(sig.size):
                elem = elems[pos + e]
                vid = ssa.outputs[(o, pos + e)]
                value = operand(vid)
                if sig.ctype == "uint32" and nodes[vid].kind != "uint":
                    value = f"(uint32_t){value}"
                elif sig.ctype != "uint32" and nodes[vid].kind != "real":
                    raise CodegenError(f"output {elem} is not real-valued")
                lines.append(f"{indent}{ACCESS[role]}{elem} = {value};")
            pos += sig.size

    casadi_ops = sum(1 for k in range(fn.n_instructions())
                     if fn.instruction_id(k) not in (casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST))
    return Emitted(lines, sum(counts.values()), dict(sorted(counts.items())), fn.n_instructions(),
                   casadi_ops, fused, n_int, uses_inf, sorted(helpers),
                   [k for k in HELPER_ORDER if k in local])
