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

from dataclasses import dataclass, fields
from types import SimpleNamespace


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


# --------------------------------------------------------------------------------------
# The plant needs more, each written here once from + - * /, comparisons and selects:
#   round_int, floor   x to an integer by adding and subtracting 1.5 * 2^52 (1.5 * 2^23
#                      in binary32), then one select (the encoder count, table indices);
#   fmod_positive      x mod y of x >= 0, y > 0, exactly Python's x % y (the periodic
#                      drive cycle);
#   sin, cos, sincos   fdlibm's three-part Cody-Waite reduction by pi/2 (branch-free:
#                      both refinements always made, their rounding errors kept in the
#                      tail) and FreeBSD's kernels __kernel_sin and __kernel_cos on
#                      [-pi/4, pi/4] with the reduction's tail; in
#                      binary32 a two-part-plus-tail reduction and Cephes' single
#                      precision polynomials, cos with FreeBSD's 1 - z/2 compensation;
#                      the quadrant by selects;
#   atan               fdlibm's (FreeBSD's s_atanf.c in binary32) five argument ranges,
#                      chosen by selects before one division, and its odd polynomial;
# sqrt is not here: IEEE 754 rounds it correctly, so `ops.sqrt` is the math library's
# in Python and C99 sqrt (one instruction with -fno-math-errno) in the C. The measured
# accuracy of each function is in tests/test_elementary_accuracy.py and README.


# --------------------------------------------------------------------------------------
# constants in the number system of an `ops` namespace, converted once
# --------------------------------------------------------------------------------------
def _converted(ops, constants):
    """The fields of a constants dataclass (numbers or tuples of numbers) as `ops.const`
    values, converted once per `ops` instance and kept on it (the float reference
    calls these functions millions of times)."""
    cache = ops.__dict__.get("_dynogen_constants")
    if cache is None:
        cache = ops.__dict__["_dynogen_constants"] = {}
    got = cache.get(id(constants))
    if got is None or got[0] is not constants:
        values = {}
        for f in fields(constants):
            v = getattr(constants, f.name)
            values[f.name] = tuple(ops.const(x) for x in v) if isinstance(v, tuple) else ops.const(v)
        got = cache[id(constants)] = (constants, SimpleNamespace(**values))
    return got[1]


@dataclass(frozen=True)
class _Literals:
    round_shift: float               # see round_int
    zero: float = 0.0
    quarter: float = 0.25
    half: float = 0.5
    one: float = 1.0
    three_halves: float = 1.5
    two: float = 2.0
    three: float = 3.0
    four: float = 4.0
    minus_one: float = -1.0
    atan_r1: float = 0.4375          # 7/16
    atan_r2: float = 0.6875          # 11/16
    atan_r3: float = 1.1875          # 19/16
    atan_r4: float = 2.4375          # 39/16


_LITERALS = {"f64": _Literals(EXP_F64.round_shift), "f32": _Literals(EXP_F32.round_shift)}


def _literals(ops):
    return _converted(ops, _LITERALS[ops.precision])


# --------------------------------------------------------------------------------------
# integers
# --------------------------------------------------------------------------------------
def round_int(x, ops):
    """x rounded to the nearest integer (ties to even), for |x| <= 2^51 (binary64) or
    2^22 (binary32): (x + S) - S with S = 1.5 * 2^52 (1.5 * 2^23), whose sum has the unit
    as its last bit. NaN stays NaN."""
    shift = _literals(ops).round_shift
    return (x + shift) - shift


def floor(x, ops):
    """The largest integer <= x, for |x| <= 2^51 (binary64) or 2^22 (binary32), exact:
    the nearest integer, less one where it lies above x."""
    return _floor(x, _literals(ops), ops)


def _floor(x, lit, ops):
    r = (x + lit.round_shift) - lit.round_shift
    return ops.where(x < r, r - lit.one, r)


def fmod_positive(x, y, ops):
    """x mod y for x >= 0 and y > 0, with x / y <= 2^51 (2^22): the same bits as Python's
    x % y (an exact remainder). q = floor(x / y) is the true quotient or one off when
    x / y rounds across an integer; x - q y is then exact (q y is exact while q has at
    most 53 - (significant bits of y) bits, e.g. 45 for y = 195 s), and one select
    each way puts the remainder into [0, y), exactly again (the result is
    representable)."""
    lit = _literals(ops)
    q = _floor(x / y, lit, ops)
    r = x - q * y
    r = ops.where(r < lit.zero, r + y, r)
    return ops.where(r < y, r, r - y)


# --------------------------------------------------------------------------------------
# sin, cos
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrigConstants:
    x_max: float          # |x| up to this: the reduction's products by n are exact
    inv_pio2: float       # 2 / pi
    pio2: tuple[float, ...]        # pi/2 in parts: binary64 (p1, p1t, p2, p2t, p3, p3t)
    sin_poly: tuple[float, ...]
    cos_poly: tuple[float, ...]


