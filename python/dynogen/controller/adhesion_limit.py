"""Maximum-adhesion limit of the dyno torque command, (30)-(32), and the output clamp.

(30) F_x,max = mu * F_z is computed by the real-time model and arrives as the input
`fx_max`. The load the DM may see is bounded by what the tyre can transmit plus the
inertia the bench must emulate (32):
    T_load = (J1 / G^2 + J2) * domega + F_x,max * R_w / G.
The dyno torque (positive = motoring, so load = -torque) is kept inside
    [-(J_e * domega + F_x,max * R_w / G),  -(J_e * domega - F_x,max * R_w / G)]
intersected with the dyno's own limit [-T_max, T_max] (both ends are clamped into it, so
the band is never empty and the command never exceeds the dyno limit). J_e is `j_emulated`: the
paper's J1/G^2 + J2 less the dyno rotor inertia Jd, which the bench adds by itself
(a refinement of (32), see README).
"""
from __future__ import annotations


def torque_band(domega_ref, fx_max, p, ops):
    """Return (lo, hi, inertia part, adhesion part, lo_adh, hi_adh) of the torque command."""
    inertia_torque = p["j_emulated"] * domega_ref          # (32) inertia emulation part
    adhesion_torque = fx_max * p["adhesion_lever"]         # (30),(32) F_x,max * R_w / G
    hi_adh = adhesion_torque - inertia_torque
    lo_adh = -adhesion_torque - inertia_torque
    t_max = p["torque_max"]
    hi = clamp(hi_adh, -t_max, t_max, ops)   # both ends inside the dyno limit, so the band
    lo = clamp(lo_adh, -t_max, t_max, ops)   # is never empty: lo_adh <= hi_adh as fx_max >= 0
    return lo, hi, inertia_torque, adhesion_torque, lo_adh, hi_adh


def clamp(x, lo, hi, ops):
    """min(max(x, lo), hi) with fixed operand order; hi wins if lo > hi."""
    return ops.fmin(ops.fmax(x, lo), hi)


def limit_flags(u_unsat, lo, hi, lo_adh, hi_adh, p, ops):
    """(saturated, adhesion-limited): the command is clamped, and by the band of (32)."""
    saturated = ops.logic_or(u_unsat > hi, u_unsat < lo)
    adhesion_limited = ops.logic_or(ops.logic_and(u_unsat > hi_adh, hi_adh < p["torque_max"]),
                                    ops.logic_and(u_unsat < lo_adh, lo_adh > -p["torque_max"]))
    return saturated, adhesion_limited


def windup(u_unsat, e, lo, hi, ops):
    """True when integrating e would drive an already saturated output further out."""
    return ops.logic_or(ops.logic_and(u_unsat > hi, e > ops.const(0.0)),
                        ops.logic_and(u_unsat < lo, e < ops.const(0.0)))
