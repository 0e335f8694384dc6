"""Reference evaluations and bit comparisons for checking a model's generated code.

- `reference_step(model, ...)`: the model's step on the float reference (`dynogen.ops`),
  flattened in the signal order of the generated C (next state, then outputs);
- `BlendOps` / `Blend32Ops`: the same floats, but `where(c, a, b)` computed the way
  CasADi's if_else is, IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b) (which turns a selected
  -0.0 into +0.0). CasADi's numeric evaluation and CasADi's own C equal this reference
  bit for bit; the emitted C (a real select) equals the plain reference bit for bit.
  Where the two references differ (always a signed zero), CasADi and our C may differ;
  nowhere else;
- `bits`, `compare`: bit patterns and element-wise comparison with that exception;
- `test_vectors(model, ...)`: edge-case and random (state, inputs) pairs from the
  model's declarations (initial state, input ranges), plus cases a test adds.
"""
from __future__ import annotations

import math
import random
import struct
from dataclasses import dataclass
from typing import Callable

import numpy as np

from dynogen.model import Model, input_ranges, params_in
from dynogen.signals import flatten, unflatten
from dynogen.ops import FloatOps, Float32Ops, float_ops


def _where_tree(ops, cond, a, b):
    if isinstance(a, dict):
        return {k: _where_tree(ops, cond, a[k], b[k]) for k in a}
    if isinstance(a, (tuple, list)):
        return tuple(_where_tree(ops, cond, x, y) for x, y in zip(a, b, strict=True))
    return ops.where(cond, a, b)


class BlendOps(FloatOps):
    """Float64 reference with CasADi's if_else semantics (a zero-blend, not a select)."""

    def where(self, cond, a, b):                      # type: ignore[override]
        zero = self.const(0.0)
        return (a if cond else zero) + (zero if cond else b)

    def where_tree(self, cond, a, b):                 # type: ignore[override]
        return _where_tree(self, cond, a, b)


class Blend32Ops(Float32Ops):
    """Float32 reference with CasADi's if_else semantics."""

    def where(self, cond, a, b):                      # type: ignore[override]
        zero = self.const(0.0)
        return (a if cond else zero) + (zero if cond else b)

    def where_tree(self, cond, a, b):                 # type: ignore[override]
        return _where_tree(self, cond, a, b)


BLEND = {"f64": BlendOps(), "f32": Blend32Ops()}


def bits(x, precision: str) -> int:
    if precision == "f32":
        return struct.unpack("<I", struct.pack("<f", float(np.float32(x))))[0]
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def _default_model():
    from dynogen import registry
    return registry.get(registry.DEFAULT)


def signals(m: int | None = None, n: int | None = None):
    """Transitional: (state, inputs, outputs, params) signals of the registry's default
    model for the shipped configuration (whose shapes m, n are)."""
    from dynogen.config import load_config

    model = _default_model()
    iface = model.interface(model.params_from_config(load_config()))
    return iface.state, iface.inputs, iface.outputs, iface.params


def reference_step(model, state_flat, inputs_flat, params: dict, *rest) -> list:
    """(next state + outputs) flattened, from flat state and inputs; params as a dict:
    reference_step(model, state, inputs, params, ops). Transitional:
    reference_step(state, inputs, params, m, n, ops) steps the registry's default model."""
    if not isinstance(model, Model):
        model, state_flat, inputs_flat, params, ops = (_default_model(), model, state_flat,
                                                       inputs_flat, rest[-1])
    else:
        (ops,) = rest
    iface = model.interface(params)
    c = ops.const
    state = unflatten(iface.state, [c(v) for v in state_flat])
    inputs = unflatten(iface.inputs, [c(v) for v in inputs_flat])
    new_state, outputs = model.step(state, inputs, params_in(params, ops), ops)
    return flatten(iface.state, new_state) + flatten(iface.outputs, outputs)


@dataclass
class Comparison:
    exact: int = 0                 # elements with equal bits
    zero_sign_allowed: int = 0     # +0 vs -0 where the select and the blend differ
    mismatches: list = None        # (case, element, got, expected)

    def __post_init__(self):
        if self.mismatches is None:
            self.mismatches = []


