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

from dynogen.model import input_ranges, params_in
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


def reference_step(model, state_flat, inputs_flat, params: dict, ops) -> list:
    """(next state + outputs) flattened, from flat state and inputs; params as a dict."""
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
#: extra cases of a test: (params, rng, initial state dict, a random input dict,
#: state_random(scale) -> flat state, the model's Interface) -> list of (flat state, input dict)
Extra = Callable[..., list]


def _draw(lo: float, hi: float, rng: random.Random) -> float:
    if math.isfinite(lo) and math.isfinite(hi):
        return rng.uniform(lo, hi)
    a = lo if math.isfinite(lo) else (hi - 1e3 if math.isfinite(hi) else -1e3)
    b = hi if math.isfinite(hi) else a + 2e3
    return rng.uniform(a, b)


def test_vectors(model, params: dict, count: int, seed: int = 1, precision: str = "f64",
                 extra: Extra | None = None) -> list[tuple[list, list]]:
    """(state, inputs) flat lists: edge cases first (every input NaN, +-Inf, +-0, at each
    end of its declared range and one ulp beyond, signed zeros together), then the
    test's own cases (`extra`), then random ones (states scattered around the initial
    state, inputs drawn over their ranges)."""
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
        cases += extra(params, rng, init_dict, dict(base), state_random, iface)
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
