"""Modelled VCU of the DEP under test: pedal -> left/right DM torque commands.

  1. total demand T = pedal * 2 dm_torque_max;
  2. split: T_l = T/2 - dT/2, T_r = T/2 + dT/2 with the optional direct-yaw-moment
     term dT = vcu.yaw_moment_gain (r_ref - r) (more torque on the right yaws the car
     to the left, see vehicle.py); off with the default gain 0 (equal split);
  3. anti-slip, per front wheel: when |lambda| exceeds the onset
         lambda_on = vcu.slip_ratio_max - dm_torque_max / vcu.anti_slip_gain,
     the torque magnitude on that side is reduced by vcu.anti_slip_gain
     (|lambda| - lambda_on), towards zero and never past it;
  4. each command clipped to +-dm_torque_max.

The onset is placed so that the cut reaches dm_torque_max, i.e. removes any command,
at |lambda| = slip_ratio_max: a wheel that cannot carry the demanded torque settles
where the remaining torque equals what the tyre transmits, which is always below
slip_ratio_max (0.2, the paper's bound). A cut starting at slip_ratio_max itself (a
plain proportional regulator) would settle at slip_ratio_max + excess / gain, above
the bound. The configuration must therefore have anti_slip_gain = 0 (anti-slip off) or
anti_slip_gain >= dm_torque_max / slip_ratio_max (checked in params).

The slip ratios are the vehicle model's (or an estimator's) of the last sample. The
commands depend on the inputs only; the state holds the last commands sent.

Model "vcu": inputs the driver's pedal and wheel angle and the vehicle signals of the
last sample (V_x, r, front slip ratios), outputs the two DM torque commands.
"""
from __future__ import annotations

import sys

from ..model import Model
from ..ops import FLOAT64
from ..signals import Signal
from . import driver
from .driver import yaw_rate_gain
from .params import ParamView, plant_params, subset


def _anti_slip(torque, slip, p, ops):
    c = ops.const
    zero = c(0.0)
    a_slip = ops.fabs(slip)
    excess = a_slip - p.anti_slip_onset
    cut = p.anti_slip_gain * excess
    cut_pos = ops.where(torque > cut, torque - cut, zero)          # motoring: towards zero
    cut_neg = ops.where(-torque > cut, torque + cut, zero)         # generating: towards zero
    reduced = ops.where(torque > zero, cut_pos, cut_neg)
    reduced = ops.where(a_slip >= p.slip_ratio_max, zero, reduced)  # the full cut, exactly
    return ops.where(excess <= zero, torque, reduced)


def torque_split(pedal, slip_ratio_fl, slip_ratio_fr, yaw_rate, yaw_rate_ref, p, ops=FLOAT64):
    """(T_l, T_r) DM torque commands, N m."""
    c = ops.const
    t_max = p.dm_torque_max
    total = pedal * c(2.0) * t_max
    dt_yaw = p.yaw_moment_gain * (yaw_rate_ref - yaw_rate)
    t_l = _anti_slip(c(0.5) * (total - dt_yaw), slip_ratio_fl, p, ops)
    t_r = _anti_slip(c(0.5) * (total + dt_yaw), slip_ratio_fr, p, ops)
    t_l = ops.where(t_l > t_max, t_max, ops.where(t_l < -t_max, -t_max, t_l))
    t_r = ops.where(t_r > t_max, t_max, ops.where(t_r < -t_max, -t_max, t_r))
    return t_l, t_r


def yaw_rate_reference(vx, delta, p, ops=FLOAT64):
    """Desired yaw rate for the yaw-moment term, rad/s: the steady-state response
    r = V_x delta / (l + k V_x^2) of the weakly understeering vehicle the driver model
    assumes ((10) divided by V_x), with V_x kept >= 0."""
    zero = ops.const(0.0)
    return yaw_rate_gain(ops.where(vx > zero, vx, zero), p, ops) * delta


# --------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------
INPUTS = (
    Signal("pedal", range=(-1.0, 1.0), doc="driver's pedal (8), positive = drive"),
    Signal("delta", unit="rad", range=(-1.0, 1.0), doc="front wheel angle, positive = left"),
    Signal("vx", unit="m/s", range=(-5.0, 60.0), doc="longitudinal speed V_x"),
    Signal("yaw_rate", unit="rad/s", range=(-2.0, 2.0), doc="yaw rate r"),
    Signal("slip_fl", range=(-1.0, 1.0), doc="slip ratio (13) of the front left wheel"),
    Signal("slip_fr", range=(-1.0, 1.0), doc="slip ratio (13) of the front right wheel"),
)
OUTPUTS = (
    Signal("torque_cmd_l", unit="N*m", doc="torque command of the left DM"),
    Signal("torque_cmd_r", unit="N*m", doc="torque command of the right DM"),
)
STATE = (
    Signal("torque_cmd_l", unit="N*m", doc="last command sent to the left DM"),
    Signal("torque_cmd_r", unit="N*m", doc="last command sent to the right DM"),
)
PARAMS = (
    Signal("dm_torque_max", unit="N*m", doc="torque limit of each DM"),
    Signal("yaw_moment_gain", unit="N*m*s/rad", doc="direct-yaw-moment gain (0: equal split)"),
    Signal("slip_ratio_max", doc="slip ratio at which the anti-slip removes any command"),
    Signal("anti_slip_gain", unit="N*m", doc="torque removed per unit slip ratio beyond the onset"),
    Signal("anti_slip_onset", doc="slip ratio where the cut starts (+inf: anti-slip off)"),
    Signal("l", unit="m", doc="wheelbase of the reference vehicle (10)"),
    Signal("k_us", unit="s^2/m", doc="understeer parameter k of (10)"),
)
PARAM_NAMES = tuple(s.name for s in PARAMS)


def params_from_config(cfg) -> dict:
    """The VCU's parameters (SI) from the bench configuration."""
    return subset(plant_params(cfg), PARAM_NAMES)


def initial_state(p: dict, ops) -> dict:
    """No command sent yet."""
    zero = ops.const(0.0)
    return {"torque_cmd_l": zero, "torque_cmd_r": zero}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One control sample: pedal to the two DM torque commands."""
    pv = ParamView.of(p)
    u = inputs
    r_ref = yaw_rate_reference(u["vx"], u["delta"], pv, ops)
    t_l, t_r = torque_split(u["pedal"], u["slip_fl"], u["slip_fr"], u["yaw_rate"], r_ref, pv, ops)
    out = {"torque_cmd_l": t_l, "torque_cmd_r": t_r}
    return dict(out), out


MODEL = Model(
    name="vcu", c_prefix="dynogen_vcu",
    doc="VCU of the DEP under test: torque split, direct yaw moment and anti-slip",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(driver, sys.modules[__name__]), title="VCU (DEP under test)")
