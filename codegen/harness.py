"""Host harnesses: a model's generated C and CasADi's own C, built as shared libraries and
called through cffi with flat lists in the signal order of the traced Function.

    ctl = GeneratedController.build(model, "f64", generated_dir, build_dir, iface)
    next_state_and_outputs = ctl.step(state_flat, inputs_flat, params_flat)

    cas = CasadiC.build(traced.step.function, "f64", build_dir)
    next_state, outputs = cas.eval([state_flat, inputs_flat, params_flat])

`iface` is the model's `Interface` for the configuration (`Model.interface(params)`);
the cffi declarations are `compilers.cffi_cdef`'s, the same as the verification's.
"""
from __future__ import annotations

from itertools import product
from pathlib import Path

from . import compilers

REAL = {"f64": "double", "f32": "float"}


def _set(struct, signals, flat) -> None:
    it = iter(flat)
    for sig in signals:
        if not sig.shape:
            setattr(struct, sig.name, next(it))
            continue
        arr = getattr(struct, sig.name)
        for idx in product(*(range(k) for k in sig.shape)):
            target = arr
            for i in idx[:-1]:
                target = target[i]
            target[idx[-1]] = next(it)


def _get(struct, signals) -> list:
    out = []
    for sig in signals:
        if not sig.shape:
            out.append(getattr(struct, sig.name))
            continue
        arr = getattr(struct, sig.name)
        for idx in product(*(range(k) for k in sig.shape)):
            v = arr
            for i in idx:
                v = v[i]
            out.append(v)
    return [float(v) for v in out]


class GeneratedController:
    """A model's emitted C of one precision, loaded with cffi (ABI mode)."""

    def __init__(self, model, precision: str, ffi, lib, iface):
        self.model, self.precision, self.ffi, self.lib = model, precision, ffi, lib
        self.iface = iface
        self.state_sig, self.param_sig = iface.state, iface.params
        self.in_sig, self.out_sig = iface.inputs, iface.outputs
        sfx, prefix = "_" + precision, model.c_prefix
        self._inst = ffi.new(f"{prefix}{sfx}_t *")
        self._in = ffi.new(f"{prefix}_in{sfx}_t *")
        self._out = ffi.new(f"{prefix}_out{sfx}_t *")
        self._step = getattr(lib, f"{prefix}_step{sfx}")
        self._init = getattr(lib, f"{prefix}_init{sfx}")
        self._reset = getattr(lib, f"{prefix}_reset{sfx}")
        self.default_params = getattr(lib, f"{prefix}_default_params{sfx}")
        self.init()

    def fn(self, name: str):
        """The generated function `<prefix>_<name>_<precision>`."""
        return getattr(self.lib, f"{self.model.c_prefix}_{name}_{self.precision}")

    @classmethod
    def build(cls, model, precision: str, generated_dir: Path, build_dir: Path, iface,
              cc: str = "gcc") -> "GeneratedController":
        sources = [compilers.C_SRC / n for n in compilers.HAND_WRITTEN_SOURCES] + \
            compilers.model_sources(model, (precision,), generated_dir)
        lib_path = compilers.build_shared(
            sources, build_dir / f"lib{model.c_prefix}_{precision}.so",
            compilers.include_flags(generated_dir), cc=cc)
        ffi, lib = compilers.load_model(model, iface, precision, lib_path)
        return cls(model, precision, ffi, lib, iface)

    def params_flat(self) -> list:
        return _get(self.default_params, self.param_sig)

    def init(self, params_flat=None) -> list:
        """init with the given (or the default) parameters; returns the state."""
        if params_flat is None:
            self._init(self._inst, self.ffi.addressof(self.default_params))
        else:
            p = self.ffi.new(f"{self.model.c_prefix}_params_{self.precision}_t *")
            _set(p, self.param_sig, params_flat)
            self._init(self._inst, p)
        return _get(self._inst.state, self.state_sig)

    def reset(self) -> list:
        self._reset(self._inst)
        return _get(self._inst.state, self.state_sig)

    def set_state(self, state_flat) -> None:
        _set(self._inst.state, self.state_sig, state_flat)

    def step_in_place(self, inputs_flat) -> list:
        """One step on the instance's own state: next state + outputs, flattened."""
        _set(self._in, self.in_sig, inputs_flat)
        self._step(self._inst, self._in, self._out)
        return _get(self._inst.state, self.state_sig) + _get(self._out, self.out_sig)

    def step(self, state_flat, inputs_flat, params_flat=None) -> list:
        """One step from the given state: next state + outputs, flattened."""
        if params_flat is not None:
            _set(self._inst.params, self.param_sig, params_flat)
        _set(self._inst.state, self.state_sig, state_flat)
        _set(self._in, self.in_sig, inputs_flat)
        self._step(self._inst, self._in, self._out)
        return _get(self._inst.state, self.state_sig) + _get(self._out, self.out_sig)


class CasadiC:
    """CasADi's own generated C for a Function, loaded with cffi (for cross-checks)."""

    def __init__(self, function, precision: str, ffi, lib):
        self.function, self.precision, self.ffi, self.lib = function, precision, ffi, lib
        self.real = REAL[precision]
        self._fn = getattr(lib, function.name())
        self._iw = ffi.new("long long[]", max(1, function.sz_iw()))
        self._w = ffi.new(f"{self.real}[]", max(1, function.sz_w()))
        self._args = [ffi.new(f"{self.real}[]", function.nnz_in(i)) for i in range(function.n_in())]
        self._res = [ffi.new(f"{self.real}[]", function.nnz_out(i)) for i in range(function.n_out())]
        self._argp = ffi.new(f"const {self.real}*[]", max(1, function.sz_arg()))
        self._resp = ffi.new(f"{self.real}*[]", max(1, function.sz_res()))
        for i, a in enumerate(self._args):
            self._argp[i] = a
        for i, r in enumerate(self._res):
            self._resp[i] = r

    @classmethod
    def build(cls, function, precision: str, build_dir: Path) -> "CasadiC":
        import cffi
        real = REAL[precision]
        src = compilers.casadi_codegen(function, build_dir, real)
        lib_path = compilers.build_shared(
            [src], build_dir / f"lib{function.name()}_casadi.so",
            flags=compilers.STD_FLAGS + compilers.FP_FLAGS, libs=("-lm",))
        ffi = cffi.FFI()
        ffi.cdef(compilers.casadi_cdef(function, real))
        return cls(function, precision, ffi, ffi.dlopen(str(lib_path)))

    def eval(self, args) -> list[list]:
        for buf, values in zip(self._args, args, strict=True):
            for k, v in enumerate(values):
                buf[k] = v
        status = self._fn(self._argp, self._resp, self._iw, self._w, 0)
        if status != 0:
            raise RuntimeError(f"{self.function.name()} returned {status}")
        return [[float(r[k]) for k in range(self.function.nnz_out(i))]
                for i, r in enumerate(self._res)]
