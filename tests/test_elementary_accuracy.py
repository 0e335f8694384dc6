"""Accuracy of the portable elementary functions of dynogen.elementary (the ones expanded
into the C) against correctly rounded results (mpmath at 300 bits, rounded to nearest
even), over the ranges the plant uses, in both precisions.

Target: <= 1 ULP. Each case prints its maximum and the share of inputs off by one ULP
(run with -s); README "Elementary functions" lists them. sqrt is IEEE 754's (correctly
rounded, 0 ULP); floor and the remainder are exact, checked against math.floor and %.

Ranges (where in the plant):
- sin, cos: the front wheel angle delta (|delta| <= 0.6 rad: (2), (12), (21)); headings
  psi and path angles (|x| <= pi, the wheel positions, the driver's preview, the
  cosine lane change pi (x - x0) / (x1 - x0) in [0, pi]); long runs turning the car
  (|psi| <= 100 rad);
- atan: the slip angle atan(-V_lat / max(V_w, floor)) (|x| <= 50) and the path heading
  atan(slope) (|slope| <= 0.5), and far beyond (|x| <= 1e6);
- sqrt: Dugoff's D = sqrt((Cx lambda)^2 + (Cy tan alpha)^2) in [0, 1e13].
"""
from __future__ import annotations

import math
import random
import struct

import mpmath
import numpy as np
import pytest

from dynogen import elementary
from dynogen.ops import float_ops

FUNCTIONS = {
    "sin": (lambda x, o: o.sin(x), mpmath.sin),
    "cos": (lambda x, o: o.cos(x), mpmath.cos),
    "atan": (lambda x, o: o.atan(x), mpmath.atan),
    "sqrt": (lambda x, o: o.sqrt(x), mpmath.sqrt),
}

#: (function, lo, hi, count): the model's ranges (module docstring)
CASES = [
    ("sin", -0.6, 0.6, 3000), ("sin", -math.pi, math.pi, 3000), ("sin", -100.0, 100.0, 2000),
    ("cos", -0.6, 0.6, 3000), ("cos", -math.pi, math.pi, 3000), ("cos", -100.0, 100.0, 2000),
    ("atan", -0.5, 0.5, 3000), ("atan", -50.0, 50.0, 3000), ("atan", -1e6, 1e6, 1000),
    ("sqrt", 0.0, 1e13, 2000),
]


def _correct(f, x: float, precision: str) -> float:
    with mpmath.workprec(300):
        y = f(mpmath.mpf(x))
    with mpmath.workprec(24 if precision == "f32" else 53):
        return float(+y)


def ulps(a: float, b: float, precision: str) -> int:
    """Distance in units in the last place (ordered integers of the bit patterns)."""
    def key(v):
        if precision == "f32":
            i = struct.unpack("<i", struct.pack("<f", v))[0]
            return i if i >= 0 else -(i & 0x7FFFFFFF)
        i = struct.unpack("<q", struct.pack("<d", v))[0]
        return i if i >= 0 else -(i & 0x7FFFFFFFFFFFFFFF)
    return abs(key(a) - key(b))


def measure(name: str, lo: float, hi: float, count: int, precision: str, seed: int = 2024):
    """(max ULP, share off by exactly 1 ULP, inputs) of one function over [lo, hi]."""
    fn, ref = FUNCTIONS[name]
    ops = float_ops(precision)
    rng = random.Random(seed)
    xs = [lo, hi, 0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(count)]
    if precision == "f32":
        xs = [float(np.float32(x)) for x in xs]
    errors = [ulps(float(fn(ops.const(x), ops)), _correct(ref, x, precision), precision)
              for x in xs]
    return max(errors), sum(1 for e in errors if e == 1) / len(errors), len(xs)


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("name,lo,hi,count", CASES)
def test_within_one_ulp(name, lo, hi, count, precision):
    worst, off, n = measure(name, lo, hi, count, precision)
    print(f"\n{name} {precision} [{lo:g}, {hi:g}]: {n} inputs, max {worst} ULP, "
          f"{off:.2%} off by 1 ULP")
    assert worst <= (0 if name == "sqrt" else 1)


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.filterwarnings("ignore:invalid value encountered")
def test_special_values(precision):
    o = float_ops(precision)
    c = o.const
    for x in (0.0, -0.0):
        for f in (o.sin, o.atan):
            y = float(f(c(x)))
            assert y == 0.0 and math.copysign(1.0, y) == math.copysign(1.0, x)
        assert float(o.cos(c(x))) == 1.0
    half_pi = float(c(math.pi / 2))
    assert float(o.atan(c(math.inf))) == half_pi and float(o.atan(c(-math.inf))) == -half_pi
    for f in (o.sin, o.cos, o.atan, o.sqrt):
        assert math.isnan(float(f(c(math.nan))))
    assert math.isnan(float(o.sin(c(math.inf)))) and math.isnan(float(o.cos(c(-math.inf))))
    assert math.isnan(float(o.sqrt(c(-1.0)))) and float(o.sqrt(c(-0.0))) == 0.0
    assert float(o.fabs(c(-0.0))) == 0.0 and math.copysign(1.0, float(o.fabs(c(-0.0)))) == 1.0
    assert float(o.fabs(c(-2.5))) == 2.5 and float(o.fabs(c(2.5))) == 2.5


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_sincos_is_sin_and_cos(precision):
    o = float_ops(precision)
    rng = random.Random(7)
    for _ in range(500):
        x = o.const(rng.uniform(-20.0, 20.0))
        s, co = o.sincos(x)
        assert float(s) == float(o.sin(x)) and float(co) == float(o.cos(x))


def test_floor_is_exact():
    o = float_ops("f64")
    rng = random.Random(11)
    xs = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.5, -2.5, 3.5, 1e15 + 0.5, -1e15 - 0.5,
          2.0 ** 51, -(2.0 ** 51), 2.0 ** 51 - 0.5]
    xs += [rng.uniform(-1e9, 1e9) for _ in range(3000)]
    xs += [math.nextafter(k, math.inf) for k in range(-50, 50)]
    xs += [math.nextafter(k, -math.inf) for k in range(-50, 50)]
    for x in xs:
        assert elementary.floor(x, o) == math.floor(x), x
    f32 = float_ops("f32")
    for x in [rng.uniform(-4e6, 4e6) for _ in range(2000)] + [0.5, -0.5, 2.0 ** 22, -(2.0 ** 22)]:
        x32 = f32.const(x)
        assert float(elementary.floor(x32, f32)) == math.floor(float(x32)), x


def test_fmod_positive_is_python_remainder():
    o = float_ops("f64")
    rng = random.Random(13)
    period = 195.0
    xs = [0.0, period, 2 * period, math.nextafter(period, 0.0), math.nextafter(period, 1e9),
          math.nextafter(2 * period, 0.0), 33.0, 228.0]
    xs += [rng.uniform(0.0, 1e6) for _ in range(3000)]
    xs += [k * 0.0005 + 33.0 for k in range(0, 1_000_000, 997)]       # the drive cycle's times
    xs += [math.nextafter(k * period, 0.0) for k in range(1, 200)]
    for x in xs:
        got = elementary.fmod_positive(x, period, o)
        assert got == x % period and 0.0 <= got < period, x
    for y in (0.5, 1.0, 3.0, 7.25, 1000.0):      # divisors of a few bits (see fmod_positive)
        for x in [rng.uniform(0.0, 1e4) for _ in range(500)]:
            assert elementary.fmod_positive(x, y, o) == x % y, (x, y)
