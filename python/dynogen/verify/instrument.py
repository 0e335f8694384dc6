"""Decision-coverage instrumentation of a generated source (a text transformation).

Takes the text of one generated model source, its precision and the model's C prefix;
gives the instrumented text and the list of decisions it counts (`coverage` measures
and judges them; `cbuild` compiles the text).

The emitter writes one single-assignment statement per line, so every decision of the
generated code is one line of one of these forms:

    const float64_t t62 = <p>sel_f64(c61, t60, (-708.0));        a select: each
    const float64_t t62 = c61 ? t60 : (-708.0);                  `ops.where`, fmin/fmax,
                                                                 clamp, if_else
    const bool c563 = <p>or_f64(c560, c562);                     a condition
    const bool c560 = (par_lock_error < t29);                    (logic, comparison)

    if (c24) {                                                   a branch: the step
                                                                 runs or holds the state
(the emitter puts the `c ? a : b` into small static helpers `<p>sel_*`, `<p>selu_*`,
`<p>selc_*`, called once per select; <p> is any identifier prefix). `instrument_source`
wraps the condition of every select and every `if`, and the value of every `bool`
local, in a counting call:

    const float64_t t62 = <p>sel_f64(<prefix>_cov_hit_f64(7u, c61), t60, (-708.0));

The call returns its argument unchanged, so the instrumented model computes the same
bits. The counters and their read/clear API (`<prefix>_cov_size_<p>`,
`<prefix>_cov_read_<p>`, `<prefix>_cov_clear_<p>`) come from templates/coverage.c.j2
and are placed after the last #include.

Each decision carries its line in the generated file, its C text, the enclosing
function and the chain of model-source lines it came from (the emitter's comments).
"""
from __future__ import annotations

import re

from . import ctext

_SELECT = re.compile(r"^(?P<ind>\s*)const (?P<type>\w+) (?P<name>\w+) = "
                     r"(?P<cond>[^?;]+?) \? (?P<a>[^?:;]+) : (?P<b>[^?:;]+);\s*$")
_SELECT_CALL = re.compile(r"^(?P<ind>\s*)const (?P<type>\w+) (?P<name>\w+) = "
                          r"(?P<fn>(?:\w*_)?sel[uc]?_f(?:32|64))\((?P<cond>[^,()]+), (?P<rest>[^;]+)\);\s*$")
_BOOL = re.compile(r"^(?P<ind>\s*)const bool (?P<name>\w+) = (?P<expr>[^?;]+);\s*$")
_COMMENT = re.compile(r"^\s*/\* (?P<text>.*) \*/\s*$")
#: an emitter comment naming a model-source line: "[(eq) ]module.function line N: code"
_ORIGIN = re.compile(r"^(?:\(\d+\)(?:-\(\d+\))?\s+)*[A-Za-z_]\w*\.[A-Za-z_]\w* line \d+")
_IF = re.compile(r"^(?P<ind>\s*)if \((?P<cond>[^()]+)\) \{\s*$")
_FUNC = re.compile(r"^void (?P<name>\w+)\(")


def instrument_source(text: str, precision: str, prefix: str) -> tuple[str, list[dict]]:
    """(instrumented C text, decisions) for one generated source of the model `prefix`."""
    hit = ctext.coverage_hit(prefix, precision)
    lines = text.split("\n")
    decisions: list[dict] = []
    out_lines: list[str] = []
    stack: dict[int, str] = {}
    function = ""

    def decision(kind: str, form: str, lineno: int, name: str, code: str, condition: str) -> int:
        ident = len(decisions)
        decisions.append({"id": ident, "kind": kind, "form": form, "line": lineno,
                          "function": function, "name": name, "code": code,
                          "condition": condition, "origin": [stack[d] for d in sorted(stack)]})
        return ident

    for lineno, line in enumerate(lines, start=1):
        fm = _FUNC.match(line)
        if fm:
            function = fm.group("name")
            stack = {}
        cm = _COMMENT.match(line)
        if cm:
            ctext_ = cm.group("text")
            depth = 0
            while ctext_.startswith("> "):
                depth += 1
                ctext_ = ctext_[2:]
            if _ORIGIN.match(ctext_):          # other comments (sections, stores) are not origins
                stack = {d: t for d, t in stack.items() if d < depth}
                stack[depth] = ctext_
            out_lines.append(line)
            continue
        im = _IF.match(line)
        if im:
            ident = decision("select", "if", lineno, f"if@{lineno}", line.strip(),
                             im.group("cond").strip())
            out_lines.append(f"{im.group('ind')}if ({hit}({ident}u, {im.group('cond')})) {{")
            continue
        if line.count("?") > 1 and not line.lstrip().startswith("/*"):
            raise ValueError(f"line {lineno}: more than one '?' in a statement: {line.strip()}")
        sm = _SELECT.match(line)
        if sm:
            ident = decision("select", "?:", lineno, sm.group("name"), line.strip(),
                             sm.group("cond").strip())
            line = (f"{sm.group('ind')}const {sm.group('type')} {sm.group('name')} = "
                    f"{hit}({ident}u, {sm.group('cond')}) ? {sm.group('a')} : {sm.group('b')};")
        elif (cm_ := _SELECT_CALL.match(line)) is not None:
            ident = decision("select", "call", lineno, cm_.group("name"), line.strip(),
                             cm_.group("cond").strip())
            line = (f"{cm_.group('ind')}const {cm_.group('type')} {cm_.group('name')} = "
                    f"{cm_.group('fn')}({hit}({ident}u, {cm_.group('cond')}), {cm_.group('rest')});")
        elif (bm := _BOOL.match(line)) is not None:
            ident = decision("condition", "bool", lineno, bm.group("name"), line.strip(),
                             bm.group("name"))
            line = f"{bm.group('ind')}const bool {bm.group('name')} = {hit}({ident}u, {bm.group('expr')});"
        out_lines.append(line)
    last_inc = max(i for i, ln in enumerate(out_lines) if ln.startswith("#include"))
    out_lines.insert(last_inc + 1, ctext.coverage_c(prefix, precision, len(decisions)))
    return "\n".join(out_lines), decisions
