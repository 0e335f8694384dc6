"""Helpers of the plant and elementary tests: a model's generated C built, gated and run.

- `generate_c`: the model's C files (codegen's Python API) into a folder;
- `gate_objects`: the strict compiler gate (-Werror, full warning set) and the symbol
  gate (no heap, stdio or libm symbol) of `codegen.compilers` on one target;
- `load`, `run_c`: a host shared library of one precision through cffi, stepped over
  input rows; `run_python`: the float reference over the same rows; both give every
  real output and state element after every step, in the generated flat-view order;
- `same_bits`: the two runs equal bit for bit (NaN and +-0 included).

-fno-math-errno, with which gcc and clang emit sqrt (`ops.sqrt`, correctly rounded by
IEEE 754) as the instruction at every optimisation level, so no libm symbol is
referenced (see c_src/dynogen_math.h), is in codegen.compilers.BASE_FLAGS; EXTRA_FLAGS
adds it only where those flags lack it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dynogen.codegen import compilers as C
from dynogen.codegen import generate
from dynogen.model import params_in
from dynogen.ops import float_ops
from dynogen.signals import element_names, flatten

EXTRA_FLAGS = () if "-fno-math-errno" in C.BASE_FLAGS else ("-fno-math-errno",)
DTYPE = {"f64": np.float64, "f32": np.float32}
UINT = {"f64": np.uint64, "f32": np.uint32}


def generate_c(model, cfg, out: Path, precisions=("f64", "f32")) -> Path:
    result = generate.generate(cfg, [model], precisions)
    generate.write_files(result.files, out)
    return out


def sources(model, c_dir: Path, precisions) -> list[Path]:
    return [C.C_SRC / name for name in C.HAND_WRITTEN_SOURCES] + \
        C.model_sources(model, precisions, c_dir)


def gate_objects(model, c_dir: Path, target: str, work: Path, extra=EXTRA_FLAGS) -> list[str]:
    """Compile the model's C for a target with the strict flags; return the symbol
    problems (the compile itself raises on any warning). Headers are checked too."""
    t = C.TARGETS[target]
    objects = C.compile_objects(t, sources(model, c_dir, t.precisions), work,
                                C.include_flags(c_dir), extra=extra)
    for header in C.model_headers(model, t.precisions, c_dir):
        C.check_header(t, header, work, C.include_flags(c_dir))
    return C.check_symbols(t, objects)


def load(model, cfg, c_dir: Path, precision: str, work: Path, opt: str = "-O2", cc: str = "gcc"):
    """(ffi, lib, iface) of a host shared library of the model's C in one precision."""
    iface = model.interface(model.params_from_config(cfg))
    lib_path = C.build_shared(sources(model, c_dir, (precision,)),
                              work / f"lib{model.c_prefix}_{precision}{opt}{cc}.so",
                              C.include_flags(c_dir), cc=cc, extra=(opt, *EXTRA_FLAGS))
    ffi, lib = C.load_model(model, iface, precision, lib_path)
    return ffi, lib, iface


def _real_names(signals):
    return list(element_names([s for s in signals if s.ctype != "uint32"]))


def run_c(ffi, lib, model, iface, precision: str, params: dict, rows) -> np.ndarray:
    """Every real output then every state element after each step, one row per step."""
    sfx = "_" + precision
    pre = model.c_prefix
    inst = ffi.new(f"{pre}{sfx}_t *")
    par = ffi.new(f"{pre}_params{sfx}_t *")
    for sig in iface.params:
        value = params[sig.name]
        if not sig.shape:
            setattr(par, sig.name, value)
        else:
            field = getattr(par, sig.name)
            for i, v in enumerate(np.ravel(np.asarray(value, dtype=float))):
                _set_flat(field, sig.shape, i, float(v))
    getattr(lib, f"{pre}_init{sfx}")(inst, par)
    n_out = len(_real_names(iface.outputs))
    n_state = len(_real_names(iface.state))
    real = "double" if precision == "f64" else "float"
    outs = ffi.new(f"{real}[]", max(1, n_out))
    st = ffi.new(f"{real}[]", max(1, n_state))
    vin = ffi.new(f"{real}[]", len(iface.inputs))
    cin = ffi.new(f"{pre}_in{sfx}_t *")
    cout = ffi.new(f"{pre}_out{sfx}_t *")
    step = getattr(lib, f"{pre}_step{sfx}")
    out_values = getattr(lib, f"{pre}_out_values{sfx}")
    state_values = getattr(lib, f"{pre}_state_values{sfx}")
    from_values = getattr(lib, f"{pre}_in_from_values{sfx}")
    result = np.empty((len(rows), n_out + n_state), dtype=DTYPE[precision])
    for k, row in enumerate(rows):
        for i, v in enumerate(row):
            vin[i] = float(v)
        from_values(vin, cin)
        step(inst, cin, cout)
        out_values(cout, outs)
        state_values(ffi.addressof(inst, "state"), st)
        result[k, :n_out] = [outs[i] for i in range(n_out)]
        result[k, n_out:] = [st[i] for i in range(n_state)]
    return result


