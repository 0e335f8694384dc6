"""The `ops` namespaces: one set of equations, several number systems.

Every equation of the controller is a Python function of an `ops` namespace. The
same function runs
- with `FLOAT64` on plain Python floats (the reference, IEEE double),
- with `FLOAT32` on numpy.float32 scalars, op by op (the single-precision reference),
- with `dynogen.codegen.trace.SXOps` on casadi.SX symbols (traced into C).

Arithmetic (+ - * /) and comparisons use Python's operators directly. What differs
between number systems goes through the namespace:
- `where(c, a, b)`: a real select `c ? a : b` (never a blend that turns -0.0 into +0.0);
  `where_tree(c, a, b)` the same over a whole state (element by element when traced);
- `fmin`/`fmax`: explicit selects with a fixed operand order (the second operand on a
  tie or NaN, as glibc's fmin does on a +-0 tie), never the library functions;
- `pow2i` (2**k for an integer-valued k): an exact function, backed in C by the
  portable helpers of `c_src/dynogen_math.h`;
- `exp`, `exp_neg` (exp(-q) of a q >= 0): the portable exponential of
  `dynogen.elementary`, built on the above;
- `sin`, `cos`, `sincos`, `atan`, `floor`: the portable functions of
  `dynogen.elementary`, from + - * / and selects;
- `sqrt`: IEEE 754's correctly rounded square root, the same in every library (Python's
  math.sqrt, numpy's float32 sqrt, C99 sqrt/sqrtf; NaN below zero, where Python raises);
- `fabs`: |x| by a select, +0.0 for both zeros (as C's fabs).
Divisions in the models are by quantities kept away from zero (in every branch, since a
select evaluates both), so Python's ZeroDivisionError can never differ from C's inf/NaN.
"""
from __future__ import annotations

import math

import numpy as np

from . import elementary


class FloatOps:
    """IEEE double precision on Python floats (the reference of the f64 C)."""

    precision = "f64"

    #: a number of this system: float(x) (the builtin itself, called millions of times)
    const = staticmethod(float)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def where_tree(cond, a, b):
        """`where` over matching nested tuples/dicts; a float cond selects the whole tree."""
        return a if cond else b

    @staticmethod
    def logic_and(a, b):
        return bool(a) and bool(b)

    @staticmethod
    def logic_or(a, b):
        return bool(a) or bool(b)

    @staticmethod
    def logic_not(a):
        return not a

    def fmin(self, a, b):
        return self.where(a < b, a, b)

    def fmax(self, a, b):
        return self.where(a > b, a, b)

    def pow2i(self, k):
        return self.const(math.ldexp(1.0, int(k)))

    def exp(self, x):
        return elementary.exp(x, self)

    def exp_neg(self, q):
        return elementary.exp_neg(q, self)

    def sin(self, x):
        return elementary.sin(x, self)

    def cos(self, x):
        return elementary.cos(x, self)

    def sincos(self, x):
        """(sin x, cos x) from one argument reduction."""
        return elementary.sincos(x, self)

    def atan(self, x):
        return elementary.atan(x, self)

    def floor(self, x):
        """floor(x) as a real, for |x| <= 2^51 (binary32: 2^22)."""
        return elementary.floor(x, self)

    def fabs(self, x):
        """|x|: 0 - x for x <= 0 (so -0.0 gives +0.0), else x (NaN kept as it is)."""
        zero = self.const(0.0)
        return self.where(x <= zero, zero - x, x)

    @staticmethod
    def sqrt(x):
        """Correctly rounded square root; NaN for x < 0 (a NaN argument returned)."""
        if x >= 0.0:
            return math.sqrt(x)
        return x if x != x else math.nan

    def to_float(self, x) -> float:
        return float(x)


class Float32Ops(FloatOps):
    """IEEE single precision, op by op, on numpy.float32 scalars (reference of the f32 C)."""

    precision = "f32"

    #: a number of this system: numpy.float32(x)
    const = staticmethod(np.float32)

    def pow2i(self, k):
        return np.float32(math.ldexp(1.0, int(k)))

    @staticmethod
    def sqrt(x):
        """Correctly rounded binary32 square root; NaN for x < 0 (a NaN argument returned)."""
        if x >= 0.0:
            return np.sqrt(x)
        return x if x != x else np.float32(math.nan)


FLOAT64 = FloatOps()
FLOAT32 = Float32Ops()


def float_ops(precision: str) -> FloatOps:
    """The float reference namespace for 'f64' or 'f32'."""
    if precision == "f64":
        return FLOAT64
    if precision == "f32":
        return FLOAT32
    raise ValueError(f"unknown precision {precision!r}: expected 'f64' or 'f32'")
