"""A generic seeded vector set for any model, drawn from its inputs' declared ranges.

Takes a `Model` (its inputs and `dynogen.model.input_ranges`), the bench configuration
(for the parameters the ranges name), a seed and a scale; gives (label, rows) parts
whose columns are the model's inputs in declaration order. Used for the models that are
not speed controllers and bring no generator of their own (`Model.vectors`).

- range ends: every finite end of every input's range, the first value beyond it in
  binary64 and in binary32, and a point just inside, one input at a time between
  nominal samples;
- bad values in each input (NaN quiet, signalling and negative, +-Inf, +-0, subnormals
  of both precisions, huge magnitudes), each inserted into its own running random
  sequence (so no two different NaNs ever meet in a model that keeps one in its state:
  which payload such an operation returns is left open by IEEE 754), some held for
  three samples; then in every input at once;
- random sequences: independent points inside the ranges, points across them (a fifth
  of the span beyond each end), levels held for 1 to 40 samples (so a state can settle
  and reach its limits), and short sequences, each starting from a reset.
An infinite range end is replaced by a typical magnitude (1e3, or a thousand times the
finite end) for the random draws; the bad values are tried all the same.
"""
from __future__ import annotations

import math

import numpy as np

from ..model import Model, input_ranges
from .ieee import bad_values, range_points

Part = tuple[str, np.ndarray]


def _draw_span(lo: float, hi: float) -> tuple[float, float]:
    """A finite interval to draw random values of a range from."""
    if math.isfinite(lo) and math.isfinite(hi):
        return lo, hi
    if math.isfinite(lo):
        return lo, lo + 1e3 * max(1.0, abs(lo))
    if math.isfinite(hi):
        return hi - 1e3 * max(1.0, abs(hi)), hi
    return -1e3, 1e3


def _nominal(lo: float, hi: float) -> float:
    a, b = _draw_span(lo, hi)
    return 0.0 if a <= 0.0 <= b else 0.5 * (a + b)


def generic_parts(model: Model, cfg, seed: int, scale: float) -> list[Part]:
    params = model.params_from_config(cfg)
    ranges = [input_ranges(model, params)[s.name] for s in model.inputs]
    spans = [_draw_span(lo, hi) for lo, hi in ranges]
    k = len(ranges)
    nominal = np.array([_nominal(lo, hi) for lo, hi in ranges])
    rng = np.random.default_rng(seed)
    bad = bad_values()
    parts: list[Part] = []

    def inside(n: int) -> np.ndarray:
        return np.column_stack([rng.uniform(a, b, n) for a, b in spans]).reshape(n, k)

    # range ends, one input at a time
    rows = [nominal.copy() for _ in range(4)]
    for i, (lo, hi) in enumerate(ranges):
        for v in range_points(lo, hi):
            row = nominal.copy()
            row[i] = v
            rows += [row, nominal.copy()]
    parts.append(("range ends and one ulp beyond", np.array(rows)))

    # bad values inside running sequences, one bad value per sequence: a model without an
    # input guard may keep a NaN in its state, and two NaNs meeting in one operation give
    # the payload of either (IEEE 754 leaves it open; C compilers commute operands)
    for i, sig in enumerate(model.inputs):
        for j, v in enumerate(bad):
            row = inside(1)[0]
            row[i] = v
            rows = list(inside(3)) + [row] * (3 if j % 4 == 0 else 1) + list(inside(2))
            parts.append((f"bad value {j + 1} in {sig.name}", np.array(rows)))
    for j, v in enumerate(bad):
        parts.append((f"bad value {j + 1} in every input",
                      np.array(list(inside(2)) + [np.full(k, v)] + list(inside(2)))))

    # random sequences
    n = max(50, int(800 * scale))
    parts.append(("random points inside the ranges", inside(n)))
    across = np.column_stack([rng.uniform(a - 0.2 * (b - a), b + 0.2 * (b - a), n)
                              for a, b in spans]).reshape(n, k)
    parts.append(("random points across the range ends", across))
    rows = []
    while len(rows) < n:
        row = inside(1)[0]
        rows += [row] * int(rng.integers(1, 41))
    parts.append(("random levels held 1-40 samples", np.array(rows[:max(n, 1)])))
    for j in range(max(3, int(10 * scale))):
        parts.append((f"short sequence {j + 1} after a reset", inside(int(rng.integers(1, 9)))))
    return parts
