"""The variables of a model's FMU: one list that the modelDescription and the wrapper C share.

Takes a `Model`, its SI parameters, the precision and the FMI version; gives a `Layout`:
every FMU variable with its value reference, FMI type, causality, variability, start value,
unit, description and the C lvalue it reads or writes in the wrapper's instance.

Value references: 0 is the independent variable `time`, then the inputs, the outputs and
the parameter elements, each in declaration order (arrays row-major, named `c[1][2]`,
the names of `signals.element_names`). A model signal named `time` (the DVRRT's k ts)
would clash with the independent variable and is exposed as `model_time`.

Inputs and outputs are `discrete` (the model is a fixed-step discrete system: fmpy holds a
discrete input from its sample on and copies it exactly); outputs start at 0, the value the
FMU reports before its first step. Parameters are `fixed`: set before the end of the
initialisation, they are copied into the instance by `<prefix>_init` there. Inputs start at
0, or the nearer end of their valid range when 0 is outside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Model, input_ranges
from ..signals import Signal, element_names, flatten

FMI_VERSIONS = ("2", "3")
INDEPENDENT = "time"
RENAMED = {INDEPENDENT: "model_time"}


class LayoutError(ValueError):
    """The model cannot be laid out as an FMU (a name clash, an unknown precision)."""


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    kind: str            # "real", "uint32" or "time"
    causality: str       # independent, input, output, parameter
    variability: str     # continuous, discrete, fixed
    start: float | int | None
    unit: str | None
    description: str
    lvalue: str          # the instance member the wrapper reads/writes ("" for time)


@dataclass(frozen=True)
class Layout:
    model: Model
    precision: str
    fmi: str
    ts: float
    variables: tuple[Variable, ...]

    @property
    def inputs(self) -> tuple[Variable, ...]:
        return tuple(v for v in self.variables if v.causality == "input")

    @property
    def outputs(self) -> tuple[Variable, ...]:
        return tuple(v for v in self.variables if v.causality == "output")

    @property
    def params(self) -> tuple[Variable, ...]:
        return tuple(v for v in self.variables if v.causality == "parameter")

    @property
    def model_identifier(self) -> str:
        """The binary's name and C prefix of the FMU: `<prefix>_<precision>`."""
        return f"{self.model.c_prefix}_{self.precision}"

    def units(self) -> list[str]:
        return sorted({v.unit for v in self.variables if v.unit is not None})


def _round(value: float, precision: str) -> float:
    with np.errstate(over="ignore"):
        return float(np.float32(value)) if precision == "f32" else float(value)


def _description(sig: Signal) -> str:
    return sig.doc or sig.name


def _input_start(lo: float, hi: float) -> float:
    return min(max(0.0, lo), hi)


def layout(model: Model, params: dict, precision: str, fmi: str, ts: float) -> Layout:
    """The FMU's variables for the model with parameters `params` (SI, as from
    `params_from_config`), stepped every `ts` seconds (the control sample time: every
    model of the bench loop runs at it)."""
    if fmi not in FMI_VERSIONS:
        raise LayoutError(f"FMI version {fmi!r}: expected one of {', '.join(FMI_VERSIONS)}")
    if precision not in model.precisions:
        raise LayoutError(f"{model.name} is generated in {', '.join(model.precisions)} only, "
                          f"not {precision}")
    if fmi == "2" and precision != "f64":
        raise LayoutError("FMI 2.0 has no single-precision real type: --fmi 2 needs "
                          "--precision f64 (use --fmi 3 for f32)")
    iface = model.interface(params)
    ranges = input_ranges(model, params)
    out: list[Variable] = [Variable(INDEPENDENT, 0, "time", "independent", "continuous", None,
                                    "s", "simulation time", "")]

    def add(name, kind, causality, variability, start, unit, description, lvalue):
        out.append(Variable(RENAMED.get(name, name), len(out), kind, causality, variability,
                            start, unit, description, lvalue))

    for sig in iface.inputs:
        lo, hi = ranges[sig.name]
        add(sig.name, "real", "input", "discrete", _round(_input_start(lo, hi), precision),
            sig.unit, _description(sig), f"in.{sig.name}")
    for sig in iface.outputs:
        kind = "uint32" if sig.ctype == "uint32" else "real"
        if sig.shape:
            raise LayoutError(f"{model.name}: output {sig.name} is an array; FMU outputs "
                              "are scalars")
        add(sig.name, kind, "output", "discrete", 0 if kind == "uint32" else 0.0, sig.unit,
            _description(sig), f"out.{sig.name}")
    for sig in iface.params:
        values = flatten((sig,), params)
        for element, value in zip(element_names((sig,)), values):
            add(element, "real", "parameter", "fixed", _round(value, precision), sig.unit,
                _description(sig), f"params.{element}")
    names = [v.name for v in out]
    clashes = sorted({n for n in names if names.count(n) > 1})
    if clashes:
        raise LayoutError(f"{model.name}: the FMU variable names {', '.join(clashes)} are "
                          "used twice (inputs, outputs and parameters share one namespace)")
    if not (math.isfinite(ts) and ts > 0.0):
        raise LayoutError(f"{model.name}: the sample time {ts!r} must be positive")
    if "ts" in params and float(params["ts"]) != ts:
        raise LayoutError(f"{model.name}: its parameter ts = {params['ts']!r} is not the "
                          f"sample time {ts!r}")
    return Layout(model, precision, fmi, ts, tuple(out))