def compare(got, expected, precision: str, case: int, names, allowed_zero_sign=None,
            result: Comparison | None = None) -> Comparison:
    """Element-wise bit comparison; `allowed_zero_sign[i]` permits +-0 at element i."""
    result = result or Comparison()
    for i, (g, e) in enumerate(zip(got, expected, strict=True)):
        if bits(g, precision) == bits(e, precision):
            result.exact += 1
        elif (allowed_zero_sign is not None and allowed_zero_sign[i]
              and float(g) == 0.0 and float(e) == 0.0):
            result.zero_sign_allowed += 1
        else:
            result.mismatches.append((case, names[i], float(g), float(e)))
    return result


def zero_sign_mask(plain, blend, precision: str) -> list[bool]:
    """Elements where the select reference and the blend reference differ (signed zeros)."""
    mask = []
    for a, b in zip(plain, blend, strict=True):
        differ = bits(a, precision) != bits(b, precision)
        if differ and not (float(a) == 0.0 and float(b) == 0.0):
            raise AssertionError(f"select and blend references differ beyond a signed zero: {a} {b}")
        mask.append(differ)
    return mask


# --------------------------------------------------------------------------------------
# test vectors
# --------------------------------------------------------------------------------------
#: extra cases: (params, rng, initial state dict, a random input dict, state_random(scale)
#: -> flat state, the model's Interface, count) -> list of (flat state, input dict)
Extra = Callable[..., list]


def _draw(lo: float, hi: float, rng: random.Random) -> float:
    if math.isfinite(lo) and math.isfinite(hi):
        return rng.uniform(lo, hi)
    a = lo if math.isfinite(lo) else (hi - 1e3 if math.isfinite(hi) else -1e3)
    b = hi if math.isfinite(hi) else a + 2e3
    return rng.uniform(a, b)


def test_vectors(*args, **kwargs) -> list[tuple[list, list]]:
    """test_vectors(model, params, count, seed=1, precision="f64", extra=None):
    (state, inputs) flat lists: edge cases first (every input NaN, +-Inf, +-0, at each
    end of its declared range and one ulp beyond, signed zeros together), then the
    test's own cases (`extra`; default for a speed controller: `speed_controller_cases`),
    then random ones (states scattered around the initial state, inputs drawn over their
    ranges).

    Transitional: test_vectors(params, m, n, count, seed=1, precision="f64") gives the
    cases of the registry's default model."""
    if args and isinstance(args[0], Model):
        return _test_vectors(*args, **kwargs)
    return _test_vectors_default(*args, **kwargs)


def _test_vectors_default(params: dict, m: int, n: int, count: int, seed: int = 1,
                          precision: str = "f64") -> list[tuple[list, list]]:
    return _test_vectors(_default_model(), params, count, seed, precision)


def _test_vectors(model, params: dict, count: int, seed: int = 1, precision: str = "f64",
                  extra: Extra | None = None) -> list[tuple[list, list]]:
    if extra is None and model.role == "speed-controller":
        extra = speed_controller_cases
    rng = random.Random(seed)
    iface = model.interface(params)
    names = [s.name for s in iface.inputs]
    ranges = input_ranges(model, params)
    ops = float_ops("f64")
    init_dict = model.initial_state(params_in(params, ops), ops)
    init = flatten(iface.state, init_dict)
    nan, inf = math.nan, math.inf

    def state_random(scale: float = 0.3) -> list:
        return [v + rng.gauss(0.0, 1.0) * (abs(v) * scale + 0.5) for v in init]

    def inputs_random() -> dict:
        return {n: _draw(*ranges[n], rng) for n in names}

    cases: list[tuple[list, dict]] = []
    base = inputs_random()
    for name in names:
        for v in (nan, inf, -inf, -0.0, 0.0):
            cases.append((list(init), dict(base, **{name: v})))
        lo, hi = ranges[name]
        for end, out in ((hi, inf), (lo, -inf)):
            if math.isfinite(end):
                for v in (end, math.nextafter(end, out)):
                    cases.append((state_random(), dict(base, **{name: v})))
    cases.append((list(init), {n: -0.0 for n in names}))
    if extra is not None:
        cases += extra(params, rng, init_dict, dict(base), state_random, iface, count)
    while len(cases) < count:
        cases.append((state_random(rng.choice([0.05, 0.3, 1.0])), inputs_random()))

    out = []
    for state, inp in cases[:count]:
        flat_in = [inp[k] for k in names]
        if precision == "f32":
            state = [float(np.float32(v)) for v in state]
            flat_in = [float(np.float32(v)) for v in flat_in]
        out.append((state, flat_in))
    return out


