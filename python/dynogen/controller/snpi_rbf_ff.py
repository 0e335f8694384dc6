"""SNPI-RBF with a feedforward of the load the real-time model predicts for the DM.

The DVRRT model that predicts the reference speed omega_ref(k+1) also knows the load it
puts on the DM shaft over the same sample, T_model = (J1/G^2 + J2) domega + F_x R_w / G
(`plant.theoretical_load.dm_shaft_load`, the exact counterpart of (32) with the actual
tyre force, positive = resisting the DM). For the DM on the bench to move as in the
model, the shaft must carry T_model while the dyno rotor (inertia Jd) follows
domega_ref:

    Jd domega_ref = T_shaft + T_dyno,  T_shaft = T_model
    =>  T_dyno = Jd domega_ref - T_model          (torque_cmd sign: positive = motoring)

The feedforward is that torque, scaled by k_ff and smoothed by a first-order lag
(time constant tau_ff, exact discretisation, a = 1 - exp(-ts / tau_ff)):

    u_ff(k) = u_ff(k-1) + a (k_ff (Jd domega_ref(k) - T_model(k)) - u_ff(k-1))

It is added to the PI output of (24) before the clamp to the dyno and adhesion band
of (32) and before the conditional-integration decision (`snpi_rbf.step(...,
feedforward=...)`), so
  * the SNPI-RBF's equations (23)-(29) are unchanged: the neuron tunes Kp, Ki on the
    speed error, the RBF identifies the bench from the command it actually gets;
  * the command never leaves the band of (32), and the feedforward alone respects
    it: unsmoothed it is -(J_e domega + F_x R_w / G) with J_e = J1/G^2 + J2 - Jd, inside
    [-(J_e domega + F_x,max R_w / G), -(J_e domega - F_x,max R_w / G)] as |F_x| <= F_x,max;
  * the integrator stops when the whole command saturates, not the PI part alone.
The PI then corrects only what the prediction misses (shaft mode, dyno torque lag,
encoder) instead of waiting for the DM to run ahead of the reference: with Table
III's initial Kp = 5, the SNPI-RBF alone reaches 2.7 % speed error at the drive
cycle's first launch. The smoothing keeps the dyno from doubling the excitation of
the lightly damped 132 Hz shaft mode at every DM torque step (an unsmoothed
feedforward pushes the dyno end against the DM end of the shaft in the same sample).

The input `load_model` (N*m) is validated like the others: NaN, infinite or outside
[-load_model_limit, load_model_limit] sets STATUS_INPUT_FAULT (zero torque, the whole
state, u_ff included, held).
"""
from __future__ import annotations

import dataclasses
import math
import sys

from ..config import BenchConfig
from ..signals import Signal
from . import snpi_rbf

INPUTS = snpi_rbf.INPUTS + (
    Signal("load_model", unit="N*m", range=("-load_model_limit", "load_model_limit"),
           doc="load the real-time model puts on the DM shaft over the sample, "
               "(J1/G^2 + J2) domega + F_x R_w / G (positive = resisting the DM)"),
)

FF_STATE = (
    Signal("load_ff", unit="N*m", doc="smoothed load feedforward u_ff(k-1)"),
)

FF_PARAMS = (
    Signal("load_ff_gain", doc="k_ff: share of Jd domega_ref - load_model fed forward"),
    Signal("load_ff_smoothing", doc="a = 1 - exp(-ts / tau_ff) of the feedforward's lag "
                                    "(1: no smoothing)"),
    Signal("dyno_inertia", unit="kg*m^2", doc="dyno rotor inertia Jd, accelerated by the "
                                             "dyno along domega_ref"),
    Signal("load_model_limit", unit="N*m", doc="valid range of load_model: +-limit"),
)


def params_from_config(cfg: BenchConfig) -> dict:
    """The SNPI-RBF's parameters and the feedforward's (SI)."""
    ctl = cfg.controller
    p = snpi_rbf.params_from_config(cfg)
    tau = ctl.load_ff_time_constant
    p.update({"load_ff_gain": ctl.load_ff_gain,
              "load_ff_smoothing": 1.0 if tau == 0.0 else -math.expm1(-ctl.sample_time / tau),
              "dyno_inertia": cfg.bench.dyno_inertia,
              "load_model_limit": ctl.load_model_limit})
    return p


def initial_state(p: dict, ops) -> dict:
    """The SNPI-RBF's initial state and no feedforward yet."""
    return {**snpi_rbf.initial_state(p, ops), "load_ff": ops.const(0.0)}


def load_feedforward(u_in: dict, state: dict, p: dict, ops):
    """(u_ff(k), its state entry): k_ff (Jd domega_ref - T_model) through the first-order
    lag; N*m, torque_cmd's sign (the dyno torque that makes the shaft carry the model's
    DM load while the dyno rotor follows the reference)."""
    target = p["load_ff_gain"] * (p["dyno_inertia"] * u_in["domega_ref"] - u_in["load_model"])
    u_ff = state["load_ff"] + p["load_ff_smoothing"] * (target - state["load_ff"])
    return u_ff, {"load_ff": u_ff}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """SNPI-RBF step (23)-(32), the load feedforward added to the PI output of (24)."""
    return snpi_rbf.step(state, inputs, p, ops, signals=INPUTS, feedforward=load_feedforward)


def _model():
    base = snpi_rbf.model_of(
        "snpi-rbf-ff", "dynogen_snpi_ff",
        "SNPI-RBF speed controller (23)-(32) plus a feedforward of the real-time model's "
        "DM load", step, inputs=INPUTS, modules=(sys.modules[__name__],))
    note = __doc__[__doc__.index("The DVRRT model"):__doc__.index("The input")]
    return dataclasses.replace(
        base,
        algorithm=base.algorithm.rstrip() + "\n\nLoad feedforward (snpi-rbf-ff):\n" + note.rstrip(),
        state_signals=lambda p: base.state_signals(p) + FF_STATE,
        param_signals=lambda p: base.param_signals(p) + FF_PARAMS,
        params_from_config=params_from_config, initial_state=initial_state)


MODEL = _model()
