"""Emitter: CasADi SX algorithm -> SSA -> straight-line MISRA-style C99.

`emit_function` is the driver; the passes live in `codegen/passes/`, one module each,
and run in this order:

1. `ssa`: renames the SX algorithm of a casadi.Function (a list of instructions over a
   work vector whose slots CasADi reuses) into SSA form, one value per instruction
   output, merging instructions that repeat an operation on the same operands (exact:
   IEEE operations are deterministic; operand order is kept as written, so NaN payloads
   are unchanged);
2. `fuse_selects`: recognises CasADi's `if_else(c, a, b)` = IF_ELSE_ZERO(c, a) +
   IF_ELSE_ZERO(!c, b) and turns it into a real select `c ? a : b` (the sum turns -0.0
   into +0.0, the select does not, as the float reference does not);
3. `type_values`: types every value as a condition (`bool`) or a real
   (`float64_t`/`float32_t`);
4. `integer_outputs`: computes uint32 outputs (the status word) in uint32_t arithmetic;
5. `specialise`: removes dead code; when the next state is held under one condition
   (`where_tree(run, new, s)`), splits the body into the common part and
   `if (run) { ... } else { ... }`, each branch the graph specialised on the condition
   (`hold_condition`, `specialise`): a held state element is not stored;
6. `ranges`: 2^k calls the helper's variant without the range clamp where a
   conservative interval pass over the graph (`value_ranges`) proves k a non-NaN value
   in [-128, 0] (the exp of (25), whose exponent is a quotient of squares clamped from
   above); that variant is cheaper, the result the same;
7. `schedule`: orders the statements of each block to keep few values live
   (`pressure_schedule`: model-source order, each statement as late as it is needed,
   inputs read at their first use, state stored as soon as computed), so blocks still
   carry the source line and the paper's equations;
8. `comments`: the comments from the model source (source line, equation tags) before
   each block and store;
9. `write_c`: prints one single-assignment `const` local per operation, constants exact
   with round-trip digits (float32-rounded with an `f` suffix in f32).
Every real operation keeps its operands through all of this, so the results are the
reference's, bit for bit.
Only + - * /, comparisons, logic, selects and one exact helper from c_src/dynogen_math.h
(OP_POW with constant base 2) are accepted; any other operation (it would
need libm) is an error naming the operation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi

from .passes.comments import c_comment_text, comment_body, equations
from .passes.fuse_selects import fuse_selects
from .passes.integer_outputs import integer_signals
from .passes.ir import CodegenError, element_lists
from .passes.ranges import clamp_free_pow2i
from .passes.schedule import schedule_body
from .passes.specialise import split_body
from .passes.ssa import to_ssa
from .passes.type_values import type_values
from .passes.write_c import CTYPE, HELPER_ORDER, c_literal, write_body
from .trace import TracedFunction

__all__ = [
    "CTYPE", "CodegenError", "Emitted", "HELPER_ORDER", "c_comment_text", "c_literal",
    "emit_function", "equations",
]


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
    fn = tf.function
    ins, outs = element_lists(tf.in_signals), element_lists(tf.out_signals)
    ssa = to_ssa(tf)
    fused = fuse_selects(ssa)
    type_values(ssa, precision)
    n_int = integer_signals(ssa, outs, integer_names)
    body = split_body(ssa, ins, outs)
    clamp_free = clamp_free_pow2i(ssa.nodes, [i for b in body.blocks() for i in b.ops], precision)
    events = schedule_body(ssa.nodes, body, ins, outs)
    comments = comment_body(ssa.nodes, body, events, outs)
    c = write_body(ssa.nodes, body, clamp_free, events, comments, ins, outs, precision, indent)

    casadi_ops = sum(1 for k in range(fn.n_instructions())
                     if fn.instruction_id(k) not in (casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST))
    return Emitted(c.lines, sum(c.op_counts.values()), c.op_counts, fn.n_instructions(),
                   casadi_ops, fused, n_int, c.uses_infinity, c.helpers, c.local_helpers)