def speed_controller_cases(params, rng, init, base, state_random, iface, count):
    """Cases of the speed controllers' decisions (signals by name; the SNPI-RBF's network
    cases when the state has one): realistic operating points, the lock threshold, the
    adhesion band of zero width, the dyno limits, RBF inputs on a centre and far away."""
    wl, dl, fl = params["omega_limit"], params["domega_limit"], params["fx_max_limit"]
    lever, jem = params["adhesion_lever"], params["j_emulated"]
    inf = math.inf
    init_flat = flatten(iface.state, init)

    def scattered(scale=0.3, **fixed) -> list:
        s = unflatten(iface.state, state_random(scale))
        s.update(fixed)
        return flatten(iface.state, s)

    def operating() -> dict:
        w = rng.uniform(-300.0, 300.0)
        return dict(base, omega_ref=w, domega_ref=rng.uniform(-2000.0, 2000.0),
                    omega_meas=w + rng.gauss(0.0, 2.0), fx_max=rng.uniform(0.0, 6000.0),
                    enable=1.0)

    op = operating()
    cases = []
    for v in (0.5, math.nextafter(0.5, 1.0), math.nextafter(0.5, 0.0), 1.0, 0.25):
        cases.append((state_random(), dict(op, enable=v)))
    for v in (fl, math.nextafter(fl, inf), 5e-324, -5e-324):
        cases.append((state_random(), dict(op, fx_max=v)))
    # signed zeros reaching the arithmetic
    cases.append((list(init_flat), dict(op, omega_ref=-0.0, omega_meas=0.0)))
    cases.append((list(init_flat), dict(op, omega_ref=0.0, omega_meas=-0.0, domega_ref=-0.0,
                                        fx_max=-0.0)))
    if "lock_error" in params:
        lock = params["lock_error"]
        for e in (lock, -lock, math.nextafter(lock, inf), -math.nextafter(lock, inf)):
            cases.append((state_random(), dict(op, omega_ref=e, omega_meas=0.0)))
    # adhesion band of zero width (inertia part == adhesion part) and saturation
    for f in (1000.0, 2500.0):
        a = f * lever
        cases.append((state_random(), dict(op, fx_max=f, domega_ref=a / jem if jem else 0.0)))
        cases.append((state_random(), dict(op, fx_max=f, domega_ref=-a / jem if jem else 0.0)))
    # inertia part == -adhesion part exactly (lo_adh = -a - b is then an exact zero), with
    # u_pi < 0 so the clamp selects it: catches (-a) - b -> -(a + b), which flips its sign
    found = 0
    for _ in range(2000):
        if found >= 3:
            break
        d = rng.uniform(-2000.0, 0.0) if jem > 0 else rng.uniform(0.0, 2000.0)
        b_part = jem * d
        f = -b_part / lever
        if 0.0 < f <= fl and f * lever == -b_part:
            found += 1
            cases.append((list(init_flat), dict(op, fx_max=f, domega_ref=d, omega_ref=0.0,
                                                omega_meas=5.0 * found)))
    cases.append((state_random(), dict(op, omega_ref=wl, omega_meas=-wl)))
    cases.append((state_random(), dict(op, omega_ref=-wl, omega_meas=wl)))
    cases.append((state_random(), dict(op, domega_ref=dl)))
    if "c" in init and "rbf_x" in init:
        # RBF input exactly on a centre (distance 0: exp(-0.0)) and far away (underflow)
        m = len(init["w"])
        for j in (0, m - 1):
            c0 = tuple(init["c"][j])
            s = unflatten(iface.state, state_random(0.05))
            s["rbf_x"] = c0
            s["c"] = tuple(c0 if k == j else s["c"][k] for k in range(m))
            cases.append((flatten(iface.state, s), operating()))
        for big in (1e4, 1e6):
            cases.append((scattered(rbf_x=(big, -big, big)), operating()))
        # base widths at their minimum, weights and gains large
        cases.append((scattered(b=tuple(params["rbf_base_width_min"] for _ in range(m)),
                                w=tuple(1e3 for _ in range(m))), operating()))
        cases.append((scattered(kp=params["kp_max"], ki=1e6, xi=1e3), operating()))
    # random cases at operating points, as many as asked for (test_vectors keeps the
    # first `count` cases; its own random cases span the whole declared ranges)
    for _ in range(count):
        inp = operating()
        if rng.random() < 0.1:
            inp["enable"] = rng.choice([0.0, 0.3, 0.7])
        cases.append((state_random(rng.choice([0.05, 0.3, 1.0])), inp))
    return cases
