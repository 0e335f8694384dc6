"""Dynamometer speed controllers, each `step(state, inputs, params, ops) -> (state, outputs)`.

`CONTROLLERS` maps the CLI names to the controller's parameter builder, initial state
and step; `ControllerRunner` runs one against any plant, sample by sample.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import baselines, snpi_rbf


@dataclass(frozen=True)
class ControllerDef:
    name: str
    params_from_config: Callable
    initial_state: Callable
    step: Callable


CONTROLLERS = {
    "snpi-rbf": ControllerDef("snpi-rbf", snpi_rbf.params_from_config, snpi_rbf.initial_state,
                              snpi_rbf.step),
    "pi": ControllerDef("pi", baselines.params_from_config, baselines.initial_state,
                        baselines.pi_step),
    "smc": ControllerDef("smc", baselines.params_from_config, baselines.initial_state,
                         baselines.smc_step),
}


class ControllerRunner:
    """Runs a controller against any plant, one sample per `step` call.

    >>> from dynogen.config import load_config
    >>> run = ControllerRunner("snpi-rbf", load_config())
    >>> out = run.step(omega_ref=50.0, domega_ref=0.0, omega_meas=49.5, fx_max=2000.0)
    >>> round(out["torque_cmd"], 3) > 0.0
    True
    """

    def __init__(self, name: str, cfg, ops=None):
        from ..ops import FLOAT64
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}: expected one of {', '.join(CONTROLLERS)}")
        self.definition = CONTROLLERS[name]
        self.ops = ops or FLOAT64
        self.params = snpi_rbf.params_in(self.definition.params_from_config(cfg), self.ops)
        self.state = self.definition.initial_state(self.params, self.ops)

    def reset(self) -> None:
        self.state = self.definition.initial_state(self.params, self.ops)

    def step(self, omega_ref, domega_ref, omega_meas, fx_max, enable=1.0) -> dict:
        c = self.ops.const
        inputs = {"omega_ref": c(omega_ref), "domega_ref": c(domega_ref),
                  "omega_meas": c(omega_meas), "fx_max": c(fx_max), "enable": c(enable)}
        self.state, outputs = self.definition.step(self.state, inputs, self.params, self.ops)
        return outputs
