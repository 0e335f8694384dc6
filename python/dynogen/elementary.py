"""Portable elementary functions written once against an `ops` namespace.

The controller needs exp() for the Gaussian hidden layer of the RBF network (25).
C libraries disagree on exp() in the last bit (newlib on Cortex-M links fdlibm, glibc
its own), so the generated C never calls libm: exp is expanded from + - * / and one
exact helper, `pow2i` (2**k for an integer k), which is the same everywhere. The float
reference, CasADi's evaluation and the C therefore compute the same bits.

Method (the classic Cody-Waite reduction with a rational approximation on the
reduced interval, as in Sun's fdlibm; the constants are fdlibm's published ones, and
for binary32 those of FreeBSD's e_expf.c, whose two-term polynomial suffices there):
    k  = (x / ln2 + S) - S         x / ln2 rounded to the nearest integer: S is three
                                   times 2^51 (binary64) or 2^22 (binary32), so the
                                   last bit of the sum is the unit
    hi = x - k * ln2_hi            exact: ln2_hi has trailing zero bits
    lo = k * ln2_lo
    r  = hi - lo                   |r| <= ln2 / 2
    c  = r - r^2 (P1 + r^2 (P2 + ... ))     5 terms in binary64, 2 in binary32
    exp(x) = 2^k (1 - ((lo - r c / (2 - c)) - hi))
The argument is clamped to the range where 2^k is a normal number; at or below its
lower end (and for NaN) the result is 0, above its upper end the value there.
Measured accuracy against a correctly rounded exp is in
tests/test_codegen_exp_accuracy.py and README.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ExpConstants:
    x_min: float       # at or below: result 0
    round_shift: float  # 1.5 * 2^(significand bits): (v + S) - S rounds v to an integer
    x_max: float       # above: clamped
    inv_ln2: float
    ln2_hi: float
    ln2_lo: float
    poly: tuple[float, ...]


EXP_F64 = ExpConstants(
    x_min=-708.0,
    x_max=709.0,
    round_shift=6755399441055744.0,        # 1.5 * 2^52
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
    round_shift=12582912.0,                # 1.5 * 2^23
    inv_ln2=1.4426950216e+00,
    ln2_hi=6.9314575195e-01,
    ln2_lo=1.4286067653e-06,
    # FreeBSD e_expf.c: on [-0.34568, 0.34568], |x (e^x + 1)/(e^x - 1) - p(x)| < 2^-27.74
    poly=(1.6666625440e-1, -2.7667332906e-3),
)


def exp_constants(precision: str) -> ExpConstants:
    return EXP_F32 if precision == "f32" else EXP_F64


def exp(x, ops):
    """exp(x) from + - * / and pow2i; same bits in every `ops` namespace."""
    k_ = exp_constants(ops.precision)
    above = ops.const(k_.x_min) < x                 # false at or below x_min, and for NaN
    xc = ops.fmin(ops.where(above, x, ops.const(k_.x_min)), ops.const(k_.x_max))
    return ops.where(above, _reduced_exp(xc, k_, ops), ops.const(0.0))


#: exp_neg clamps its argument q to at most this. exp(-50) = 1.9e-22 lies far below the
#: resolution of either precision next to the largest Gaussian of (25) (1), so a node
#: that far carries no information; and far enough above binary32's subnormal range
#: (below 1.2e-38) that the products of (26)-(29) with it stay normal numbers
#: (subnormal operands are slow on many FPUs: on x86 the f32 step took 650 ns with the
#: clamp at 87, exp(-87) = 1.6e-38, and 113 ns with it at 50). 2^k then needs only k in
#: [-72, 0], within one small table in either precision.
EXP_NEG_ARGUMENT_MAX = 50.0


def exp_neg(q, ops):
    """exp(-q) for q >= 0 (the Gaussians of (25)), q clamped to at most
    EXP_NEG_ARGUMENT_MAX (NaN too): never below exp(-50) = 1.9e-22, so no result select
    follows the clamp. The same bits as `exp(-q)` for 0 <= q <= EXP_NEG_ARGUMENT_MAX."""
    k_ = exp_constants(ops.precision)
    q_max = ops.const(EXP_NEG_ARGUMENT_MAX)
    qc = ops.where(q < q_max, q, q_max)
    return _reduced_exp(-qc, k_, ops)


def _reduced_exp(xc, k_: ExpConstants, ops):
    """The reduction and approximation of the module docstring on the clamped xc."""
    c = ops.const
    shift = c(k_.round_shift)
    k = (xc * c(k_.inv_ln2) + shift) - shift   # nearest integer: |xc / ln2| << 2^22
    hi = xc - k * c(k_.ln2_hi)
    lo = k * c(k_.ln2_lo)
    r = hi - lo
    t = r * r
    poly = c(k_.poly[-1])
    for coefficient in reversed(k_.poly[:-1]):
        poly = c(coefficient) + t * poly       # Horner: P1 + t (P2 + t (P3 + ...))
    cr = r - t * poly
    y = c(1.0) - ((lo - (r * cr) / (c(2.0) - cr)) - hi)
    return y * ops.pow2i(k)
