"""The fault-handling check: what a model does with NaN, infinite and out-of-range inputs.

Takes a `Model`, a vector set, a run's `Results` (C or Python: they are compared bit for
bit elsewhere, so the check holds for both) and the parameters; gives the findings.

Which inputs are valid is computed here from the model's declarations alone, not from
its code: an input is valid when it lies in its declared range (`Signal.range`,
resolved by `dynogen.model.input_ranges`, ends rounded to the precision), so NaN is
always invalid and so is +-Inf unless a range end is infinite.

What is required follows what the model declares:
- every model: the vector set makes every input invalid at least once;
- a model with a status bit named INPUT_FAULT (`FAULT_BIT`): on a step with any invalid
  input that flag alone is set and the whole state is left exactly as it was; state and
  outputs are never NaN or infinite; the first valid (and enabled) step after a fault
  runs normally: no fault (or disabled) flag; the state is updated on such steps (not
  on every one: a step may legitimately keep a state element, e.g. a saturated
  integrator);
- a model of role "speed-controller" (the role's interface: torque_cmd, enable in [0, 1],
  active above 0.5) additionally commands torque_cmd = +0.0 on a fault step, and with a
  status bit named DISABLED (`DISABLED_BIT`), a valid step with enable <= 0.5 sets that
  flag alone, commands +0.0 and holds the state.
A model that declares no INPUT_FAULT bit has no fault behaviour to check beyond the
bit-for-bit comparison of those steps with the reference; the report says so.
"""
from __future__ import annotations

import numpy as np

from ..model import Model, input_ranges
from .reference import step_labeler
from .vectors import Results, VectorSet

FAULT_BIT = "INPUT_FAULT"
DISABLED_BIT = "DISABLED"
ENABLE_INPUT = "enable"
ENABLE_THRESHOLD = 0.5
SAFE_OUTPUT = "torque_cmd"


def _bit(model: Model, name: str) -> int | None:
    return next((b.value for b in model.status_bits if b.name == name), None)


def contract(model: Model) -> dict:
    """What the fault check requires of `model` (see the module docstring)."""
    speed = model.role == "speed-controller"
    inputs = {s.name for s in model.inputs}
    fault = _bit(model, FAULT_BIT)
    disabled = _bit(model, DISABLED_BIT) if speed and ENABLE_INPUT in inputs else None
    return {"fault_bit": fault, "disabled_bit": disabled,
            "zero_output": SAFE_OUTPUT if speed and fault is not None else None,
            "enable_input": ENABLE_INPUT if disabled is not None else None}


def describe(model: Model) -> str:
    """The required behaviour in words, for the report."""
    c = contract(model)
    ranges = ", ".join(f"{s.name} in [{_fmt(s.range[0])}, {_fmt(s.range[1])}]" if s.range else
                       f"{s.name} any real" for s in model.inputs)
    text = (f"Valid inputs (declared ranges; NaN is always invalid): {ranges}. ")
    if c["fault_bit"] is None:
        return text + ("The model declares no INPUT_FAULT status bit: its handling of invalid "
                       "inputs is checked only bit for bit against the Python reference (the "
                       "vector set makes every input invalid).")
    text += (f"While any input is invalid the model sets {model.status_macro_prefix}_{FAULT_BIT} "
             "and no other flag and leaves its whole state unchanged")
    if c["zero_output"]:
        text += f", commanding {c['zero_output']} = +0.0"
    text += "; no state element or output is ever NaN or infinite. "
    if c["disabled_bit"] is not None:
        text += (f"A valid {ENABLE_INPUT} <= {ENABLE_THRESHOLD} gives "
                 f"{model.status_macro_prefix}_{DISABLED_BIT} with the same zero command and "
                 "held state. ")
    return text + "The first valid sample afterwards runs normally (recovery without reset)."


def _fmt(v) -> str:
    return v if isinstance(v, str) else f"{v:g}"


def _per_input(model: Model, vectors: VectorSet, precision: str,
               params: dict) -> dict[str, np.ndarray]:
    """Per input: valid per step (inside its declared range, ends rounded to the precision)."""
    data = vectors.as_precision(precision).astype(np.float64)
    rnd = (lambda x: float(np.float32(x))) if precision == "f32" else float
    out = {}
    with np.errstate(invalid="ignore", over="ignore"):
        for name, (lo, hi) in input_ranges(model, params).items():
            x = data[:, vectors.names.index(name)]
            out[name] = (x >= rnd(lo)) & (x <= rnd(hi))
    return out


def input_validity(model: Model, vectors: VectorSet, precision: str,
                   params: dict) -> tuple[np.ndarray, np.ndarray]:
    """(valid, enabled) per step on the inputs rounded to the precision, from the
    declared ranges (enabled: valid and, for a speed controller, enable > 0.5)."""
    ok = np.ones(vectors.n_steps, dtype=bool)
    for good in _per_input(model, vectors, precision, params).values():
        ok &= good
    enabled = ok.copy()
    c = contract(model)
    if c["enable_input"] is not None:
        x = vectors.as_precision(precision)[:, vectors.names.index(c["enable_input"])]
        with np.errstate(invalid="ignore"):
            enabled &= x.astype(np.float64) > ENABLE_THRESHOLD
    return ok, enabled


