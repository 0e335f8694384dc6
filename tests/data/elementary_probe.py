"""A probe of the portable elementary functions: every one of them on one input sample.

    outputs: sin x, cos x, atan x, sqrt(x^2 + y^2), floor x, |x|, |x| mod period
    state:   the number of samples seen (the pipeline needs a state)

Traced into C like any model, so a test can run the C against the float reference.
"""
from __future__ import annotations

import sys

from dynogen import elementary
from dynogen.model import Model
from dynogen.signals import Signal

INPUTS = (Signal("x", doc="argument"), Signal("y", doc="second argument of the root"))
OUTPUTS = tuple(Signal(name, doc=doc) for name, doc in (
    ("sin_x", "sin x"), ("cos_x", "cos x"), ("atan_x", "atan x"),
    ("root", "sqrt(x^2 + y^2)"), ("floor_x", "floor x"), ("abs_x", "|x|"),
    ("mod_x", "|x| mod period")))
STATE = (Signal("n", doc="samples seen"),)
PARAMS = (Signal("period", doc="divisor of mod_x (> 0)"),)


def params_from_config(cfg) -> dict:
    return {"period": 195.0}


def initial_state(p: dict, ops) -> dict:
    """No sample seen."""
    return {"n": ops.const(0.0)}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """Every elementary function once."""
    x, y = inputs["x"], inputs["y"]
    s, c = ops.sincos(x)
    ax = ops.fabs(x)
    out = {"sin_x": s, "cos_x": c, "atan_x": ops.atan(x), "root": ops.sqrt(x * x + y * y),
           "floor_x": ops.floor(x), "abs_x": ax,
           "mod_x": elementary.fmod_positive(ax, p["period"], ops)}
    return {"n": state["n"] + ops.const(1.0)}, out


MODEL = Model(
    name="elementary-probe", c_prefix="elementary_probe", doc="the portable elementary functions",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(elementary, sys.modules[__name__]))
