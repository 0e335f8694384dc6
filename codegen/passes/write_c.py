"""Back end: the C text of the function body.

Takes the final graph (`SSA.nodes`), the `Body` (`specialise`), the set of pow2i nodes
that may skip the range clamp (`ranges`), the events of each block (`schedule`), their
comments (`comments`), the input and output layouts and the precision. Gives a `CBody`:
the lines of C, one single-assignment `const` local per operation (constants exact,
with round-trip digits, float32-rounded with an `f` suffix in f32), each input, state
and parameter element read into a `const` local just before its first use, the stores,
and what the body uses (operation counts, INFINITY, the dynogen_math.h helpers, among
them the selects and logic of `HELPER_ORDER`).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from .comments import Comments, signal_note, store_title
from .ir import CodegenError, Node, signal_of
from .specialise import Block, Body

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
# selects and logic
# --------------------------------------------------------------------------------------
# Selects and logic are calls of small `static inline` functions of dynogen_math.h
# (shared by every generated file, expanded by any optimising compiler) rather than
# inline operators: cppcheck's value-flow analysis (run by the MISRA gate) is
# superlinear in the number of inline ?:, && and || in one function and takes minutes
# on the step; with the helpers it takes about a second. The select is a real
# `c ? a : b` with a fixed operand order (no arithmetic, so -0.0 stays -0.0, unlike
# CasADi's IF_ELSE_ZERO sum).
HELPER_ORDER = ("sel", "selu", "selc", "and", "or", "not")


def helper_name(kind: str, precision: str) -> str:
    return f"dynogen_{kind}_{precision}"


# --------------------------------------------------------------------------------------
# the body
# --------------------------------------------------------------------------------------
@dataclass
class CBody:
    """The C statements of one function body and what they use."""
    lines: list[str]
    op_counts: dict[str, int]        # statements per operation class, sorted by class
    uses_infinity: bool
    helpers: list[str]               # dynogen_math.h functions used, sorted
    local_helpers: list[str]         # kinds of HELPER_ORDER used, in that order


def _c_ident(element: str) -> str:
    return element.replace("][", "_").replace("[", "_").replace("]", "")


def write_body(nodes: list[Node], body: Body, clamp_free: set[int], events: list[list],
               comments: Comments, ins, outs, precision: str, indent: str = "    ") -> CBody:
    """The C text of `body` (see the module docstring); `events` and `comments` are
    aligned with `body.blocks()`."""
    ctype = CTYPE[precision]
    signals = signal_of(outs)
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
        elif node.op == "sqrt":
            helper = f"dynogen_sqrt_inline_{precision}"
            helpers.add(helper)
            expr = f"{helper}({a[0]})"
            counts[node.op] += 1
        elif node.op == "pow2i":
            helper = f"dynogen_pow2i_inline_{precision}"
            if i in clamp_free:
                helper = f"dynogen_pow2i_nonpos_inline_{precision}"
            helpers.add(helper)
            expr = f"{helper}({a[0]})"
            counts[node.op] += 1
        else:     # pragma: no cover - every kind is handled above
            raise CodegenError(f"internal error: node kind {node.op}")
        names[i] = name
        return f"const {typ} {name} = {expr};"

    def store_lines(keys, values: dict[tuple[int, int], int], pad: str) -> list[str]:
        """Stores of the output elements `keys` (in signal order), a comment per signal."""
        wanted = set(keys)
        out: list[str] = []
        for o, (role, elems, sigs) in enumerate(outs):
            pos, head = 0, False
            for sig in sigs:
                chosen = [e for e in range(sig.size) if (o, pos + e) in wanted]
                if chosen and not head:
                    out.append(f"{pad}/* {store_title(role)} */")
                    head = True
                if chosen:
                    out.append(f"{pad}/* {signal_note(sig)} */")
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

    def block(b: Block, ev, notes, pad: str, loaded: set[int]) -> list[str]:
        """Statements and state stores of a block in schedule order, each input read into
        a local just before its first use; then the inputs only its late stores read."""
        out: list[str] = []

        def load(i: int) -> None:
            if nodes[i].op != "input" or i in loaded:
                return
            role, elems, _ = ins[nodes[i].ref[0]]
            elem = elems[nodes[i].ref[1]]
            names[i] = LOCAL_PREFIX[role] + _c_ident(elem)
            out.append(f"{pad}const {ctype} {names[i]} = {ACCESS[role]}{elem};")
            loaded.add(i)

        for (kind, what), (blank, texts) in zip(ev, notes):
            if blank:
                out.append("")
            for text in texts:
                out.append(f"{pad}/* {text} */")
            if kind == "load":
                load(what)
                continue
            if kind == "store":
                role, _sig = signals[what]
                elem = outs[what[0]][1][what[1]]
                vid = b.values[what]
                load(vid)
                if nodes[vid].kind != "real":
                    raise CodegenError(f"state element {elem} is not real-valued")
                out.append(f"{pad}{ACCESS[role]}{elem} = {operand(vid)};")
                continue
            for a in nodes[what].args:
                load(a)
            out.append(pad + statement(what))
        pending = [v for v in b.tail if nodes[v].op == "input" and v not in loaded]
        if pending:
            if out:
                out.append("")
            out.append(f"{pad}/* inputs, state and parameters stored unchanged */")
            for v in pending:
                load(v)
        return out

    lines: list[str] = []
    first = body.common
    if body.hold is None:
        lines += block(first, events[0], comments.blocks[0], indent, set())
    else:
        hold = body.hold
        loaded: set[int] = set()
        lines += block(first, events[0], comments.blocks[0], indent, loaded)
        lines.append("")
        for text in comments.branches:
            lines.append(f"{indent}/* {text} */")
        taken, other = hold.branches[True], hold.branches[False]
        lines.append(f"{indent}/* {len(taken.early) + len(taken.late)} stores when "
                     f"{operand(hold.cond)} holds; otherwise {len(hold.held)} state elements "
                     f"held (not stored), {len(other.early) + len(other.late)} stores */")
        pad = indent * 2
        for n, v in enumerate((True, False), start=1):
            lines.append(f"{indent}if ({operand(hold.cond)}) {{" if v else f"{indent}}} else {{")
            b = hold.branches[v]
            text = block(b, events[n], comments.blocks[n], pad, set(loaded))
            if text and b.late:
                text.append("")
            text += store_lines(b.late, b.values, pad)
            if not v and hold.held:
                text.append(f"{pad}/* next state: held ({len(hold.held)} elements) */")
            lines += text
        lines.append(f"{indent}}}")
    if first.late:
        lines.append("")
        lines += store_lines(first.late, first.values, indent)
    return CBody(lines, dict(sorted(counts.items())), uses_inf, sorted(helpers),
                 [k for k in HELPER_ORDER if k in local])
