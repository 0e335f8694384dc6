"""A first-order low-pass with an output clamp: the recipe of README "Add your own controller".

    y(k) = y(k-1) + a (u(k) - y(k-1)),   a = ts / (tau + ts)
    out  = min(max(y(k), -y_max), y_max), status 1 while clamped

Written once on the `ops` namespace; one `Model` describes it to the pipeline.
"""
from __future__ import annotations

import sys

from dynogen.model import Model, StatusBit
from dynogen.signals import Signal

INPUTS = (Signal("u", unit="N*m", range=(-1000.0, 1000.0), doc="input"),)
OUTPUTS = (Signal("y", unit="N*m", doc="filtered and clamped output"),
           Signal("status", doc="bit flags", ctype="uint32"))
STATE = (Signal("y", unit="N*m", doc="filter state y(k-1)"),)
PARAMS = (Signal("a", doc="filter coefficient ts / (tau + ts)"),
          Signal("y_max", unit="N*m", doc="output clamp"))
CLAMPED = StatusBit("CLAMPED", 1, "the output is clamped at +-y_max")


def params_from_config(cfg) -> dict:
    ts = cfg.controller.sample_time
    return {"a": ts / (0.01 + ts), "y_max": cfg.controller.torque_max}


def initial_state(p: dict, ops) -> dict:
    """Zero output."""
    return {"y": ops.const(0.0)}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One sample of the low-pass and its clamp."""
    y = state["y"] + p["a"] * (inputs["u"] - state["y"])
    lo = -p["y_max"]
    out = ops.fmin(ops.fmax(y, lo), p["y_max"])
    clamped = ops.logic_or(y > p["y_max"], y < lo)
    status = ops.where(clamped, ops.const(1.0), ops.const(0.0))
    return {"y": y}, {"y": out, "status": status}


MODEL = Model(
    name="toy-lowpass", c_prefix="toy_lowpass", doc="first-order low-pass with a clamp",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(sys.modules[__name__],), status_bits=(CLAMPED,))