def comparable_steps(model: Model, vectors: VectorSet, params: dict) -> np.ndarray:
    """Steps where an f32 and an f64 run can be compared: valid inputs in both
    precisions, inside sequences whose valid/enabled pattern is the same in both
    (an input valid in one precision only, e.g. just beyond a limit that rounds onto
    it in binary32, makes the states part ways for good)."""
    v64, e64 = input_validity(model, vectors, "f64", params)
    v32, e32 = input_validity(model, vectors, "f32", params)
    same = (v64 == v32) & (e64 == e32)
    keep = np.zeros(vectors.n_steps, dtype=bool)
    for start, (_, n) in zip(vectors.starts(), vectors.sequences):
        if np.all(same[start:start + n]):
            keep[start:start + n] = True
    return keep & v64 & v32


def fault_behaviour(model: Model, vectors: VectorSet, results: Results, params: dict,
                    initial_state: np.ndarray) -> dict:
    """The checks of the module docstring on `results` (initial_state: the flattened
    state after reset, in the run's precision)."""
    c = contract(model)
    precision = results.precision
    valid, enabled = input_validity(model, vectors, precision, params)
    per_input = _per_input(model, vectors, precision, params)
    fault = ~valid
    n = results.n_steps
    state = results.state
    resets = vectors.reset_mask()
    before = np.empty_like(state)
    before[1:] = state[:-1]
    before[resets] = initial_state.astype(state.dtype)
    held = np.all(state.view(np.uint8).reshape(n, -1) == before.view(np.uint8).reshape(n, -1),
                  axis=1)
    checks: dict = {
        "contract": {k: v for k, v in c.items() if v is not None},
        "fault_steps": int(fault.sum()),
        "invalid_steps_per_input": {k: int((~v).sum()) for k, v in per_input.items()},
        "valid_steps": int(valid.sum()),
    }
    every_input = all(v > 0 for v in checks["invalid_steps_per_input"].values())
    checks["every_input_made_invalid"] = every_input
    if c["fault_bit"] is None:
        checks["passed"] = bool(checks["fault_steps"] > 0 and every_input)
        return checks

    fb, db = c["fault_bit"], c["disabled_bit"]
    status = results.outputs[model.status_output].astype(np.int64)
    zero = np.ones(n, dtype=bool)
    if c["zero_output"]:
        out = results.outputs[c["zero_output"]]
        zero = (out == 0) & ~np.signbit(out)
    fault_ok = fault & (status == fb) & zero & held
    no_flag_when_valid = valid & ((status & fb) == 0)
    finite_state = bool(np.all(np.isfinite(state)))
    finite_out = all(bool(np.all(np.isfinite(results.outputs[k]))) for k in results.output_names
                     if results.outputs[k].dtype.kind == "f")
    after_fault = np.zeros(n, dtype=bool)
    after_fault[1:] = fault[:-1] & ~resets[1:]
    recovery = after_fault & valid & enabled
    quiet = fb | (db or 0)
    recovered = recovery & ((status & quiet) == 0)
    checks.update({
        "fault_steps_ok": int(fault_ok.sum()),
        "valid_steps_without_fault_flag": int(no_flag_when_valid.sum()),
        "recovery_steps": int(recovery.sum()),
        "recovery_steps_ok": int(recovered.sum()),
        "recovery_steps_state_updated": int((recovered & ~held).sum()),
        "state_always_finite": finite_state,
        "outputs_always_finite": finite_out,
    })
    passed = (checks["fault_steps"] > 0 and every_input
              and checks["fault_steps_ok"] == checks["fault_steps"]
              and checks["valid_steps_without_fault_flag"] == checks["valid_steps"]
              and checks["recovery_steps"] > 0
              and checks["recovery_steps_ok"] == checks["recovery_steps"]
              and checks["recovery_steps_state_updated"] > 0
              and finite_state and finite_out)
    if db is not None:
        disabled = valid & ~enabled
        disabled_ok = disabled & (status == db) & zero & held
        checks["disabled_steps"] = int(disabled.sum())
        checks["disabled_steps_ok"] = int(disabled_ok.sum())
        passed = passed and checks["disabled_steps_ok"] == checks["disabled_steps"]
    checks["passed"] = bool(passed)
    labels = step_labeler(vectors)
    bad = np.nonzero(fault & ~fault_ok)[0]
    if bad.size:
        k = int(bad[0])
        checks["first_bad_fault_step"] = {"step": k, "where": labels(k), "status": int(status[k]),
                                          "state_held": bool(held[k])}
        if c["zero_output"]:
            checks["first_bad_fault_step"][c["zero_output"]] = repr(
                float(results.outputs[c["zero_output"]][k]))
    bad = np.nonzero(recovery & ~recovered)[0]
    if bad.size:
        k = int(bad[0])
        checks["first_bad_recovery_step"] = {"step": k, "where": labels(k), "status": int(status[k])}
    return checks
