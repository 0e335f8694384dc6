"""Open-loop back-to-back: the generated C against the Python reference, bit for bit.

For a vector set (`vectors.generate_vectors`) and a precision:
- `run_c` plays the whole set through one C build in one call (the harness of
  `cbuild`), returning every output and every state element after each step as
  `vectors.Results`, with the parameter values the C really used;
- `reference.run_reference` does the same with the Python reference (`FLOAT64` for
  f64, `FLOAT32` - numpy.float32 op by op - for f32);
- `reference.compare_results` compares them signal by signal by ULP distance
  (NaN only equal to the same NaN bits, -0.0 and +0.0 distinct) and keeps the first
  mismatch of each signal with its step, its sequence and both values.

`compiler_matrix` repeats the C run for every toolchain of `cbuild.MATRIX` (gcc and
clang at -O0/-O2/-O3): each against the reference and against each other.
`f32_deviation` measures (does not bound) the f32 C against the f64 reference per
signal. `fault_behaviour` checks the documented input-fault behaviour on a run
(the same for C and Python, since the runs are bit-identical).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import cbuild
from .reference import (Comparison, NAN_MISMATCH, compare_results,
                        run_reference, step_labeler, ulp_distance)
from .vectors import Results, VectorSet, real_dtype


def run_c(build: cbuild.Build, vectors: VectorSet, precision: str,
          params: dict | None = None) -> Results:
    """Outputs and state per step of the C build over `vectors` (one C call).

    params: SI parameters to run with (default: the compiled-in default parameters)."""
    iface = build.iface
    pointer = build.new_params(precision, params) if params is not None \
        else build.params_pointer(precision)
    real = real_dtype(precision)
    cols = [vectors.names.index(name) for name in iface.input_names]
    data = np.ascontiguousarray(vectors.as_precision(precision)[:, cols], dtype=real)
    n = data.shape[0]
    resets = np.ascontiguousarray(vectors.reset_mask().astype(np.uint8))
    n_real, n_u32 = len(iface.real_outputs), len(iface.u32_outputs)
    state_names = iface.elements("state")
    out_real = np.zeros((n, n_real), dtype=real)
    out_u32 = np.zeros((n, max(1, n_u32)), dtype=np.uint32)
    state = np.zeros((n, len(state_names)), dtype=real)
    fn = getattr(build.lib, f"dynogen_harness_run_{precision}")
    fn(pointer, build.pointer(precision, data),
       build.pointer(precision, resets), n, build.pointer(precision, out_real),
       build.pointer(precision, out_u32), build.pointer(precision, state))
    outputs = {}
    kinds = []
    for sig in iface.outputs:
        if sig.ctype == "uint32":
            outputs[sig.name] = out_u32[:, iface.u32_outputs.index(sig.name)].copy()
            kinds.append("u")
        else:
            outputs[sig.name] = out_real[:, iface.real_outputs.index(sig.name)].copy()
            kinds.append("f")
    return Results(precision, tuple(s.name for s in iface.outputs), tuple(kinds),
                   tuple(state_names), outputs, state, build.flat_params(precision, pointer),
                   tuple(iface.elements("params")))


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


def open_loop(build: cbuild.Build, vectors: VectorSet, precision: str,
              reference: Results | None = None, params: dict | None = None, cfg=None) -> OpenLoop:
    if reference is None:
        reference = run_reference(vectors, precision, params=params, cfg=cfg)
    got = run_c(build, vectors, precision)
    cmp = compare_results(reference, got, step_labeler(vectors))
    return OpenLoop(precision, build.toolchain.name, cmp, reference, got)


def _raw_equal(a: Results, b: Results) -> bool:
    if a.state.tobytes() != b.state.tobytes():
        return False
    return all(a.outputs[k].tobytes() == b.outputs[k].tobytes() for k in a.output_names)


def compiler_matrix(builds: dict[str, cbuild.Build], vectors: VectorSet, precision: str,
                    reference: Results, progress=None) -> dict:
    """Every build of the matrix against the reference and against the first build."""
    rows = {}
    first: Results | None = None
    first_name = ""
    labels = step_labeler(vectors)
    for name, b in builds.items():
        if progress:
            progress(f"{precision} open loop with {name}")
        got = run_c(b, vectors, precision)
        cmp = compare_results(reference, got, labels)
        if first is None:
            first, first_name = got, name
        rows[name] = {"equal_to_reference": cmp.equal, "max_ulp": cmp.max_ulp,
                      "mismatching_signals": len(cmp.mismatching()),
                      "same_bytes_as": first_name if _raw_equal(first, got) else None,
                      "summary": cmp.summary(limit=3)}
    return {"toolchains": rows,
            "all_equal": all(r["equal_to_reference"] and r["same_bytes_as"] for r in rows.values())}


# --------------------------------------------------------------------------------------
# f32 against f64
# --------------------------------------------------------------------------------------
def comparable_steps(vectors: VectorSet, params: dict) -> np.ndarray:
    """Steps where an f32 and an f64 run can be compared: valid inputs in both
    precisions, inside sequences whose valid/enabled pattern is the same in both
    (an input valid in one precision only, e.g. just beyond a limit that rounds onto
    it in binary32, makes the states part ways for good)."""
    v64, e64 = input_validity(vectors, "f64", params)
    v32, e32 = input_validity(vectors, "f32", params)
    same = (v64 == v32) & (e64 == e32)
    keep = np.zeros(vectors.n_steps, dtype=bool)
    for start, (_, n) in zip(vectors.starts(), vectors.sequences):
        if np.all(same[start:start + n]):
            keep[start:start + n] = True
    return keep & v64 & v32


def f32_deviation(ref64: Results, got32: Results, valid: np.ndarray | None = None) -> dict:
    """Per signal: the f32 run against the f64 reference (a measured figure).

    abs: |x32 - x64| (in the signal's unit), also relative to the signal's range
    (max |x64|); ulp32: ULP distance in binary32 between x32 and x64 rounded to
    binary32, i.e. how many float32 steps the single-precision controller is away
    from the double one (large where a value crosses zero). `valid` selects the
    steps (see `comparable_steps`).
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


# --------------------------------------------------------------------------------------
# fault behaviour (input_guard): checked on a run, identical for C and Python
# --------------------------------------------------------------------------------------
def input_validity(vectors: VectorSet, precision: str, params: dict) -> tuple[np.ndarray, np.ndarray]:
    """(valid, enabled) per step, as input_guard defines them, on the inputs rounded to
    the precision (computed here independently of the controller code)."""
    data = vectors.as_precision(precision).astype(np.float64)
    col = {name: data[:, vectors.names.index(name)] for name in vectors.names}
    rnd = (lambda x: float(np.float32(x))) if precision == "f32" else float
    ol, dl, fl = rnd(params["omega_limit"]), rnd(params["domega_limit"]), rnd(params["fx_max_limit"])
    with np.errstate(invalid="ignore"):
        ok = ((np.abs(col["omega_ref"]) <= ol) & (np.abs(col["omega_meas"]) <= ol)
              & (np.abs(col["domega_ref"]) <= dl) & (col["fx_max"] >= 0.0) & (col["fx_max"] <= fl)
              & (col["enable"] >= 0.0) & (col["enable"] <= 1.0))
        enabled = ok & (col["enable"] > 0.5)
    return ok, enabled


def fault_behaviour(vectors: VectorSet, results: Results, params: dict) -> dict:
    """Checks of the documented behaviour (input_guard.py) on `results`:
    - a step with any invalid input sets STATUS_INPUT_FAULT and no other flag, commands
      +0.0 torque and leaves the whole state exactly as it was;
    - no NaN or infinity in any state element or output, ever;
    - the first valid, enabled step after a fault runs normally (no fault bit, state
      updated by the step)."""
    from ..controller.input_guard import STATUS_DISABLED, STATUS_INPUT_FAULT

    precision = results.precision
    valid, enabled = input_validity(vectors, precision, params)
    status = results.outputs["status"].astype(np.int64)
    torque = results.outputs["torque_cmd"]
    state = results.state
    resets = vectors.reset_mask()
    n = results.n_steps
    # state before each step: the previous row, or the initial state at a reset
    from ..signals import flatten
    from ..controller.snpi_rbf import initial_state, params_in, state_signals
    from ..ops import float_ops
    ops = float_ops(precision)
    p = params_in(params, ops)
    m, nn = len(params["c_initial"]), len(params["c_initial"][0])
    init = np.array(flatten(state_signals(m, nn), initial_state(p, ops)), dtype=state.dtype)
    before = np.empty_like(state)
    before[1:] = state[:-1]
    before[resets] = init
    held = np.all(state.view(np.uint8).reshape(n, -1) == before.view(np.uint8).reshape(n, -1), axis=1)
    fault = ~valid
    zero_torque = (torque == 0) & ~np.signbit(torque)
    fault_ok = fault & ((status & STATUS_INPUT_FAULT) != 0) & (status == STATUS_INPUT_FAULT) \
        & zero_torque & held
    no_flag_when_valid = valid & ((status & STATUS_INPUT_FAULT) == 0)
    disabled = valid & ~enabled
    disabled_ok = disabled & (status == STATUS_DISABLED) & zero_torque & held
    finite_state = bool(np.all(np.isfinite(state)))
    finite_out = all(bool(np.all(np.isfinite(results.outputs[k]))) for k in results.output_names
                     if results.outputs[k].dtype.kind == "f")
    # recovery: valid & enabled steps right after a fault step (same sequence)
    after_fault = np.zeros(n, dtype=bool)
    after_fault[1:] = fault[:-1] & ~resets[1:]
    recovery = after_fault & valid & enabled
    recovered = recovery & ((status & (STATUS_INPUT_FAULT | STATUS_DISABLED)) == 0) & ~held
    checks = {
        "fault_steps": int(fault.sum()),
        "fault_steps_ok": int(fault_ok.sum()),
        "valid_steps_without_fault_flag": int(no_flag_when_valid.sum()),
        "valid_steps": int(valid.sum()),
        "disabled_steps": int(disabled.sum()),
        "disabled_steps_ok": int(disabled_ok.sum()),
        "recovery_steps": int(recovery.sum()),
        "recovery_steps_ok": int(recovered.sum()),
        "state_always_finite": finite_state,
        "outputs_always_finite": finite_out,
    }
    checks["passed"] = bool(
        checks["fault_steps"] > 0 and checks["fault_steps_ok"] == checks["fault_steps"]
        and checks["valid_steps_without_fault_flag"] == checks["valid_steps"]
        and checks["disabled_steps_ok"] == checks["disabled_steps"]
        and checks["recovery_steps"] > 0 and checks["recovery_steps_ok"] == checks["recovery_steps"]
        and finite_state and finite_out)
    bad = np.nonzero(fault & ~fault_ok)[0]
    if bad.size:
        k = int(bad[0])
        checks["first_bad_fault_step"] = {"step": k, "where": step_labeler(vectors)(k),
                                          "status": int(status[k]), "torque_cmd": repr(float(torque[k])),
                                          "state_held": bool(held[k])}
    bad = np.nonzero(recovery & ~recovered)[0]
    if bad.size:
        k = int(bad[0])
        checks["first_bad_recovery_step"] = {"step": k, "where": step_labeler(vectors)(k),
                                             "status": int(status[k])}
    return checks


def ulp_histogram(comparisons: list[OpenLoop]) -> dict[str, list[int]]:
    """Counts of ULP distances in bins 0, 1, 2-3, 4-7, ... 2^k.., NaN mismatch, per precision."""
    out = {}
    for ol in comparisons:
        dists = []
        for (name, ref), (_, got) in zip(ol.reference.signals(), ol.got.signals()):
            dists.append(ulp_distance(ref, got))
        d = np.concatenate(dists)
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
