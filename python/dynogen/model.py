"""The description of a model: everything the pipeline needs to know of it, in one object.

A model is a fixed-step discrete system written once against the `ops` namespace,

    step(state, inputs, params, ops) -> (next state, outputs)
    initial_state(params, ops) -> state

with its interface declared as `Signal` tuples. Every stage of the pipeline (trace,
emit, templates, manifest, cffi harness, open- and closed-loop verification, coverage,
sanitizers, PIL, benchmarks) takes a `Model` and nothing else: no stage below the
registry (`dynogen.registry`) names a particular model.

Shapes may depend on the configuration (the SNPI-RBF's m nodes and n inputs), so the
state and parameter declarations are functions of the SI parameter dict that
`params_from_config` returns; `Model.interface(params)` resolves them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, NamedTuple, Sequence

from .signals import Signal

#: the roles a model can play in the bench loop
ROLES = ("speed-controller", "model")


class StatusBit(NamedTuple):
    """One flag of a model's uint32 status output."""
    name: str          # e.g. "SATURATED" -> macro <status_prefix>_SATURATED
    value: int
    doc: str


@dataclass(frozen=True)
class Interface:
    """A model's signals resolved for one parameter set."""
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    state: tuple[Signal, ...]
    params: tuple[Signal, ...]


@dataclass(frozen=True)
class Model:
    """One model of the pipeline (see the module docstring).

    name              CLI name, e.g. "snpi-rbf"
    c_prefix          prefix of every generated C identifier and file, e.g. "dynogen_ctrl"
    doc               one line: what the model is
    algorithm         the algorithm text written into the generated header
    inputs, outputs   signal declarations (fixed shapes)
    state_signals     params dict -> state declarations
    param_signals     params dict -> parameter declarations
    params_from_config  BenchConfig -> SI parameter dict (name -> float or nested tuples)
    initial_state     (params, ops) -> state dict (init/reset)
    step              (state, inputs, params, ops) -> (next state, outputs)
    traced_modules    the modules whose source defines the model: hashed into the
                      manifest and attributed line by line in the generated comments
    status_bits       flags of the uint32 output `status_output`, if any
    status_prefix     macro prefix of the flags (default: C prefix upper-cased + _STATUS)
    role              "speed-controller": has the dyno speed controller's interface and
                      runs in the scenarios in place of it; "model": open loop only
    vectors           optional (cfg, seed, scale) -> VectorSet: the model's own open-loop
                      vector set; without it a generic one is drawn from the input ranges
    drive_parts       optional (cfg, seed, scale) -> [(label, rows)]: long input
                      sequences added to the generic set (rows: inputs in declaration
                      order), for a model whose decisions only a long run reaches
    coverage_params   optional cfg -> [(name, description, params[, drives])]: parameter
                      sets the decision-coverage campaign adds to the configured one; with
                      drives ([(label, rows)]) a set runs those sequences from reset in
                      place of the vector set
    precisions        the precisions the model is generated in
    title             short title for the generated files' @brief (default: doc)
    """
    name: str
    c_prefix: str
    doc: str
    algorithm: str
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    state_signals: Callable[[dict], tuple[Signal, ...]]
    param_signals: Callable[[dict], tuple[Signal, ...]]
    params_from_config: Callable[[Any], dict]
    initial_state: Callable[[dict, Any], dict]
    step: Callable[[dict, dict, dict, Any], tuple[dict, dict]]
    traced_modules: tuple[ModuleType, ...]
    status_bits: tuple[StatusBit, ...] = ()
    status_output: str = "status"
    status_prefix: str = ""
    role: str = "model"
    vectors: Callable[..., Any] | None = None
    drive_parts: Callable[..., Any] | None = None
    coverage_params: Callable[[Any], list] | None = None
    precisions: tuple[str, ...] = ("f64", "f32")
    title: str = ""

    def __post_init__(self) -> None:
        if not self.name or not all(ch.isalnum() or ch == "-" for ch in self.name):
            raise ValueError(f"model name {self.name!r}: letters, digits and '-' only")
        if not self.c_prefix.isidentifier() or self.c_prefix.lower() != self.c_prefix:
            raise ValueError(f"model {self.name}: c_prefix {self.c_prefix!r} must be a "
                             "lower-case C identifier")
        if self.role not in ROLES:
            raise ValueError(f"model {self.name}: role {self.role!r} not in {ROLES}")
        if not set(self.precisions) <= {"f64", "f32"} or not self.precisions:
            raise ValueError(f"model {self.name}: precisions {self.precisions!r}")
        names = [s.name for s in self.inputs] + [s.name for s in self.outputs]
        if len(set(s.name for s in self.inputs)) != len(self.inputs) or \
                len(set(s.name for s in self.outputs)) != len(self.outputs):
            raise ValueError(f"model {self.name}: duplicate signal names in {names}")
        if any(s.shape for s in self.inputs):
            raise ValueError(f"model {self.name}: inputs must be scalars")
        if any(s.ctype != "real" for s in self.inputs):
            raise ValueError(f"model {self.name}: inputs must be real")
        if self.status_bits:
            outs = {s.name: s for s in self.outputs}
            if self.status_output not in outs or outs[self.status_output].ctype != "uint32":
                raise ValueError(f"model {self.name}: status bits need a uint32 output "
                                 f"{self.status_output!r}")

    # ------------------------------------------------------------------ derived names
    @property
    def macro_prefix(self) -> str:
        """Upper-case C prefix, for include guards and count macros."""
        return self.c_prefix.upper()

    @property
    def status_macro_prefix(self) -> str:
        return self.status_prefix or f"{self.macro_prefix}_STATUS"

    def status_macro(self, bit: StatusBit) -> str:
        return f"{self.status_macro_prefix}_{bit.name}"

    def interface(self, params: dict) -> Interface:
        return Interface(tuple(self.inputs), tuple(self.outputs),
                         tuple(self.state_signals(params)), tuple(self.param_signals(params)))

    def source_files(self) -> list[tuple[str, Path]]:
        """(package-relative name, path) of each traced module, e.g.
        ('dynogen/controller/snpi_rbf.py', ...)."""
        return [(module_relative_name(mod), Path(mod.__file__).resolve())
                for mod in self.traced_modules]


