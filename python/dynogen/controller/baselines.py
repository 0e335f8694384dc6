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

import sys

from .. import elementary
from ..config import BenchConfig
from ..model import Model
from ..signals import Signal
from . import adhesion_limit, input_guard
from .adhesion_limit import clamp, limit_flags, torque_band, windup
from .input_guard import (SPEED_CONTROLLER_INPUTS, SPEED_CONTROLLER_OUTPUTS, STATUS_BITS,
                          STATUS_ADHESION_LIMITED, STATUS_DISABLED, STATUS_INPUT_FAULT,
                          STATUS_SATURATED, guard_inputs, status_word)
from .snpi_rbf import params_from_config as snpi_params

STATE = (Signal("xi", unit="rad", doc="integral of the speed error"),)

#: the parameters both baselines read (the SNPI-RBF's limits and initial gains, and the SMC's)
PARAMS = (
    Signal("ts", unit="s", doc="sample time"),
    Signal("kp_initial", unit="N*m*s/rad", doc="fixed PI proportional gain (Table III's initial Kp)"),
    Signal("ki_initial", unit="N*m/rad", doc="fixed PI integral gain (Table III's initial Ki)"),
    Signal("torque_max", unit="N*m", doc="dyno torque limit"),
    Signal("j_emulated", unit="kg*m^2", doc="inertia of (32): J1/G^2 + J2 - Jd"),
    Signal("adhesion_lever", unit="m", doc="R_w / G of (32)"),
    Signal("omega_limit", unit="rad/s"), Signal("domega_limit", unit="rad/s^2"),
    Signal("fx_max_limit", unit="N"),
    Signal("smc_lambda", unit="1/s", doc="SMC sliding surface s = e + lambda integral(e)"),
    Signal("smc_gain", unit="N*m", doc="SMC switching gain K"),
    Signal("smc_boundary", unit="rad/s", doc="SMC boundary layer phi"),
    Signal("smc_linear_gain", unit="N*m*s/rad", doc="SMC linear gain k_lin"),
)


def params_from_config(cfg: BenchConfig) -> dict:
    p = snpi_params(cfg)
    bl = cfg.baselines
    p.update({"smc_lambda": bl.smc_lambda, "smc_gain": bl.smc_gain,
              "smc_boundary": bl.smc_boundary, "smc_linear_gain": bl.smc_linear_gain})
    return {sig.name: p[sig.name] for sig in PARAMS}


def initial_state(p: dict, ops) -> dict:
    """Zero integral of the speed error."""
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


def _model(name: str, c_prefix: str, title: str, doc: str, step_fn) -> Model:
    return Model(
        name=name, c_prefix=c_prefix, doc=doc, title=title,
        algorithm=(step_fn.__doc__ or "") + "\n\n" + __doc__[__doc__.index("Both take"):],
        inputs=SPEED_CONTROLLER_INPUTS, outputs=SPEED_CONTROLLER_OUTPUTS,
        state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
        params_from_config=params_from_config, initial_state=initial_state, step=step_fn,
        traced_modules=(elementary, input_guard, adhesion_limit, sys.modules[__name__]),
        status_bits=STATUS_BITS, status_prefix=input_guard.STATUS_PREFIX,
        role="speed-controller")


PI_MODEL = _model("pi", "dynogen_pi", "Fixed-gain PI dynamometer speed controller (baseline)",
                  "fixed-gain PI baseline with Table III's initial gains", pi_step)
SMC_MODEL = _model("smc", "dynogen_smc", "Sliding-mode dynamometer speed controller (baseline)",
                   "sliding-mode baseline with a boundary layer against chattering", smc_step)
