"""The passes of the emitter, one module each, in the order `emit.emit_function` runs them.

ir              the intermediate representation every pass shares (`Node`, `SSA`, graph walks)
ssa             CasADi SX algorithm -> SSA graph with value numbering
fuse_selects    IF_ELSE_ZERO pairs -> real selects
type_values     bool/real kinds, conversions where a value is used as the other kind
integer_outputs uint32 outputs rebuilt in uint32_t arithmetic
specialise      dead code removed, body split on the condition that holds the state
ranges          value intervals: which 2^k may skip the helper's range clamp
schedule        statement order of each block (few live values)
comments        model-source comments of each statement and store
write_c         the C text

Data flows one way: a module imports only `ir` and modules listed above it.
"""
