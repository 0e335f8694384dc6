"""Drive motors (DM) of the DEP under test, modelled as torque sources.

The MCU's torque loop is a first-order lag with time constant
driveline.dm_torque_time_constant, discretised exactly for a command held over the
step (zero-order hold):
    T(k+1) = T_c + (T(k) - T_c) exp(-dt / tau),
where the effective command T_c is the command clipped to +-dm_torque_max and set to
zero if it would motor the machine (torque in the direction of rotation) at or beyond
dm_speed_max. Generating (braking) torque stays available at any speed.

Model "drive-motor" (one per side): input the VCU's torque command and the motor speed,
state and output the air-gap torque T(k+1) applied over the coming control sample (the
DVRRT model and the bench receive it); exp(-ts / tau) is a parameter, computed from the
configuration.
"""
from __future__ import annotations

import math
import sys

from ..model import Model
from ..ops import FLOAT64
from ..signals import Signal
from .params import ParamView, plant_params, subset


def lag_factor(dt: float, tau: float) -> float:
    """exp(-dt / tau) of the exact first-order lag, computed once from the configuration."""
    return math.exp(-dt / tau)


def dm_torque_lag_step(torque, torque_cmd, speed, lag, p, ops=FLOAT64):
    """DM air-gap torque after one step whose lag factor exp(-dt / tau) is `lag` (N m)."""
    c = ops.const
    t_max = p.dm_torque_max
    cmd = ops.where(torque_cmd > t_max, t_max, ops.where(torque_cmd < -t_max, -t_max, torque_cmd))
    motoring_too_fast = ops.logic_and(ops.fabs(speed) >= p.dm_speed_max, cmd * speed > c(0.0))
    cmd = ops.where(motoring_too_fast, c(0.0), cmd)       # no motoring beyond top speed
    return cmd + (torque - cmd) * lag                     # exact first-order lag


def dm_torque_step(torque, torque_cmd, speed, p, dt: float, ops=FLOAT64):
    """DM air-gap torque after dt (N m) from the torque now, the command and the shaft speed (rad/s)."""
    return dm_torque_lag_step(torque, torque_cmd, speed, ops.const(lag_factor(dt, p.dm_tau)), p, ops)


# --------------------------------------------------------------------------------------
# the model (one drive motor, one side: two instances in the loop)
# --------------------------------------------------------------------------------------
INPUTS = (
    Signal("torque_cmd", unit="N*m", range=("-dm_torque_max", "dm_torque_max"),
           doc="torque command of the VCU"),
    Signal("omega", unit="rad/s", range=("-dm_speed_max", "dm_speed_max"),
           doc="motor shaft speed the MCU measures (the bench DM speed of the last sample)"),
)
OUTPUTS = (Signal("torque", unit="N*m", doc="air-gap torque over the coming sample T(k+1)"),)
STATE = (Signal("torque", unit="N*m", doc="air-gap torque T(k)"),)
PARAMS = (
    Signal("dm_torque_max", unit="N*m", doc="torque limit of the DM"),
    Signal("dm_speed_max", unit="rad/s", doc="top speed: no motoring torque at or beyond it"),
    Signal("lag", doc="exp(-ts / tau) of the torque loop over one control sample"),
)


def params_from_config(cfg) -> dict:
    """The drive motor's parameters (SI) from the bench configuration."""
    pp = plant_params(cfg)
    return dict(subset(pp, ("dm_torque_max", "dm_speed_max")),
                lag=lag_factor(cfg.controller.sample_time, pp.dm_tau))


def initial_state(p: dict, ops) -> dict:
    """No torque."""
    return {"torque": ops.const(0.0)}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One control sample: the torque lag towards the limited command."""
    torque = dm_torque_lag_step(state["torque"], inputs["torque_cmd"], inputs["omega"],
                                p["lag"], ParamView.of(p), ops)
    return {"torque": torque}, {"torque": torque}


MODEL = Model(
    name="drive-motor", c_prefix="dynogen_dm",
    doc="drive motor of the DEP under test: the MCU's torque loop as an exact first-order lag",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(sys.modules[__name__],), title="Drive motor (DEP under test)")
