"""Open-loop back-to-back: a model's generated C against its Python reference, bit for bit.

Takes builds of a model (`cbuild.Build`), a vector set and the reference run
(`reference.run_reference`); gives comparisons.

For a vector set and a precision:
- `Build.run` plays the whole set through one C build in one call, returning every
  output and every state element after each step as `vectors.Results`, with the
  parameter values the C really used;
- `reference.run_reference` does the same with the Python reference (`FLOAT64` for
  f64, `FLOAT32` - numpy.float32 op by op - for f32);
- `reference.compare_results` compares them signal by signal by ULP distance
  (NaN only equal to the same NaN bits, -0.0 and +0.0 distinct) and keeps the first
  mismatch of each signal with its step, its sequence and both values.

`compiler_matrix` repeats the C run for every toolchain of `cbuild.MATRIX` (gcc and
clang at -O0/-O2/-O3): each against the reference and against each other.
`f32_deviation` measures (does not bound) the f32 C against the f64 reference per
signal. The fault-handling check is `faults.fault_behaviour`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cbuild import Build
from .reference import (Comparison, NAN_MISMATCH, compare_results, run_reference,
                        step_labeler, ulp_distance)
from .vectors import Results, VectorSet


@dataclass
class OpenLoop:
    """One open-loop comparison (C build against the reference)."""
    precision: str
    toolchain: str
    comparison: Comparison
    reference: Results
    got: Results

    @property
    def equal(self) -> bool:
        return self.comparison.equal

    def as_dict(self) -> dict:
        d = self.comparison.as_dict()
        d["toolchain"] = self.toolchain
        d["steps"] = self.reference.n_steps
        d["values_compared"] = int(sum(s.values for s in self.comparison.signals))
        return d


def open_loop(build: Build, vectors: VectorSet, precision: str,
              reference: Results | None = None, params: dict | None = None, cfg=None) -> OpenLoop:
    """The C build against the reference over `vectors` (default parameters in the C;
    params/cfg: those of the reference when it is computed here)."""
    if reference is None:
        reference = run_reference(build.model, vectors, precision, params=params, cfg=cfg)
    got = build.run(vectors, precision)
    cmp = compare_results(reference, got, step_labeler(vectors))
    return OpenLoop(precision, build.toolchain.name, cmp, reference, got)


def _raw_equal(a: Results, b: Results) -> bool:
    if a.state.tobytes() != b.state.tobytes():
        return False
    return all(a.outputs[k].tobytes() == b.outputs[k].tobytes() for k in a.output_names)


def compiler_matrix(builds: dict[str, Build], vectors: VectorSet, precision: str,
                    reference: Results, progress=None) -> dict:
    """Every build of the matrix against the reference and against the first build."""
    rows = {}
    first: Results | None = None
    first_name = ""
    labels = step_labeler(vectors)
    for name, b in builds.items():
        if progress:
            progress(f"{b.model.name} {precision}: open loop with {name}")
        got = b.run(vectors, precision)
        cmp = compare_results(reference, got, labels)
        if first is None:
            first, first_name = got, name
        rows[name] = {"equal_to_reference": cmp.equal, "max_ulp": cmp.max_ulp,
                      "mismatching_signals": len(cmp.mismatching()),
                      "same_bytes_as": first_name if _raw_equal(first, got) else None,
                      "summary": cmp.summary(limit=3)}
    return {"toolchains": rows,
            "all_equal": bool(rows) and all(r["equal_to_reference"] and r["same_bytes_as"]
                                            for r in rows.values())}


def f32_deviation(ref64: Results, got32: Results, valid: np.ndarray | None = None) -> dict:
    """Per signal: the f32 run against the f64 reference (a measured figure).

    abs: |x32 - x64| (in the signal's unit), also relative to the signal's range
    (max |x64|); ulp32: ULP distance in binary32 between x32 and x64 rounded to
    binary32, i.e. how many float32 steps the single-precision model is away
    from the double one (large where a value crosses zero). `valid` selects the
    steps (see `faults.comparable_steps`).
    """
    out = {}
    for (name, a64), (_, a32) in zip(ref64.signals(), got32.signals()):
        if a64.dtype.kind != "f":
            x, y = a64.astype(np.int64), a32.astype(np.int64)
            if valid is not None:
                x, y = x[valid], y[valid]
            out[name] = {"kind": "uint32", "steps_different": int(np.count_nonzero(x != y)),
                         "values": int(x.size)}
            continue
        x64 = a64.astype(np.float64)
        x32 = a32.astype(np.float64)
        if valid is not None:
            x64, x32 = x64[valid], x32[valid]
        fin = np.isfinite(x64) & np.isfinite(x32)
        with np.errstate(over="ignore", invalid="ignore"):
            ulp = ulp_distance(x64.astype(np.float32), x32.astype(np.float32))
        ulp = ulp[fin]
        d = np.abs(x32[fin] - x64[fin])
        if d.size == 0:
            out[name] = {"kind": "real", "values": 0}
            continue
        steps = np.nonzero(valid)[0] if valid is not None else np.arange(a64.size)
        k = int(np.argmax(d))
        scale = float(np.max(np.abs(x64[fin])))
        out[name] = {
            "kind": "real", "values": int(d.size),
            "max_abs": float(d.max()), "rms_abs": float(np.sqrt(np.mean(d ** 2))),
            "scale": scale, "max_abs_over_scale": float(d.max() / scale) if scale > 0 else 0.0,
            "max_ulp32": int(ulp.max()), "median_ulp32": float(np.median(ulp)),
            "p99_ulp32": float(np.percentile(ulp.astype(np.float64), 99)),
            "bit_equal_share": float(np.mean(ulp == 0)),
            "max_abs_step": int(steps[np.nonzero(fin)[0][k]]),
            "non_finite_mismatch": int(np.count_nonzero(np.isfinite(x64) != np.isfinite(x32))),
        }
    return out


def ulp_histogram(comparisons: list[OpenLoop]) -> dict[str, list[int]]:
    """Counts of ULP distances in bins 0, 1, 2-3, 4-7, ... 2^k.., NaN mismatch, per precision."""
    out = {}
    for ol in comparisons:
        dists = []
        for (name, ref), (_, got) in zip(ol.reference.signals(), ol.got.signals()):
            dists.append(ulp_distance(ref, got))
        d = np.concatenate(dists) if dists else np.zeros(0, dtype=np.uint64)
        bins = [int(np.count_nonzero(d == 0))]
        nan = d == NAN_MISMATCH
        finite = d[~nan]
        for k in range(0, 64):
            lo, hi = 1 << k, 1 << (k + 1)
            bins.append(int(np.count_nonzero((finite >= lo) & (finite < hi))))
        while len(bins) > 2 and bins[-1] == 0:
            bins.pop()
        bins.append(int(np.count_nonzero(nan)))
        out[f"{ol.precision} {ol.toolchain}"] = bins
    return out