def _set_flat(field, shape, i, v):
    if len(shape) == 1:
        field[i] = v
        return
    inner = int(np.prod(shape[1:]))
    _set_flat(field[i // inner], shape[1:], i % inner, v)


def run_python(model, iface, precision: str, params: dict, rows) -> np.ndarray:
    """The float reference over the same rows (see `run_c`)."""
    ops = float_ops(precision)
    p = params_in(params, ops)
    state = model.initial_state(p, ops)
    reals_out = [s for s in iface.outputs if s.ctype != "uint32"]
    result = np.empty((len(rows), len(_real_names(iface.outputs)) + len(_real_names(iface.state))),
                      dtype=DTYPE[precision])
    for k, row in enumerate(rows):
        inputs = {s.name: ops.const(v) for s, v in zip(iface.inputs, row)}
        state, out = model.step(state, inputs, p, ops)
        result[k] = [float(v) for v in flatten(reals_out, out) + flatten(iface.state, state)]
    return result


def column_names(iface) -> list[str]:
    return _real_names(iface.outputs) + ["state." + n for n in _real_names(iface.state)]


def same_bits(a: np.ndarray, b: np.ndarray, precision: str, names=None) -> list[str]:
    """Where a and b differ in any bit: 'step k, column' strings (empty: identical)."""
    ua = np.ascontiguousarray(a).view(UINT[precision])
    ub = np.ascontiguousarray(b).view(UINT[precision])
    bad = np.argwhere(ua != ub)
    out = []
    for k, j in bad[:20]:
        name = names[j] if names else str(j)
        out.append(f"step {k}, {name}: {a[k, j]!r} != {b[k, j]!r}")
    return out


class CRunner:
    """A model's generated C (one precision, through cffi) with the interface of
    `scenarios.simulate.ModelRunner`: `state` (a dict) and `step(**signals) -> outputs`."""

    def __init__(self, ffi, lib, model, iface, precision: str, params: dict):
        from dynogen.signals import unflatten
        self._unflatten = unflatten
        self.ffi, self.lib, self.model, self.iface = ffi, lib, model, iface
        sfx, pre = "_" + precision, model.c_prefix
        self.inst = ffi.new(f"{pre}{sfx}_t *")
        par = ffi.new(f"{pre}_params{sfx}_t *")
        for sig in iface.params:
            value = params[sig.name]
            if not sig.shape:
                setattr(par, sig.name, value)
            else:
                for i, v in enumerate(np.ravel(np.asarray(value, dtype=float))):
                    _set_flat(getattr(par, sig.name), sig.shape, i, float(v))
        getattr(lib, f"{pre}_init{sfx}")(self.inst, par)
        self._step = getattr(lib, f"{pre}_step{sfx}")
        self._state_values = getattr(lib, f"{pre}_state_values{sfx}")
        real = "double" if precision == "f64" else "float"
        self._n_state = len(_real_names(iface.state))
        self._st = ffi.new(f"{real}[]", max(1, self._n_state))
        self._in = ffi.new(f"{pre}_in{sfx}_t *")
        self._out = ffi.new(f"{pre}_out{sfx}_t *")
        self._names = [s.name for s in iface.inputs]
        self._outs = [s.name for s in iface.outputs]

    @property
    def state(self) -> dict:
        self._state_values(self.ffi.addressof(self.inst, "state"), self._st)
        return self._unflatten(self.iface.state, [self._st[i] for i in range(self._n_state)])

    def step(self, **signals) -> dict:
        for name in self._names:
            setattr(self._in, name, float(signals[name]))
        self._step(self.inst, self._in, self._out)
        return {name: getattr(self._out, name) for name in self._outs}
