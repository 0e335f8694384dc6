"""Reference evaluations and bit comparisons for checking generated code.

- `reference_step(...)`: the controller step on the float reference (`dynogen.ops`),
  flattened in the signal order of the generated C (next state, then outputs);
- `BlendOps` / `Blend32Ops`: the same floats, but `where(c, a, b)` computed the way
  CasADi's if_else is, IF_ELSE_ZERO(c, a) + IF_ELSE_ZERO(!c, b) (which turns a selected
  -0.0 into +0.0). CasADi's numeric evaluation and CasADi's own C equal this reference
  bit for bit; the emitted C (a real select) equals the plain reference bit for bit.
  Where the two references differ (always a signed zero), CasADi and our C may differ;
  nowhere else;
- `bits`, `compare`: bit patterns and element-wise comparison with that exception;
- `test_vectors`: random and edge-case states and inputs for the shipped parameters.
"""
from __future__ import annotations

import math
import random
import struct
from dataclasses import dataclass

import numpy as np

from dynogen.controller import snpi_rbf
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


def signals(m: int, n: int):
    return (snpi_rbf.state_signals(m, n), snpi_rbf.INPUTS, snpi_rbf.OUTPUTS,
            snpi_rbf.param_signals(m, n))


def reference_step(state_flat, inputs_flat, params: dict, m: int, n: int, ops) -> list:
    """(next state + outputs) flattened, from flat state and inputs; params as a dict."""
    st_sig, in_sig, out_sig, _ = signals(m, n)
    c = ops.const
    state = unflatten(st_sig, [c(v) for v in state_flat])
    inputs = unflatten(in_sig, [c(v) for v in inputs_flat])
    p = snpi_rbf.params_in(params, ops)
    new_state, outputs = snpi_rbf.step(state, inputs, p, ops)
    return flatten(st_sig, new_state) + flatten(out_sig, outputs)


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
def test_vectors(params: dict, m: int, n: int, count: int, seed: int = 1,
                 precision: str = "f64") -> list[tuple[list, list]]:
    """(state, inputs) flat lists: edge cases first, then random ones."""
    rng = random.Random(seed)
    st_sig, in_sig, _, _ = signals(m, n)
    init = flatten(st_sig, snpi_rbf.initial_state(params, float_ops("f64")))
    names = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable")
    wl, dl, fl = params["omega_limit"], params["domega_limit"], params["fx_max_limit"]
    lock = params["lock_error"]
    lever, jem = params["adhesion_lever"], params["j_emulated"]
    nan, inf = math.nan, math.inf

    def state_random(scale: float = 0.3) -> list:
        return [v + rng.gauss(0.0, 1.0) * (abs(v) * scale + 0.5) for v in init]

    def inputs_random() -> dict:
        w = rng.uniform(-300.0, 300.0)
        return {"omega_ref": w, "domega_ref": rng.uniform(-2000.0, 2000.0),
                "omega_meas": w + rng.gauss(0.0, 2.0), "fx_max": rng.uniform(0.0, 6000.0),
                "enable": 1.0}

    cases: list[tuple[list, dict]] = []
    base = inputs_random()
    # invalid and boundary inputs, one at a time
    for name in names:
        for v in (nan, inf, -inf, -0.0, 0.0):
            cases.append((list(init), dict(base, **{name: v})))
    for name, lim in (("omega_ref", wl), ("omega_meas", wl), ("domega_ref", dl)):
        for v in (lim, -lim, math.nextafter(lim, inf), -math.nextafter(lim, inf)):
            cases.append((state_random(), dict(base, **{name: v})))
    for v in (fl, math.nextafter(fl, inf), 5e-324, -5e-324):
        cases.append((state_random(), dict(base, fx_max=v)))
    for v in (0.5, math.nextafter(0.5, 1.0), math.nextafter(0.5, 0.0), 1.0,
              math.nextafter(1.0, 2.0), 0.25):
        cases.append((state_random(), dict(base, enable=v)))
    # signed zeros reaching the arithmetic
    cases.append((list(init), dict(base, omega_ref=-0.0, omega_meas=0.0)))
    cases.append((list(init), dict(base, omega_ref=0.0, omega_meas=-0.0, domega_ref=-0.0,
                                   fx_max=-0.0)))
    # error exactly at the tuning lock threshold, and just beyond
    for e in (lock, -lock, math.nextafter(lock, inf), -math.nextafter(lock, inf)):
        cases.append((state_random(), dict(base, omega_ref=e, omega_meas=0.0)))
    # adhesion band of zero width (inertia part == adhesion part) and saturation
    for f in (1000.0, 2500.0):
        a = f * lever
        cases.append((state_random(), dict(base, fx_max=f, domega_ref=a / jem if jem else 0.0)))
        cases.append((state_random(), dict(base, fx_max=f, domega_ref=-a / jem if jem else 0.0)))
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
            cases.append((list(init), dict(base, fx_max=f, domega_ref=d, omega_ref=0.0,
                                           omega_meas=5.0 * found)))
    cases.append((state_random(), dict(base, omega_ref=wl, omega_meas=-wl)))
    cases.append((state_random(), dict(base, omega_ref=-wl, omega_meas=wl)))
    # RBF input exactly on a centre (distance 0: exp(-0.0)) and far away (exp underflow)
    for j in (0, m - 1):
        st = state_random(0.05)
        c0 = snpi_rbf.initial_state(params, float_ops("f64"))["c"][j]
        s = unflatten(st_sig, st)
        s["rbf_x"] = tuple(c0)
        s["c"] = tuple(tuple(c0) if k == j else s["c"][k] for k in range(m))
        cases.append((flatten(st_sig, s), inputs_random()))
    for big in (1e4, 1e6):
        s = unflatten(st_sig, state_random())
        s["rbf_x"] = (big, -big, big)
        cases.append((flatten(st_sig, s), inputs_random()))
    # base widths at their minimum, weights and gains large
    s = unflatten(st_sig, state_random())
    s["b"] = tuple(params["rbf_base_width_min"] for _ in range(m))
    s["w"] = tuple(1e3 for _ in range(m))
    cases.append((flatten(st_sig, s), inputs_random()))
    s = unflatten(st_sig, state_random())
    s["kp"], s["ki"], s["xi"] = params["kp_max"], 1e6, 1e3
    cases.append((flatten(st_sig, s), inputs_random()))
    # random cases
    while len(cases) < count:
        inp = inputs_random()
        if rng.random() < 0.1:
            inp["enable"] = rng.choice([0.0, 0.3, 0.7])
        cases.append((state_random(rng.choice([0.05, 0.3, 1.0])), inp))

    out = []
    for state, inp in cases[:count]:
        flat_in = [inp[k] for k in names]
        if precision == "f32":
            state = [float(np.float32(v)) for v in state]
            flat_in = [float(np.float32(v)) for v in flat_in]
        out.append((state, flat_in))
    return out
