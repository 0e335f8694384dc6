"""Baseline speed controllers for the paper's comparison (Section V-B, Fig. 9).

Both take the SNPI-RBF controller's inputs, produce its outputs, and share its input
guard, torque band (adhesion limit (32)) and conditional integration, so that only
the control law differs:
- `pi`: fixed-gain PI with Table III's initial gains (the SNPI-RBF with tuning off);
- `smc`: a sliding-mode speed controller after the PMSM speed SMC the paper compares
  with: sliding surface s = e + lambda * integral(e), control
  u = k_lin * s + K * sat(s / phi) (boundary layer phi against chattering).
`kp`/`ki` outputs report the fixed PI gains; the SMC reports k_lin and 0.
"""
from __future__ import annotations

from ..config import BenchConfig
from .adhesion_limit import clamp, limit_flags, torque_band, windup
from .input_guard import (STATUS_ADHESION_LIMITED, STATUS_DISABLED, STATUS_INPUT_FAULT,
                          STATUS_SATURATED, guard_inputs, status_word)
from .signals import Signal
from .snpi_rbf import params_from_config as snpi_params

STATE = (Signal("xi", unit="rad", doc="integral of the speed error"),)


def params_from_config(cfg: BenchConfig) -> dict:
    p = snpi_params(cfg)
    bl = cfg.baselines
    p.update({"smc_lambda": bl.smc_lambda, "smc_gain": bl.smc_gain,
              "smc_boundary": bl.smc_boundary, "smc_linear_gain": bl.smc_linear_gain})
    return p


def initial_state(p: dict, ops) -> dict:
    return {"xi": ops.const(0.0)}


def _limited_step(state, inputs, p, ops, law):
    """Common frame: guard, law(e, xi) -> (u_unsat, kp, ki), band, anti-windup, status."""
    valid, enabled, u_in = guard_inputs(inputs, p, ops)
    run = ops.logic_and(valid, enabled)
    e = u_in["omega_ref"] - u_in["omega_meas"]
    xi_next = state["xi"] + p["ts"] * e
    lo, hi, inertia_torque, adhesion_torque, lo_adh, hi_adh = torque_band(
        u_in["domega_ref"], u_in["fx_max"], p, ops)
    u_try, _, _ = law(e, xi_next)
    xi = ops.where(windup(u_try, e, lo, hi, ops), state["xi"], xi_next)
    u_law, kp, ki = law(e, xi)
    u = clamp(u_law, lo, hi, ops)
    saturated, adhesion_limited = limit_flags(u_law, lo, hi, lo_adh, hi_adh, p, ops)
    status = status_word((
        (ops.logic_and(run, saturated), STATUS_SATURATED),
        (ops.logic_and(run, adhesion_limited), STATUS_ADHESION_LIMITED),
        (ops.logic_not(valid), STATUS_INPUT_FAULT),
        (ops.logic_and(valid, ops.logic_not(enabled)), STATUS_DISABLED),
    ), ops)
    zero = ops.const(0.0)
    new_state = {"xi": ops.where(run, xi, state["xi"])}
    outputs = {"torque_cmd": ops.where(run, u, zero), "kp": kp, "ki": ki, "dydu": zero,
               "inertia_torque": inertia_torque, "adhesion_torque": adhesion_torque,
               "status": status}
    return new_state, outputs


def pi_step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """Fixed-gain PI: u = Kp e + Ki integral(e)."""
    def law(e, xi):
        return p["kp_initial"] * e + p["ki_initial"] * xi, p["kp_initial"], p["ki_initial"]
    return _limited_step(state, inputs, p, ops, law)


def smc_step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """Sliding-mode: s = e + lambda integral(e), u = k_lin s + K sat(s / phi)."""
    one = ops.const(1.0)

    def law(e, xi):
        s = e + p["smc_lambda"] * xi
        switching = clamp(s / p["smc_boundary"], -one, one, ops)
        return (p["smc_linear_gain"] * s + p["smc_gain"] * switching,
                p["smc_linear_gain"], ops.const(0.0))
    return _limited_step(state, inputs, p, ops, law)
