"""Trace a model's step with casadi.SX: one CasADi Function per model and precision.

`SXOps` is the symbolic twin of `dynogen.ops.FloatOps`: a model's `step` runs
unchanged on casadi.SX scalars and records the graph the C is generated from.

CasADi simplifies expressions while it builds them. Some of these rewrites are exact
(x*x -> sq(x)), others are not in IEEE arithmetic: (-a) - b -> -(a + b) changes the sign
of a zero result when a = -b (the controller computes exactly that, `lo_adh` in
`adhesion_limit.torque_band`), a*(1/b) -> a/b, (a+b)-b -> a, x-x -> 0, 0*x -> 0. The
tracer therefore switches CasADi's on-the-fly simplification off while the controller
runs, so the graph holds exactly the Python operation sequence; only constant folding
of two constants remains (exact in double; the emitter checks every constant of the
f32 graph is a float32 value).

While tracing, a line tracer records for every graph node the Python source line (and
the chain of calls above it inside the model modules) that created it, so the emitted C
can say which line of the reference model, and which of the paper's equations, each
block comes from.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi
import numpy as np

from dynogen import elementary
from dynogen.model import Model
from dynogen.signals import Signal, flatten, unflatten
from dynogen.ops import FloatOps

PRECISIONS = ("f64", "f32")

#: model source files whose lines are quoted in the generated comments: the short module
#: name of the origin stacks (e.g. "snpi_rbf") -> file path; filled as models are traced
SOURCE_FILES: dict[str, str] = {}


def _short_name(module) -> str:
    return module.__name__.rsplit(".", 1)[-1]


def traced_files(model: Model) -> dict[str, str]:
    """file path -> short module name of the model's traced modules (also recorded in
    SOURCE_FILES, where two different files may not share a short name)."""
    out = {}
    for mod in model.traced_modules:
        path, short = str(Path(mod.__file__).resolve()), _short_name(mod)
        known = SOURCE_FILES.setdefault(short, path)
        if known != path:
            raise ValueError(f"two traced modules named {short!r}: {known} and {path}")
        out[path] = short
    return out


class SXOps(FloatOps):
    """casadi.SX namespace with the methods of `dynogen.ops.FloatOps`."""

    def __init__(self, precision: str = "f64") -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"unknown precision {precision!r}: expected 'f64' or 'f32'")
        self.precision = precision

    def const(self, x: float) -> casadi.SX:          # type: ignore[override]
        value = float(x)
        if self.precision == "f32":
            value = float(np.float32(value))
        return casadi.SX(value)

    @staticmethod
    def where(cond, a, b):
        return casadi.if_else(cond, a, b)

    def where_tree(self, cond, a, b):
        """`where` element by element over matching nested dicts/tuples."""
        if isinstance(a, dict):
            return {key: self.where_tree(cond, a[key], b[key]) for key in a}
        if isinstance(a, (tuple, list)):
            return tuple(self.where_tree(cond, x, y) for x, y in zip(a, b, strict=True))
        return self.where(cond, a, b)

    @staticmethod
    def logic_and(a, b):
        return casadi.logic_and(a, b)

    @staticmethod
    def logic_or(a, b):
        return casadi.logic_or(a, b)

    @staticmethod
    def logic_not(a):
        return casadi.logic_not(a)

    def pow2i(self, k):
        return 2.0 ** k

    def exp(self, x):
        return elementary.exp(x, self)

    @staticmethod
    def sqrt(x):
        """casadi.sqrt: OP_SQRT, emitted as the C99 sqrt of dynogen_math.h's helper."""
        return casadi.sqrt(x)

    def to_float(self, x) -> float:
        raise TypeError("a traced (symbolic) value has no float value")


@dataclass(frozen=True)
class Origin:
    """Where a graph node was created: the chain of model-source lines, outermost first."""
    stack: tuple[tuple[str, str, int], ...]    # (module, function, line)
    seq: int                                   # order of discovery while tracing


@dataclass
class TracedFunction:
    """One traced casadi.Function with the signal layout of its inputs and outputs."""
    name: str
    function: casadi.Function
    in_signals: tuple[tuple[str, tuple[Signal, ...]], ...]    # (C struct role, signals)
    out_signals: tuple[tuple[str, tuple[Signal, ...]], ...]
    origins: dict[int, Origin] = field(default_factory=dict, repr=False)  # instruction -> origin


@dataclass
class TracedModel:
    model: Model
    precision: str
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    state: tuple[Signal, ...]
    params: tuple[Signal, ...]
    step: TracedFunction       # [state, inputs, params] -> [next state, outputs]
    reset: TracedFunction      # [params] -> [state]


