"""Portable elementary functions written once against an `ops` namespace.

The controller needs exp() for the Gaussian hidden layer of the RBF network (25).
C libraries disagree on exp() in the last bit (newlib on Cortex-M links fdlibm, glibc
its own), so the generated C never calls libm: exp is expanded from + - * / and two
exact helpers, `floor` and `pow2i` (2**k for an integer k), which are the same
everywhere. The float reference, CasADi's evaluation and the C therefore compute the
same bits.

Method (the classic Cody-Waite reduction with a rational approximation on the
reduced interval, as in Sun's fdlibm; the constants are fdlibm's published ones):
    k  = floor(x / ln2 + 1/2)
    hi = x - k * ln2_hi            exact: ln2_hi has trailing zero bits
    lo = k * ln2_lo
    r  = hi - lo                   |r| <= ln2 / 2
    c  = r - r^2 (P1 + r^2 (P2 + ... ))
    exp(x) = 2^k (1 - ((lo - r c / (2 - c)) - hi))
The argument is clamped to the range where 2^k is a normal number; below it the
result is 0, above it the value at the upper clamp. Measured accuracy against a
correctly rounded exp is in tests/test_elementary.py and README.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ExpConstants:
    x_min: float       # below: result 0
    x_max: float       # above: clamped
    inv_ln2: float
    ln2_hi: float
    ln2_lo: float
    poly: tuple[float, ...]


EXP_F64 = ExpConstants(
    x_min=-708.0,
    x_max=709.0,
    inv_ln2=1.44269504088896338700e+00,
    ln2_hi=6.93147180369123816490e-01,
    ln2_lo=1.90821492927058770002e-10,
    poly=(1.66666666666666019037e-01, -2.77777777770155933842e-03,
          6.61375632143793436117e-05, -1.65339022054652515390e-06,
          4.13813679705723846039e-08),
)

EXP_F32 = ExpConstants(
    x_min=-87.0,
    x_max=88.0,
    inv_ln2=1.4426950216e+00,
    ln2_hi=6.9314575195e-01,
    ln2_lo=1.4286067653e-06,
    poly=(1.6666667163e-01, -2.7777778450e-03, 6.6137559770e-05,
          -1.6533901999e-06, 4.1381369442e-08),
)


def exp_constants(precision: str) -> ExpConstants:
    return EXP_F32 if precision == "f32" else EXP_F64


def exp(x, ops):
    """exp(x) from + - * /, floor and pow2i; same bits in every `ops` namespace."""
    k_ = exp_constants(ops.precision)
    xc = ops.fmin(ops.fmax(x, ops.const(k_.x_min)), ops.const(k_.x_max))
    return _reduced_exp(x, xc, k_, ops)


def exp_nonpositive(x, ops):
    """exp(x) for x <= 0 (the Gaussians of (25)): `exp` without its upper clamp, which
    such an argument never reaches; the same bits as `exp` wherever x <= 0."""
    k_ = exp_constants(ops.precision)
    return _reduced_exp(x, ops.fmax(x, ops.const(k_.x_min)), k_, ops)


def _reduced_exp(x, xc, k_: ExpConstants, ops):
    """The reduction and approximation of the module docstring on the clamped xc."""
    c = ops.const
    k = ops.floor(xc * c(k_.inv_ln2) + c(0.5))
    hi = xc - k * c(k_.ln2_hi)
    lo = k * c(k_.ln2_lo)
    r = hi - lo
    t = r * r
    p1, p2, p3, p4, p5 = (c(v) for v in k_.poly)
    cr = r - t * (p1 + t * (p2 + t * (p3 + t * (p4 + t * p5))))
    y = c(1.0) - ((lo - (r * cr) / (c(2.0) - cr)) - hi)
    return ops.where(x < c(k_.x_min), c(0.0), y * ops.pow2i(k))