#: fdlibm e_rem_pio2.c (pio2_1, pio2_1t, pio2_2, pio2_2t, pio2_3, pio2_3t: 33 + 33 + 33
#: bits of pi/2 and their tails) and FreeBSD k_sin.c (S1..S6), k_cos.c (C1..C6)
TRIG_F64 = TrigConstants(
    x_max=1647099.0,                 # 2^20 * pi/2: n < 2^20, n * p1 exact (33 + 20 bits)
    inv_pio2=6.36619772367581382433e-01,
    pio2=(1.57079632673412561417e+00, 6.07710050650619224932e-11,
          6.07710050630396597660e-11, 2.02226624879595063154e-21,
          2.02226624871116645580e-21, 8.47842766036889956997e-32),
    sin_poly=(-1.66666666666666324348e-01, 8.33333333332248946124e-03,
              -1.98412698298579493134e-04, 2.75573137070700676789e-06,
              -2.50507602534068634195e-08, 1.58969099521155010221e-10),
    cos_poly=(4.16666666666666019037e-02, -1.38888888888741095749e-03,
              2.48015872894767294178e-05, -2.75573143513906633035e-07,
              2.08757232129817482790e-09, -1.13596475577881948265e-11),
)

#: binary32: pi/2 = 1.5703125 (8 bits) + 4.837512969970703125e-4 (11 bits) + tail
#: (Cephes' DP1..DP3 doubled), exact products for |n| < 2^13; Cephes sinf.c / cosf.c
#: polynomials on [-pi/4, pi/4]
TRIG_F32 = TrigConstants(
    x_max=12867.0,                   # 2^13 * pi/2
    inv_pio2=6.366197466850281e-01,
    pio2=(1.5703125, 4.837512969970703125e-4, 7.549790126404332e-08),
    sin_poly=(-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4),
    cos_poly=(4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5),
)


def trig_constants(precision: str) -> TrigConstants:
    return TRIG_F32 if precision == "f32" else TRIG_F64


def _horner(t, coefficients):
    """c0 + t (c1 + t (c2 + ...)) of converted coefficients."""
    poly = coefficients[-1]
    for coefficient in reversed(coefficients[:-1]):
        poly = coefficient + t * poly
    return poly


def sincos(x, ops):
    """(sin x, cos x) from one reduction by pi/2; within 1 ULP for |x| <= x_max of
    `trig_constants` (about 1.6e6 in binary64, 12867 in binary32; beyond, the result
    is finite but loses accuracy). NaN and +-Inf give NaN.

    Reduction: x = n pi/2 + y0 + y1 with n = x 2/pi rounded (round_int), |y0 + y1| <=
    pi/4 and a little, y1 the tail; then the kernels on (y0, y1) and the quadrant
    n mod 4 by selects. (One function body: the float reference calls it millions of
    times.)"""
    k = _converted(ops, trig_constants(ops.precision))
    lit = _literals(ops)
    shift = lit.round_shift
    n = (x * k.inv_pio2 + shift) - shift      # round_int(x 2 / pi)
    if len(k.pio2) == 6:
        # fdlibm __ieee754_rem_pio2's medium case with its constants; both refinements
        # always made (p1t = p2 + p2t is then not needed), the rounding error of each
        # subtraction carried into the tail (Fast2Sum): good to about 150 bits
        p1, _p1t, p2, p2t, p3, p3t = k.pio2
        t = x - n * p1                        # exact: n p1 exact, x close to it
        w = n * p2                            # exact
        r = t - w
        e = (t - r) - w                       # t - w = r + e
        w = n * p3                            # exact
        r2 = r - w
        e = e + ((r - r2) - w)                # x - n (p1 + p2 + p3) = r2 + e
        tail = n * p3t - e
        y0 = r2 - tail
        y1 = (r2 - y0) - tail
        z = y0 * y0
        # FreeBSD __kernel_sin(y0, y1, iy = 1)
        s = k.sin_poly
        w = z * z
        r = s[1] + z * (s[2] + z * s[3]) + z * w * (s[4] + z * s[5])
        v = z * y0
        sin_r = y0 - ((z * (lit.half * y1 - v * r) - y1) - v * s[0])
        # FreeBSD __kernel_cos(y0, y1)
        q = k.cos_poly
        hz = lit.half * z
        zz = z * z
        r = z * (q[0] + z * (q[1] + z * q[2])) + zz * zz * (q[3] + z * (q[4] + z * q[5]))
        w = lit.one - hz
        cos_r = w + (((lit.one - w) - hz) + (z * r - y0 * y1))
    else:
        p1, p2, p3 = k.pio2
        y0 = ((x - n * p1) - n * p2) - n * p3
        z = y0 * y0
        s = k.sin_poly                        # Cephes sinf; sin(-0) = -0
        sin_r = ops.where(y0 == lit.zero, y0, y0 + (y0 * z) * (s[0] + z * (s[1] + z * s[2])))
        q = k.cos_poly                        # Cephes cosf's polynomial, 1 - z/2 compensated
        hz = lit.half * z
        w = lit.one - hz
        cos_r = w + (((lit.one - w) - hz) + (z * z) * (q[0] + z * (q[1] + z * q[2])))
    # quadrant m = n mod 4 in {0, 1, 2, 3}, exact: n - 4 floor(n / 4)
    quarter = n * lit.quarter
    fl = (quarter + shift) - shift
    m = n - lit.four * ops.where(quarter < fl, fl - lit.one, fl)
    odd = ops.logic_or(m == lit.one, m == lit.three)
    sin_x, cos_x = ops.where_tree(odd, (cos_r, sin_r), (sin_r, cos_r))
    sin_x = ops.where(m < lit.two, sin_x, -sin_x)            # quadrants 2, 3
    cos_x = ops.where(ops.logic_or(m == lit.one, m == lit.two), -cos_x, cos_x)
    return sin_x, cos_x


