"""Validation of the controller inputs (fault handling shared by every controller).

An input is valid when it lies in its documented range; a NaN or an infinity fails
both comparisons and is therefore invalid too. While any input is invalid the
controller commands zero torque (the dyno free-wheels: the safe state of a
dynamometer), holds its whole state unchanged and sets STATUS_INPUT_FAULT. The
invalid values are replaced by 0 before any arithmetic, so no NaN or infinity is ever
computed with, let alone stored; with valid inputs the next step runs normally.
"""
from __future__ import annotations

from ..model import StatusBit
from ..signals import Signal

# status bit flags of the controller output `status`
STATUS_TUNING_LOCKED = 1
STATUS_SATURATED = 2
STATUS_ADHESION_LIMITED = 4
STATUS_INPUT_FAULT = 8
STATUS_DISABLED = 16
STATUS_STATE_RESET = 32

STATUS_BITS = (
    StatusBit("TUNING_LOCKED", STATUS_TUNING_LOCKED, "|e| > lock_error: gains inherited, not tuned"),
    StatusBit("SATURATED", STATUS_SATURATED, "torque command clamped (dyno limit or adhesion limit)"),
    StatusBit("ADHESION_LIMITED", STATUS_ADHESION_LIMITED, "clamped by the maximum-adhesion limit (32)"),
    StatusBit("INPUT_FAULT", STATUS_INPUT_FAULT, "an input is NaN, infinite or out of range: zero torque, state held"),
    StatusBit("DISABLED", STATUS_DISABLED, "enable is 0: zero torque, state held"),
    StatusBit("STATE_RESET", STATUS_STATE_RESET, "the updated state was non-finite or out of "
              "its declared bounds: reset to its initial values, zero torque (SNPI-RBF; "
              "never set by a controller without such a check)"),
)
#: macro prefix of the status flags, shared by every speed controller (same meanings)
STATUS_PREFIX = "DYNOGEN_STATUS"

#: the inputs of every dyno speed controller, with their valid ranges
SPEED_CONTROLLER_INPUTS = (
    Signal("omega_ref", unit="rad/s", range=("-omega_limit", "omega_limit"),
           doc="reference dyno speed: DM speed predicted by the DVRRT model for the next sample"),
    Signal("domega_ref", unit="rad/s^2", range=("-domega_limit", "domega_limit"),
           doc="reference acceleration (inertia term of the adhesion limit (32))"),
    Signal("omega_meas", unit="rad/s", range=("-omega_limit", "omega_limit"),
           doc="measured dyno speed"),
    Signal("fx_max", unit="N", range=(0.0, "fx_max_limit"),
           doc="adhesion-limited tyre force mu * Fz of the driven wheel (30)"),
    Signal("enable", unit="1", range=(0.0, 1.0), doc="1: control; 0: zero torque, state held"),
)

#: the outputs of every dyno speed controller
SPEED_CONTROLLER_OUTPUTS = (
    Signal("torque_cmd", unit="N*m", doc="dyno torque command, positive = motoring (load on the DM = -torque_cmd)"),
    Signal("kp", unit="N*m*s/rad", doc="proportional gain Kp(k) used this sample"),
    Signal("ki", unit="N*m/rad", doc="integral gain Ki(k) used this sample"),
    Signal("dydu", unit="rad/s/(N*m)", doc="RBF estimate of the bench Jacobian dy/du (29)"),
    Signal("inertia_torque", unit="N*m", doc="inertia-emulation part of the adhesion limit (32)"),
    Signal("adhesion_torque", unit="N*m", doc="resistance part of the adhesion limit F_x,max * R_w / G (32)"),
    Signal("status", unit="1", doc="bit flags DYNOGEN_STATUS_*", ctype="uint32"),
)


def _in_range(x, lo, hi, ops):
    return ops.logic_and(x >= lo, x <= hi)


def _bound(value, p, ops):
    """A range end of `Signal.range`: a number, or a parameter name ("-name": negated)."""
    if isinstance(value, str):
        return -p[value[1:]] if value.startswith("-") else p[value]
    return ops.const(value)


def guard_inputs(inputs, p, ops, signals=SPEED_CONTROLLER_INPUTS):
    """Return (valid, enabled, sanitised inputs) for the inputs declared in `signals`."""
    zero = ops.const(0.0)
    checks = tuple((sig.name, _bound(sig.range[0], p, ops), _bound(sig.range[1], p, ops))
                   for sig in signals)
    oks = {name: _in_range(inputs[name], lo, hi, ops) for name, lo, hi in checks}
    names = [sig.name for sig in signals]
    valid = oks[names[0]]
    for name in names[1:]:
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
