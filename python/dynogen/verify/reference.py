"""Run a model's Python reference over a vector set, and compare runs bit for bit.

`run_reference(model, vectors, precision)` steps the model's `step` with the float
namespace of the precision (`FLOAT64`: Python floats, the reference of the f64 C;
`FLOAT32`: numpy.float32 op by op, the reference of the f32 C) and returns every
output and every state element after each step as arrays (`vectors.Results`).
The inputs are first rounded to the precision, exactly as a run of that precision
reads them from a vector file; the columns are taken by the model's input names.

ULP distance (`ulp_distance`): each real is mapped to an ordered integer such that
neighbouring representable values differ by one, with -0.0 and +0.0 two distinct
neighbours (so a sign-of-zero difference is 1 ULP, never 0):
    bits >= 0 (sign clear):  ord = bits
    bits <  0 (sign set):    ord = -1 - (bits & magnitude mask)
A NaN is equal (distance 0) only to a NaN with the same bits; a NaN against
anything else is `NAN_MISMATCH` (the largest uint64). Integer outputs (the status
word) compare by absolute difference.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Model, params_in
from .layout import Layout
from .vectors import Results, VectorSet, real_dtype

#: distance reported when a NaN meets a non-NaN or a NaN with other bits
NAN_MISMATCH = np.iinfo(np.uint64).max


def _default_model() -> Model:
    from .. import registry
    return registry.get(registry.DEFAULT)


def declarations(model: Model, params: dict | None = None, cfg=None):
    """(output names, output kinds, state element names, parameter element names) of
    `model` for the shapes in `params` (default: from cfg): what a result file without
    a names block holds."""
    lay = Layout.of(model, params, cfg)
    return lay.output_names, lay.output_kinds, lay.state_elements, lay.param_elements


def controller_declarations(params: dict):
    """Transitional: `declarations` of the registry's default model."""
    return declarations(_default_model(), params)


def flat_params(model: Model, params: dict, precision: str) -> np.ndarray:
    """The parameters flattened in declaration order, rounded to the precision."""
    from ..signals import flatten

    with np.errstate(over="ignore"):
        return np.array([float(v) for v in flatten(model.interface(params).params, params)],
                        dtype=real_dtype(precision))


def initial_state_row(model: Model, params: dict, precision: str) -> np.ndarray:
    """The state after init/reset, flattened, in the precision."""
    from ..ops import float_ops
    from ..signals import flatten

    ops = float_ops(precision)
    p = params_in(params, ops)
    return np.array(flatten(model.interface(params).state, model.initial_state(p, ops)),
                    dtype=real_dtype(precision))


def run_reference(model, vectors=None, precision: str = "f64", params: dict | None = None,
                  cfg=None) -> Results:
    """Outputs and state per step of the model's Python reference over `vectors`.

    params: SI parameters as from `model.params_from_config` (default: from cfg,
    default cfg: the shipped configuration). The state is reset to
    `model.initial_state` at the start of every sequence.

    Transitional: called as `run_reference(vectors, precision, ...)` it runs the
    registry's default model.
    """
    from ..config import load_config
    from ..ops import float_ops
    from ..signals import flatten

    if isinstance(model, VectorSet):              # run_reference(vectors, precision, ...)
        if vectors is not None:
            precision = vectors
        model, vectors = _default_model(), model
    ops = float_ops(precision)
    if params is None:
        params = model.params_from_config(cfg if cfg is not None else load_config())
    lay = Layout.of(model, params)
    p = params_in(params, ops)
    st_sig = lay.iface.state
    data = vectors.as_precision(precision)
    n_steps = data.shape[0]
    real = real_dtype(precision)
    outputs = {name: np.zeros(n_steps, dtype=real if kind == "f" else np.dtype("<u4"))
               for name, kind in zip(lay.output_names, lay.output_kinds)}
    state_rows = np.zeros((n_steps, len(lay.state_elements)), dtype=real)
    resets = vectors.reset_mask()
    missing = [n for n in lay.input_names if n not in vectors.names]
    if missing:
        raise ValueError(f"the vector set has no column for the input(s) {', '.join(missing)} "
                         f"of {model.name}")
    cols = [(name, vectors.names.index(name)) for name in lay.input_names]
    conv = float if precision == "f64" else np.float32
    u32 = [(s.name, s.ctype == "uint32") for s in lay.outputs]
    state = None
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            if resets[k] or state is None:
                state = model.initial_state(p, ops)
            row = data[k]
            inputs = {name: conv(row[i]) for name, i in cols}
            state, out = model.step(state, inputs, p, ops)
            for name, is_u32 in u32:
                v = out[name]
                outputs[name][k] = int(v) if is_u32 else v
            state_rows[k] = flatten(st_sig, state)
    return Results(precision, lay.output_names, lay.output_kinds, lay.state_elements, outputs,
                   state_rows, flat_params(model, params, precision), lay.param_elements)


