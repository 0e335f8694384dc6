"""IEEE-754 helpers of the vector generators: rounding to a precision, neighbours, the
bad values every input is tried with, and exact differences.

Takes nothing from the rest of `dynogen.verify`; the vector generators
(`speed_vectors`, `generic_vectors`) and the tests use it.
"""
from __future__ import annotations

import math

import numpy as np

PRECISIONS = ("f64", "f32")

#: bit patterns of the NaNs used as bad inputs (IEEE binary64)
NAN_PATTERNS = (
    0x7FF8000000000000,   # default quiet NaN
    0xFFF8000000000000,   # negative quiet NaN
    0x7FF8000000000123,   # quiet NaN with payload
    0x7FF4000000000000,   # signalling NaN (top payload bit survives the f32 conversion)
    0x7FF0000000000001,   # signalling NaN, lowest payload
)

F32_TINY = float(np.float32(1.0e-45))          # smallest binary32 subnormal
F32_MAX = float(np.finfo(np.float32).max)


def f64_from_bits(bits: int) -> float:
    return float(np.array([bits], dtype="<u8").view("<f8")[0])


def round_to(x: float, precision: str) -> float:
    """x rounded to the precision, returned as a Python float."""
    if precision == "f32":
        with np.errstate(over="ignore"):
            return float(np.float32(x))
    return float(x)


def next_after(x: float, toward: float, precision: str) -> float:
    """The neighbour of x (a value of the precision) toward `toward`."""
    if precision == "f32":
        return float(np.nextafter(np.float32(x), np.float32(toward)))
    return math.nextafter(x, toward)


def subtract(a: float, b: float, precision: str) -> float:
    if precision == "f32":
        return float(np.float32(a) - np.float32(b))
    return a - b


def beyond(x: float, precision: str, direction: float) -> float | None:
    """The first value of the precision strictly beyond x in `direction` (+-inf), read
    back as a binary64 value, or None when x is infinite or has no finite neighbour."""
    if not math.isfinite(x):
        return None
    r = round_to(x, precision)
    if not math.isfinite(r):
        return None
    while (r - x) * direction <= 0.0:
        r = next_after(r, direction * math.inf, precision)
        if not math.isfinite(r):
            return None
    return r


def bad_values() -> list[float]:
    """NaNs (quiet, signalling, negative), infinities, signed zeros, subnormals of both
    precisions and huge magnitudes: tried in every input."""
    vals = [f64_from_bits(b) for b in NAN_PATTERNS]
    vals += [math.inf, -math.inf, 0.0, -0.0,
             5e-324, -5e-324, 2.2250738585072009e-308, -1.0e-310,   # f64 subnormals
             F32_TINY, -F32_TINY, 1.0e-40, 1.1754942e-38,            # f32 subnormals
             1.0e300, -1.0e300, 1.7976931348623157e308, 3.4028235e38,
             3.5e38, -3.5e38, 1.0e38, 1.0e20, -1.0e20]
    return vals


def exact_difference_pair(y: float, e: float, precision: str, search: int = 64) -> float | None:
    """A reference r (representable in the precision) with fl(r - y) == e exactly,
    or None. y and e must be representable in the precision."""
    r = round_to(y + e, precision)
    candidates = [r]
    lo = hi = r
    for _ in range(search):
        lo = next_after(lo, -math.inf, precision)
        hi = next_after(hi, math.inf, precision)
        candidates += [lo, hi]
    for c in candidates:
        if subtract(c, y, precision) == e:
            return c
    return None


def bracket(y: float, e: float, precision: str) -> tuple[float, float]:
    """References r_lo, r_hi next to each other with fl(r_lo - y) < e < fl(r_hi - y)
    (or equal): the closest an error at speed y gets to e from either side."""
    r = round_to(y + e, precision)
    while subtract(r, y, precision) > e:
        r = next_after(r, -math.inf, precision)
    while subtract(r, y, precision) < e:
        r = next_after(r, math.inf, precision)
    hi = r
    lo = next_after(r, -math.inf, precision)
    return lo, hi


def range_points(lo: float, hi: float) -> list[float]:
    """Each finite end of [lo, hi], the first value beyond it in binary64 and in binary32,
    and a point just inside it."""
    out = []
    for end, outward in ((hi, 1.0), (lo, -1.0)):
        if not math.isfinite(end):
            continue
        out.append(end)
        for precision in ("f64", "f32"):
            b = beyond(end, precision, outward)
            if b is not None and b not in out:
                out.append(b)
        span = (hi - lo) if math.isfinite(hi - lo) else max(1.0, abs(end))
        out.append(end - outward * 0.01 * span)
    return out
