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
  `dynogen.elementary`, built on the above.
Divisions in the controller are by quantities kept away from zero, so Python's
ZeroDivisionError can never differ from C's inf/NaN there.
"""
from __future__ import annotations

import math

import numpy as np

from . import elementary


class FloatOps:
    """IEEE double precision on Python floats (the reference of the f64 C)."""

    precision = "f64"

    @staticmethod
    def const(x: float) -> float:
        return float(x)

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

    def to_float(self, x) -> float:
        return float(x)


class Float32Ops(FloatOps):
    """IEEE single precision, op by op, on numpy.float32 scalars (reference of the f32 C)."""

    precision = "f32"

    @staticmethod
    def const(x: float):
        return np.float32(x)

    def pow2i(self, k):
        return np.float32(math.ldexp(1.0, int(k)))


FLOAT64 = FloatOps()
FLOAT32 = Float32Ops()


def float_ops(precision: str) -> FloatOps:
    """The float reference namespace for 'f64' or 'f32'."""
    if precision == "f64":
        return FLOAT64
    if precision == "f32":
        return FLOAT32
    raise ValueError(f"unknown precision {precision!r}: expected 'f64' or 'f32'")