# --------------------------------------------------------------------------- ULP

def _int_view(a: np.ndarray) -> tuple[np.ndarray, int]:
    a = np.asarray(a)
    if a.dtype == np.float64:
        return a.view(np.int64).astype(np.int64), 0x7FFFFFFFFFFFFFFF
    if a.dtype == np.float32:
        return a.view(np.int32).astype(np.int64), 0x7FFFFFFF
    raise TypeError(f"ULP distance needs float32 or float64 arrays, got {a.dtype}")


def ordered(a: np.ndarray) -> np.ndarray:
    """Ordered-integer image of float32/float64 values (int64): monotonic in the
    value, consecutive for neighbouring representable values, -0.0 -> -1, +0.0 -> 0.
    NaNs map to values beyond the infinities (meaningless for distance)."""
    bits, mask = _int_view(a)
    return np.where(bits >= 0, bits, -1 - (bits & mask))


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise ULP distance (uint64) of two float arrays of the same dtype, or
    the absolute difference of two integer arrays. NaN rules as in the module doc."""
    a = np.asarray(a)
    b = np.asarray(b)
    if a.dtype != b.dtype:
        raise TypeError(f"cannot compare {a.dtype} with {b.dtype}")
    if a.dtype.kind in "ui":
        x = a.astype(np.int64)
        y = b.astype(np.int64)
        return np.abs(x - y).astype(np.uint64)
    oa = ordered(a).astype(np.uint64)
    ob = ordered(b).astype(np.uint64)
    # |oa - ob| without overflow: subtract in modular uint64 in the right order
    ge = ordered(a) >= ordered(b)
    with np.errstate(over="ignore"):
        dist = np.where(ge, oa - ob, ob - oa)
    na, nb = np.isnan(a), np.isnan(b)
    same_bits = _int_view(a)[0] == _int_view(b)[0]
    dist = np.where(na | nb, np.where(na & nb & same_bits, np.uint64(0), NAN_MISMATCH), dist)
    return dist.astype(np.uint64)


def bits_equal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise: identical bit patterns (so NaN == NaN with the same bits, +0 != -0)."""
    return ulp_distance(a, b) == 0


def _hex_bits(v) -> str:
    arr = np.asarray([v])
    if arr.dtype == np.float64:
        return f"0x{int(arr.view(np.uint64)[0]):016x}"
    if arr.dtype == np.float32:
        return f"0x{int(arr.view(np.uint32)[0]):08x}"
    return str(int(arr[0]))


@dataclass
class SignalComparison:
    """Comparison of one signal over all steps."""
    name: str
    values: int
    max_ulp: int
    mismatches: int
    nan_mismatches: int
    signed_zero_mismatches: int
    first_mismatch: dict | None = None

    def as_dict(self) -> dict:
        return {"values": self.values, "max_ulp": self.max_ulp, "mismatches": self.mismatches,
                "nan_mismatches": self.nan_mismatches,
                "signed_zero_mismatches": self.signed_zero_mismatches,
                "first_mismatch": self.first_mismatch}


