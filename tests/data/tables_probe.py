"""A probe of the scenario lookups (dynogen.plant.tables) on the drive-cycle tables.

    inputs:  x (ground position), t (scenario time)
    outputs: path y and dy/dx at x, reference speed and its slope at t, mu on both sides

Its parameters are the drive-cycle scenario's tables, with two adhesion strips on the
left and one on the right added, so every lookup has entries to select among.
"""
from __future__ import annotations

import sys

from dynogen.model import Model
from dynogen.plant import tables
from dynogen.signals import Signal

INPUTS = (Signal("x", unit="m", doc="ground position"), Signal("t", unit="s", doc="scenario time"))
OUTPUTS = tuple(Signal(n, doc=d) for n, d in (
    ("y_path", "path y at x"), ("slope", "path dy/dx at x"), ("v_ref", "reference speed at t"),
    ("dv_ref", "its slope at t"), ("mu_l", "mu at x, left"), ("mu_r", "mu at x, right")))
STATE = (Signal("n", doc="samples seen"),)
STRIPS = ((40.0, 80.0, "l", 0.03), (100.0, 120.0, "r", 0.2), (60.0, 150.0, "l", 0.6))


def params_from_config(cfg) -> dict:
    from dynogen.plant.road import AdhesionMap
    from dynogen.scenarios.definitions import build_scenario
    sc = build_scenario("drive-cycle", cfg)
    out = {}
    out.update(sc.path.table(tables.PATH_SEGMENTS).params())
    out.update(sc.speed.table(tables.SPEED_POINTS).params())
    out.update(AdhesionMap(cfg.tyre.mu_nominal, STRIPS).table(tables.ADHESION_STRIPS).params())
    return out


def initial_state(p: dict, ops) -> dict:
    """No sample seen."""
    return {"n": ops.const(0.0)}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """Every lookup once."""
    y, slope = tables.PathTable.from_params(p).lookup(inputs["x"], ops)
    v, dv = tables.speed_at(inputs["t"], tables.SpeedTable.from_params(p), ops)
    adhesion = tables.AdhesionTable.from_params(p)
    out = {"y_path": y, "slope": slope, "v_ref": v, "dv_ref": dv,
           "mu_l": tables.mu_at(inputs["x"], "l", adhesion, ops),
           "mu_r": tables.mu_at(inputs["x"], "r", adhesion, ops)}
    return {"n": state["n"] + ops.const(1.0)}, out


MODEL = Model(
    name="tables-probe", c_prefix="tables_probe", doc="the scenario lookups of the DVRRT model",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: tables.signals(),
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(tables, sys.modules[__name__]), precisions=("f64",))