class _OriginRecorder:
    """sys.settrace hook attributing newly reachable SX nodes to model source lines."""

    def __init__(self, files: dict[str, str]) -> None:
        self.files = files                 # file path -> short module name
        self.origins: dict[int, Origin] = {}
        self._keep: list[Any] = []         # keeps attributed nodes alive: hashes stay unique
        self._last_line: dict[int, int] = {}
        self._seq = 0

    # -- the trace hooks -------------------------------------------------------------
    def global_trace(self, frame, event, arg):
        if event != "call":
            return None
        module = self.files.get(frame.f_code.co_filename)
        if module is None:
            return None
        # the arguments were computed on the caller's current line
        caller = self._stack(frame.f_back, None)
        if caller:
            self._attribute(frame.f_locals, caller)
        self._last_line[id(frame)] = frame.f_lineno
        return self.local_trace

    def local_trace(self, frame, event, arg):
        if event == "line":
            done = self._last_line.get(id(frame), frame.f_lineno)
            self._attribute(frame.f_locals, self._stack(frame, done))
            self._last_line[id(frame)] = frame.f_lineno
        elif event == "return":
            done = self._last_line.pop(id(frame), frame.f_lineno)
            stack = self._stack(frame, done)
            self._attribute(frame.f_locals, stack)
            self._attribute(arg, stack)
        return self.local_trace

    # -- helpers -----------------------------------------------------------------------
    def _stack(self, frame, innermost_line: int | None) -> tuple[tuple[str, str, int], ...]:
        chain = []
        first = True
        while frame is not None:
            module = self.files.get(frame.f_code.co_filename)
            if module is not None:
                line = innermost_line if (first and innermost_line is not None) else frame.f_lineno
                chain.append((module, frame.f_code.co_name, line))
            first = False
            frame = frame.f_back
        return tuple(reversed(chain))

    def _attribute(self, value: Any, stack) -> None:
        if not stack:
            return
        todo: list[Any] = []
        self._collect(value, todo, 0)
        origin = None
        while todo:
            node = todo.pop()
            key = node.element_hash()
            if key in self.origins or node.is_symbolic() or node.is_constant():
                continue
            if origin is None:
                self._seq += 1
                origin = Origin(stack, self._seq)
            self.origins[key] = origin
            self._keep.append(node)
            for i in range(node.n_dep()):
                todo.append(node.dep(i))

    def _collect(self, value: Any, out: list, depth: int) -> None:
        if depth > 6:
            return
        if isinstance(value, casadi.SX):
            if value.is_scalar():
                out.append(value)
            else:
                out.extend(value[i] for i in range(value.numel()))
        elif isinstance(value, dict):
            for item in value.values():
                self._collect(item, out, depth + 1)
        elif isinstance(value, (list, tuple)):
            for item in value:
                self._collect(item, out, depth + 1)


def _symbols(name: str, signals: tuple[Signal, ...]) -> tuple[casadi.SX, dict]:
    size = sum(s.size for s in signals)
    vec = casadi.SX.sym(name, size)
    return vec, unflatten(signals, [vec[i] for i in range(size)])


def _flat_sx(signals: tuple[Signal, ...], values: dict) -> casadi.SX:
    return casadi.vertcat(*flatten(signals, values))


def _instruction_origins(fn: casadi.Function, recorder: _OriginRecorder) -> dict[int, Origin]:
    nodes = fn.instructions_sx()
    out = {}
    for k in range(fn.n_instructions()):
        if fn.instruction_id(k) in (casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST):
            continue
        origin = recorder.origins.get(nodes[k].element_hash())
        if origin is not None:
            out[k] = origin
    return out


def trace_model(model: Model, cfg, precision: str) -> TracedModel:
    """Trace `model.step` and `model.initial_state` for the configuration's shapes.

    The parameters are symbolic (inputs of the Function), so the graph depends on the
    configuration only through the shapes of the signals (the SNPI-RBF's m nodes and n
    inputs).
    """
    ops = SXOps(precision)
    iface = model.interface(model.params_from_config(cfg))
    st_sig, par_sig, in_sig, out_sig = iface.state, iface.params, iface.inputs, iface.outputs

    recorder = _OriginRecorder(traced_files(model))
    previous = casadi.GlobalOptions.getSimplificationOnTheFly()
    old_trace = sys.gettrace()
    casadi.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        x_vec, x = _symbols("state", st_sig)
        u_vec, u = _symbols("inputs", in_sig)
        p_vec, p = _symbols("params", par_sig)
        sys.settrace(recorder.global_trace)
        try:
            new_state, outputs = model.step(x, u, p, ops)
            reset_state = model.initial_state(p, ops)
        finally:
            sys.settrace(old_trace)
        step_fn = casadi.Function(
            f"{model.c_prefix}_step_{precision}", [x_vec, u_vec, p_vec],
            [_flat_sx(st_sig, new_state), _flat_sx(out_sig, outputs)],
            ["state", "inputs", "params"], ["next_state", "outputs"])
        reset_fn = casadi.Function(
            f"{model.c_prefix}_reset_{precision}", [p_vec], [_flat_sx(st_sig, reset_state)],
            ["params"], ["state"])
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly(previous)

    step = TracedFunction("step", step_fn, (("state", st_sig), ("in", in_sig), ("params", par_sig)),
                          (("state", st_sig), ("out", out_sig)),
                          _instruction_origins(step_fn, recorder))
    reset = TracedFunction("reset", reset_fn, (("params", par_sig),), (("state", st_sig),),
                           _instruction_origins(reset_fn, recorder))
    return TracedModel(model, precision, in_sig, out_sig, st_sig, par_sig, step, reset)
