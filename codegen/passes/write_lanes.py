"""Back end for the host's SIL loop: one step of two instances of a model at once.

Takes the typed graph (`SSA` after `fuse_selects` and `type_values`, before
`integer_outputs` and `specialise`) of a model's step and its input and output
layouts. Gives the lines of a function body in which every value is a pair, the
values of two instances of the model (lanes 0 and 1), as a GCC/clang vector of two
elements (c_src/dynogen_lanes.h): each operation of the graph is one vector operation,
which is the same IEEE 754 operation on each lane, so each lane computes the bits of
the scalar step of its instance.

What differs from `write_c`, and why the bits do not:
- nothing is specialised: a state element held under a condition (where_tree(run,
  new, s)) is stored as the graph's select of the two, which is s itself where the
  condition is false; the lanes may disagree on the condition, so both cases are
  computed (a discarded lane may divide by zero or hold a NaN; no trap is enabled);
- the two exact helpers run on each lane: the square root, and 2^k, whose table
  index is made safe for a discarded lane (a NaN k reads entry 0; a k the scalar
  step uses is in its domain, so its lane reads the entry of `write_c`'s helper);
- uint32 outputs (the status word) are the real graph's value converted per lane:
  `integer_outputs` proves those values exact integers below 2^24, so the
  conversion gives the scalar step's integer.
State and parameters live in the pair's own struct in the flat element order of the
model's layout (`X->state[k]`, `X->params[k]`); inputs are read from, and outputs
written to, the two instances' own structs.
"""
from __future__ import annotations

from collections import Counter

from .ir import SSA, CodegenError, postorder, signal_of
from .write_c import _c_ident, c_literal

LANE_TYPE = {"f64": "dynogen_v2f64_t", "f32": "dynogen_v2f32_t"}
MASK_TYPE = {"f64": "dynogen_m2f64_t", "f32": "dynogen_m2f32_t"}


def write_lanes_body(ssa: SSA, ins, outs, precision: str, indent: str = "    ") -> tuple[list[str], dict]:
    """(lines, operation counts) of the pair step's body (module docstring).

    `ins` and `outs` are `ir.element_lists` of the traced step: inputs (state, in,
    params), outputs (state, out)."""
    nodes = ssa.nodes
    vtype, mtype = LANE_TYPE[precision], MASK_TYPE[precision]
    p = precision
    roles_in = [role for role, _e, _s in ins]
    if roles_in != ["state", "in", "params"] or [role for role, _e, _s in outs] != ["state", "out"]:
        raise CodegenError(f"a pair step needs inputs (state, in, params) and outputs "
                           f"(state, out), not {roles_in} and {[r for r, _e, _s in outs]}")
    roots = [ssa.outputs[k] for k in sorted(ssa.outputs)]
    names: dict[int, str] = {}
    lines: list[str] = []
    counts: Counter = Counter()

    def splat(i: int) -> str:
        node = nodes[i]
        if node.kind == "bool":
            raise CodegenError("a constant condition in a pair step")
        lit = c_literal(node.value, precision)
        return f"dynogen_splat_{p}({lit})"

    def operand(i: int) -> str:
        return names[i] if i in names else splat(i)

    for i in postorder(nodes, roots):
        node = nodes[i]
        if node.op == "const":
            continue
        if node.op == "input":
            role, elems, _ = ins[node.ref[0]]
            k = node.ref[1]
            if role == "in":
                field = elems[k]
                expr = f"dynogen_pair_{p}(ina->{field}, inb->{field})"
            else:
                expr = f"X->{role}[{k}u]"
            name = ("st_" if role == "state" else "in_" if role == "in" else "par_") + _c_ident(elems[k])
            lines.append(f"{indent}const {vtype} {name} = {expr};")
            names[i] = name
            continue
        a = [operand(x) for x in node.args]
        typ = mtype if node.kind == "bool" else vtype
        if node.kind == "uint":
            raise CodegenError("uint values are not computed in a pair step (run it before "
                               "integer_outputs)")
        if node.op == "bin":
            expr = f"{a[0]} {node.sym} {a[1]}"
            counts[node.sym] += 1
        elif node.op == "cmp":
            expr = f"({a[0]} {node.sym} {a[1]})"
            counts["compare"] += 1
        elif node.op == "logic":
            expr = f"({a[0]} {'&' if node.sym == '&&' else '|'} {a[1]})"
            counts["logic"] += 1
        elif node.op == "not":
            expr = f"(~{a[0]})"
            counts["logic"] += 1
        elif node.op == "neg":
            expr = f"-{a[0]}"
            counts["neg"] += 1
        elif node.op == "select":
            kind = "selm" if node.kind == "bool" else "sel"
            expr = f"dynogen_l{kind}_{p}({a[0]}, {a[1]}, {a[2]})"
            counts["select"] += 1
        elif node.op == "sqrt":
            expr = f"dynogen_lsqrt_{p}({a[0]})"
            counts["sqrt"] += 1
        elif node.op == "pow2i":
            expr = f"dynogen_lpow2i_{p}({a[0]})"
            counts["pow2i"] += 1
        else:     # pragma: no cover - the graph holds no other operation
            raise CodegenError(f"internal error: node kind {node.op}")
        name = f"{'c' if node.kind == 'bool' else 't'}{i}"
        lines.append(f"{indent}const {typ} {name} = {expr};")
        names[i] = name

    signals = signal_of(outs)
    lines.append("")
    for key in sorted(ssa.outputs):
        vid = ssa.outputs[key]
        if nodes[vid].kind != "real":
            raise CodegenError(f"output element {key} is not real-valued")
        value = operand(vid)
        role, sig = signals[key]
        elem = outs[key[0]][1][key[1]]
        if role == "state":
            lines.append(f"{indent}X->state[{key[1]}u] = {value};")
        elif sig.ctype == "uint32":
            lines.append(f"{indent}outa->{elem} = (uint32_t)({value})[0];")
            lines.append(f"{indent}outb->{elem} = (uint32_t)({value})[1];")
        else:
            lines.append(f"{indent}outa->{elem} = ({value})[0];")
            lines.append(f"{indent}outb->{elem} = ({value})[1];")
    return lines, dict(sorted(counts.items()))
