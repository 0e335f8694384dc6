"""The record layout of a model's runs: which reals and integers a step produces.

Takes a `Model` and its parameters (`Model.interface(params)`, shapes may depend on the
configuration); gives the names every harness, reference run and result file use:
input names, outputs split into reals and uint32 words, state and parameter element
names in `signals.flatten` order. The generated flat views (`<prefix>_state_values_*`,
`_params_values_*`, `_out_values_*`, `_in_from_values_*`) use the same order.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model import Interface, Model
from ..signals import element_names


@dataclass(frozen=True)
class Layout:
    model: Model
    iface: Interface

    @classmethod
    def of(cls, model: Model, params: dict | None = None, cfg=None) -> "Layout":
        """The layout for `params` (default: from cfg, default cfg: the shipped one)."""
        if params is None:
            from ..config import load_config
            params = model.params_from_config(cfg if cfg is not None else load_config())
        return cls(model, model.interface(params))

    @property
    def prefix(self) -> str:
        return self.model.c_prefix

    @property
    def inputs(self):
        return self.iface.inputs

    @property
    def outputs(self):
        return self.iface.outputs

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.iface.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.iface.outputs)

    @property
    def output_kinds(self) -> tuple[str, ...]:
        """'u' for a uint32 output, 'f' for a real one."""
        return tuple("u" if s.ctype == "uint32" else "f" for s in self.iface.outputs)

    @property
    def real_outputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.iface.outputs if s.ctype != "uint32")

    @property
    def u32_outputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.iface.outputs if s.ctype == "uint32")

    def elements(self, group: str) -> list[str]:
        """Element names of 'inputs', 'outputs', 'state' or 'params' ('w[2]', 'c[1][0]')."""
        return list(element_names(getattr(self.iface, group)))

    @property
    def state_elements(self) -> tuple[str, ...]:
        return tuple(self.elements("state"))

    @property
    def param_elements(self) -> tuple[str, ...]:
        return tuple(self.elements("params"))
