"""Validation of the controller inputs (fault handling shared by every controller).

An input is valid when it lies in its documented range; a NaN or an infinity fails
both comparisons and is therefore invalid too. While any input is invalid the
controller commands zero torque (the dyno free-wheels: the safe state of a
dynamometer), holds its whole state unchanged and sets STATUS_INPUT_FAULT. The
invalid values are replaced by 0 before any arithmetic, so no NaN or infinity is ever
computed with, let alone stored; with valid inputs the next step runs normally.
"""
from __future__ import annotations

# status bit flags of the controller output `status`
STATUS_TUNING_LOCKED = 1
STATUS_SATURATED = 2
STATUS_ADHESION_LIMITED = 4
STATUS_INPUT_FAULT = 8
STATUS_DISABLED = 16

STATUS_BITS = (
    ("TUNING_LOCKED", STATUS_TUNING_LOCKED, "|e| > lock_error: gains inherited, not tuned"),
    ("SATURATED", STATUS_SATURATED, "torque command clamped (dyno limit or adhesion limit)"),
    ("ADHESION_LIMITED", STATUS_ADHESION_LIMITED, "clamped by the maximum-adhesion limit (32)"),
    ("INPUT_FAULT", STATUS_INPUT_FAULT, "an input is NaN, infinite or out of range: zero torque, state held"),
    ("DISABLED", STATUS_DISABLED, "enable is 0: zero torque, state held"),
)


def _in_range(x, lo, hi, ops):
    return ops.logic_and(x >= lo, x <= hi)


def guard_inputs(inputs, p, ops):
    """Return (valid, enabled, sanitised inputs)."""
    zero = ops.const(0.0)
    checks = (
        ("omega_ref", -p["omega_limit"], p["omega_limit"]),
        ("domega_ref", -p["domega_limit"], p["domega_limit"]),
        ("omega_meas", -p["omega_limit"], p["omega_limit"]),
        ("fx_max", zero, p["fx_max_limit"]),
        ("enable", zero, ops.const(1.0)),
    )
    oks = {name: _in_range(inputs[name], lo, hi, ops) for name, lo, hi in checks}
    valid = oks["omega_ref"]
    for name in ("domega_ref", "omega_meas", "fx_max", "enable"):
        valid = ops.logic_and(valid, oks[name])
    clean = {name: ops.where(oks[name], inputs[name], zero) for name in oks}
    enabled = clean["enable"] > ops.const(0.5)
    return valid, enabled, clean


def status_word(bits, ops):
    """Sum of the flags whose condition holds; `bits` is a sequence of (cond, flag)."""
    cond, flag = bits[0]
    total = ops.where(cond, ops.const(float(flag)), ops.const(0.0))
    for cond, flag in bits[1:]:
        total = total + ops.where(cond, ops.const(float(flag)), ops.const(0.0))
    return total