@dataclass
class Comparison:
    """Bit-for-bit comparison of two runs (reference first)."""
    signals: list[SignalComparison] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def equal(self) -> bool:
        return not self.problems and all(s.mismatches == 0 for s in self.signals)

    @property
    def max_ulp(self) -> int:
        return max((s.max_ulp for s in self.signals), default=0)

    def mismatching(self) -> list[SignalComparison]:
        return [s for s in self.signals if s.mismatches]

    def summary(self, limit: int = 8) -> str:
        if self.equal:
            n = sum(s.values for s in self.signals)
            return f"bit-identical: {len(self.signals)} signals, {n} values, 0 ULP"
        lines = list(self.problems)
        # earliest divergence first: where to start looking
        order = sorted(self.mismatching(), key=lambda s: (s.first_mismatch or {}).get("step", 0))
        for s in order[:limit]:
            fm = s.first_mismatch or {}
            ulp = "NaN mismatch" if s.max_ulp == int(NAN_MISMATCH) else f"max {s.max_ulp} ULP"
            lines.append(f"{s.name}: {s.mismatches} of {s.values} differ ({ulp}); first at step "
                         f"{fm.get('step')}: reference {fm.get('reference')} "
                         f"({fm.get('reference_bits')}), got {fm.get('got')} ({fm.get('got_bits')})")
        more = len(self.mismatching()) - limit
        if more > 0:
            lines.append(f"... and {more} more signals differ")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"equal": self.equal, "max_ulp": self.max_ulp, "problems": self.problems,
                "signals": {s.name: s.as_dict() for s in self.signals}}


def compare_results(reference: Results, got: Results, step_labels=None) -> Comparison:
    """Compare every output and state element of `got` with `reference`, bit for bit.

    step_labels: optional callable step -> text (e.g. the sequence name) added to the
    first mismatch of each signal."""
    cmp = Comparison()
    if reference.precision != got.precision:
        cmp.problems.append(f"precision {got.precision}, reference {reference.precision}")
        return cmp
    if reference.n_steps != got.n_steps:
        cmp.problems.append(f"{got.n_steps} steps, reference {reference.n_steps}")
        return cmp
    if tuple(reference.output_names) != tuple(got.output_names) or \
            tuple(reference.state_names) != tuple(got.state_names):
        cmp.problems.append("the signal layouts differ")
        return cmp
    if reference.params.size and got.params.size:
        if reference.params.size != got.params.size or \
                not bits_equal(reference.params, got.params).all():
            bad = [reference.param_names[i] if i < len(reference.param_names) else str(i)
                   for i in np.nonzero(~bits_equal(reference.params, got.params))[0]] \
                if reference.params.size == got.params.size else ["(count)"]
            cmp.problems.append("the run used other parameter values than the reference "
                                f"(first: {', '.join(bad[:4])})")
    for (name, ref), (_, val) in zip(reference.signals(), got.signals()):
        dist = ulp_distance(ref, val)
        bad = np.nonzero(dist)[0]
        sc = SignalComparison(name, int(ref.size), int(dist.max()) if dist.size else 0,
                              int(bad.size), 0, 0)
        if bad.size:
            if ref.dtype.kind == "f":
                sc.nan_mismatches = int(np.count_nonzero(dist == NAN_MISMATCH))
                sc.signed_zero_mismatches = int(np.count_nonzero(
                    (ref == 0) & (val == 0) & (np.signbit(ref) != np.signbit(val))))
            k = int(bad[0])
            sc.first_mismatch = {"step": k, "reference": repr(ref[k].item()),
                                 "got": repr(val[k].item()),
                                 "reference_bits": _hex_bits(ref[k]), "got_bits": _hex_bits(val[k]),
                                 "ulp": int(dist[k])}
            if step_labels is not None:
                sc.first_mismatch["where"] = step_labels(k)
        cmp.signals.append(sc)
    return cmp


def step_labeler(vectors: VectorSet):
    """step -> 'sequence label, step i of n' for messages."""
    starts = vectors.starts()

    def label(k: int) -> str:
        s = int(np.searchsorted(starts, k, side="right") - 1)
        name, length = vectors.sequences[s]
        return f"{name}, step {k - int(starts[s])} of {length}"
    return label