def module_relative_name(module: ModuleType) -> str:
    """'dynogen/controller/snpi_rbf.py' for dynogen.controller.snpi_rbf."""
    name = module.__name__.replace(".", "/")
    if Path(module.__file__).name == "__init__.py":
        name += "/__init__"
    return name + ".py"


def params_in(params: dict, ops) -> dict:
    """The parameter dict with every number converted by `ops.const` (e.g. to float32)."""
    def conv(v):
        return tuple(conv(x) for x in v) if isinstance(v, (tuple, list)) else ops.const(v)
    return {k: conv(v) for k, v in params.items()}


def input_ranges(model: Model, params: dict) -> dict[str, tuple[float, float]]:
    """The valid range of each input: from `Signal.range` (numbers, or names of
    parameters), else the whole real line."""
    out = {}
    for sig in model.inputs:
        lo, hi = sig.range if sig.range is not None else (-math.inf, math.inf)
        out[sig.name] = (_bound(lo, params), _bound(hi, params))
    return out


def _bound(value, params: dict) -> float:
    if isinstance(value, str):
        neg = value.startswith("-")
        v = float(params[value.lstrip("-")])
        return -v if neg else v
    return float(value)


def check_unique(models: Sequence[Model]) -> None:
    """Names and C prefixes must be unique over the models given."""
    for attr in ("name", "c_prefix"):
        seen: dict[str, str] = {}
        for m in models:
            key = getattr(m, attr)
            if key in seen:
                raise ValueError(f"two models with the {attr} {key!r}: {seen[key]}, {m.name}")
            seen[key] = m.name
