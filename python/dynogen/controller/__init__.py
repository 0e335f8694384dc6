"""Dynamometer speed controllers, each `step(state, inputs, params, ops) -> (state, outputs)`.

Each controller module defines its `dynogen.model.Model`; `dynogen.registry` lists them.
`ControllerRunner` runs any model of the speed-controller role against any plant,
sample by sample.
"""
from __future__ import annotations


class ControllerRunner:
    """Runs a speed-controller model against any plant, one sample per `step` call.

    The plant offers every signal it has (`step(**signals)`); the runner passes the
    model the ones it declares as inputs.

    >>> from dynogen.config import load_config
    >>> run = ControllerRunner("snpi-rbf", load_config())
    >>> out = run.step(omega_ref=50.0, domega_ref=0.0, omega_meas=49.5, fx_max=2000.0)
    >>> round(out["torque_cmd"], 3) > 0.0
    True
    """

    def __init__(self, model, cfg, ops=None):
        from .. import registry
        from ..model import params_in
        from ..ops import FLOAT64
        self.model = registry.get(model) if isinstance(model, str) else model
        self.ops = ops or FLOAT64
        self.params = params_in(self.model.params_from_config(cfg), self.ops)
        self.state = self.model.initial_state(self.params, self.ops)
        self._names = tuple(s.name for s in self.model.inputs)

    def reset(self) -> None:
        self.state = self.model.initial_state(self.params, self.ops)

    def step(self, *values, enable=1.0, **signals) -> dict:
        """One sample. The inputs by name (`enable` defaults to 1), or the first ones
        positionally in the model's declaration order (e.g. omega_ref, domega_ref,
        omega_meas, fx_max, enable)."""
        c = self.ops.const
        if len(values) > len(self._names):
            raise TypeError(f"model {self.model.name} has {len(self._names)} inputs, "
                            f"{len(values)} values given")
        signals.setdefault("enable", enable)
        signals.update(zip(self._names, values))
        missing = [n for n in self._names if n not in signals]
        if missing:
            raise KeyError(f"model {self.model.name} needs the inputs {', '.join(missing)}")
        inputs = {name: c(signals[name]) for name in self._names}
        self.state, outputs = self.model.step(self.state, inputs, self.params, self.ops)
        return outputs
