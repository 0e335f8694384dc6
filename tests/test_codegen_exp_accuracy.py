"""Accuracy of the portable exp (dynogen.elementary.exp, the one expanded into the C)
against a correctly rounded exp (mpmath at 200 bits, rounded to nearest even).

Range: the controller's use, exp(-||X-C||^2 / 2b^2) <= 1, i.e. [-700, 0] in f64 and
[-87, 0] in f32, plus [-1, 1] and some positive arguments. Target <= 1 ULP; the maximum
and the fraction of inputs off by one ULP are printed (run with -s).
"""
from __future__ import annotations

import random
import struct

import mpmath
import numpy as np
import pytest

from dynogen import elementary
from dynogen.ops import float_ops


def _correct(x: float, bits: int) -> float:
    with mpmath.workprec(200):
        y = mpmath.exp(mpmath.mpf(x))
    with mpmath.workprec(bits):
        return float(+y)


def _ulps(a: float, b: float, precision: str) -> int:
    if precision == "f32":
        fa, fb = (struct.unpack("<i", struct.pack("<f", v))[0] for v in (a, b))
    else:
        fa, fb = (struct.unpack("<q", struct.pack("<d", v))[0] for v in (a, b))
    return abs(fa - fb)


INPUTS = {
    "f64": [(-700.0, 0.0, 12000), (-1.0, 1.0, 3000), (0.0, 700.0, 2000), (-708.0, -700.0, 500)],
    "f32": [(-87.0, 0.0, 8000), (-1.0, 1.0, 2000), (0.0, 88.0, 1500)],
}


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_exp_within_one_ulp(precision):
    ops = float_ops(precision)
    rng = random.Random(2024)
    bits = 24 if precision == "f32" else 53
    xs = [0.0, -0.0, 1.0, -1.0]
    for lo, hi, count in INPUTS[precision]:
        xs += [rng.uniform(lo, hi) for _ in range(count)]
    if precision == "f32":
        xs = [float(np.float32(x)) for x in xs]
    errors = []
    for x in xs:
        got = float(elementary.exp(ops.const(x), ops))
        errors.append(_ulps(got, _correct(x, bits), precision))
    worst = max(errors)
    off = sum(1 for e in errors if e == 1) / len(errors)
    print(f"\nexp {precision}: {len(xs)} inputs, max {worst} ULP, {off:.2%} off by 1 ULP, "
          f"{sum(1 for e in errors if e == 0) / len(errors):.2%} correctly rounded")
    assert worst <= 1


def test_exp_clamps_and_underflows_as_documented():
    f64 = float_ops("f64")
    assert elementary.exp(-709.0, f64) == 0.0
    assert elementary.exp(1e6, f64) == elementary.exp(709.0, f64)
    f32 = float_ops("f32")
    assert float(elementary.exp(f32.const(-88.0), f32)) == 0.0