def sin(x, ops):
    """sin x (see `sincos`)."""
    return sincos(x, ops)[0]


def cos(x, ops):
    """cos x (see `sincos`)."""
    return sincos(x, ops)[1]


# --------------------------------------------------------------------------------------
# atan
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AtanConstants:
    atan_hi: tuple[float, ...]    # atan(0.5), atan(1), atan(1.5), atan(inf): high parts
    atan_lo: tuple[float, ...]    # and low parts
    odd: tuple[float, ...]        # aT[0], aT[2], ...: z (aT0 + w (aT2 + ...)), w = z^2
    even: tuple[float, ...]       # aT[1], aT[3], ...: w (aT1 + w (aT3 + ...))


#: fdlibm s_atan.c
ATAN_F64 = AtanConstants(
    atan_hi=(4.63647609000806093515e-01, 7.85398163397448278999e-01,
             9.82793723247329054082e-01, 1.57079632679489655800e+00),
    atan_lo=(2.26987774529616870924e-17, 3.06161699786838301793e-17,
             1.39033110312309984516e-17, 6.12323399573676603587e-17),
    odd=(3.33333333333329318027e-01, 1.42857142725034663711e-01,
         9.09088713343650656196e-02, 6.66107313738753120669e-02,
         4.97687799461593236017e-02, 1.62858201153657823623e-02),
    even=(-1.99999999998764832476e-01, -1.11111104054623557880e-01,
          -7.69187620504482999495e-02, -5.83357013379057348645e-02,
          -3.65315727442169155270e-02),
)

#: FreeBSD s_atanf.c
ATAN_F32 = AtanConstants(
    atan_hi=(4.6364760399e-01, 7.8539812565e-01, 9.8279368877e-01, 1.5707962513e+00),
    atan_lo=(5.0121582440e-09, 3.7748947079e-08, 3.4473217170e-08, 7.5497894159e-08),
    odd=(3.3333328366e-01, 1.4253635705e-01, 6.1687607318e-02),
    even=(-1.9999158382e-01, -1.0648017377e-01),
)


def atan_constants(precision: str) -> AtanConstants:
    return ATAN_F32 if precision == "f32" else ATAN_F64


def atan(x, ops):
    """atan x in (-pi/2, pi/2), within 1 ULP; +-0 and NaN returned as they are.

    On |x|, one of fdlibm's five reductions, chosen by selects of its numerator and
    denominator before a single division (so no branch divides by zero):
        |x| < 7/16: t = |x|;           < 11/16: (2|x| - 1) / (2 + |x|), atan(0.5) +
        < 19/16:    (|x| - 1) / (|x| + 1), atan(1) +;   < 39/16: (|x| - 1.5) / (1 + 1.5|x|),
        atan(1.5) +;   else -1 / |x|, atan(inf) +;
    then atan(t) = hi - ((t (s1 + s2) - lo) - t) with fdlibm's odd polynomial (hi = lo = 0
    in the first range, where this is t - t (s1 + s2)), and the sign of x."""
    k = _converted(ops, atan_constants(ops.precision))
    lit = _literals(ops)
    zero, one = lit.zero, lit.one
    ax = ops.where(x < zero, -x, x)
    # (numerator, denominator, hi, lo) of the range: the last range that |x| reaches
    red = (ax, one, zero, zero)
    red = ops.where_tree(lit.atan_r1 <= ax, (lit.two * ax - one, lit.two + ax,
                                             k.atan_hi[0], k.atan_lo[0]), red)
    red = ops.where_tree(lit.atan_r2 <= ax, (ax - one, ax + one, k.atan_hi[1], k.atan_lo[1]), red)
    red = ops.where_tree(lit.atan_r3 <= ax, (ax - lit.three_halves, one + lit.three_halves * ax,
                                             k.atan_hi[2], k.atan_lo[2]), red)
    red = ops.where_tree(lit.atan_r4 <= ax, (lit.minus_one, ax, k.atan_hi[3], k.atan_lo[3]), red)
    num, den, hi, lo = red
    t = num / den
    z = t * t
    w = z * z
    s1 = z * _horner(w, k.odd)
    s2 = w * _horner(w, k.even)
    a = hi - ((t * (s1 + s2) - lo) - t)
    signed = ops.where(x < zero, -a, a)
    return ops.where(x == zero, x, signed)
