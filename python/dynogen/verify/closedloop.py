"""Closed-loop back-to-back: the scenarios with a speed-controller model's C in the loop.

Takes a model of role "speed-controller", its builds and the configuration; gives
per scenario the trace comparison and the metrics.

`CController` wraps one instance of the model's C (a cffi build, `cbuild`) in the
interface `scenarios.simulate` expects from a controller - `step(**signals) -> dict of
outputs`, taking the signals the model declares as inputs, the same as
`controller.ControllerRunner` - so the unchanged simulation loop (plant in Python)
runs with C in it: one instance per side, state in the C instance struct, inputs
converted to the precision by C's own conversion (double -> float rounds to nearest,
as numpy.float32 does in the f32 reference).

`compare_traces` compares two traces column by column, bit for bit (NaN equal only
to the same NaN bits, -0.0 and +0.0 distinct), and reports the first differing
sample of each column with both values. For f64 the trace with C in the loop must
equal the trace with the model's Python reference in every column; for f32 the
closed-loop metrics must meet every target (`scenarios.metrics.targets_met`, the one
per-scenario target policy) that the f64 run meets (the SNPI-RBF meets all of the
paper's; a baseline may miss some in f64 and f32 alike), and a window of each scenario
is also compared bit for bit with the float32 Python reference in the loop.

`sil_runs` runs the same scenario in the SIL executable (`dynogen.sil`: every model's
generated C in one C loop, no Python): in f64 its trace must equal the Python run's
bit for bit, and with the f32 controller it must meet every target the f64 Python run
meets, as the f32 C in the Python loop must.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .cbuild import Build

from ..scenarios.metrics import (FIGURE_REASONS, FIRST_LAUNCH_END, TARGET_FIGURES,  # noqa: F401
                                 UNGATED, gated_targets_met, speed_error_after, targets_met)


class CController:
    """One C instance of a model with the `ControllerRunner.step` interface: it takes
    the signals it declares as inputs from those the plant offers."""

    def __init__(self, build: Build, precision: str, params: dict | None = None):
        ffi = build.ffi
        self.precision = precision
        self._ffi = ffi
        self._params = build.new_params(precision, params) if params is not None \
            else build.params_pointer(precision)
        self._s = ffi.new(f"{build.ctype('', precision)} *")
        self._in = ffi.new(f"{build.ctype('in', precision)} *")
        self._out = ffi.new(f"{build.ctype('out', precision)} *")
        self._step = build.fn("step", precision)
        self._reset = build.fn("reset", precision)
        self._names = build.layout.output_names
        self._inputs = build.layout.input_names
        build.fn("init", precision)(self._s, self._params)

    def reset(self) -> None:
        self._reset(self._s)

    def step(self, enable=1.0, **signals) -> dict:
        i = self._in
        signals["enable"] = enable
        for name in self._inputs:
            setattr(i, name, signals[name])
        self._step(self._s, i, self._out)
        o = self._out
        return {name: getattr(o, name) for name in self._names}

    def state_bytes(self) -> bytes:
        return bytes(self._ffi.buffer(self._s))


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def compare_traces(reference: dict, got: dict) -> dict:
    """Column-by-column bit comparison of two traces (reference first)."""
    columns = {}
    problems = []
    if set(reference) != set(got):
        problems.append("the traces have different columns")
    for name in reference:
        if name not in got:
            continue
        a, b = np.asarray(reference[name]), np.asarray(got[name])
        if a.shape != b.shape:
            problems.append(f"{name}: {b.shape[0]} samples, reference {a.shape[0]}")
            continue
        diff = np.nonzero(_bits(a) != _bits(b))[0]
        entry = {"samples": int(a.size), "mismatches": int(diff.size)}
        if diff.size:
            k = int(diff[0])
            entry["first_mismatch"] = {"sample": k, "reference": repr(float(a[k])),
                                       "got": repr(float(b[k])),
                                       "reference_bits": f"0x{int(_bits(a)[k]):016x}",
                                       "got_bits": f"0x{int(_bits(b)[k]):016x}"}
        columns[name] = entry
    bad = {k: v for k, v in columns.items() if v["mismatches"]}
    first = None
    if bad:
        name = min(bad, key=lambda k: bad[k]["first_mismatch"]["sample"])
        first = {"column": name, **bad[name]["first_mismatch"]}
    return {"identical": not problems and not bad, "columns_compared": len(columns),
            "samples": int(next(iter(columns.values()))["samples"]) if columns else 0,
            "mismatching_columns": sorted(bad), "first_mismatch": first, "problems": problems}


def run_scenario(name: str, cfg, make_controller, duration: float | None = None,
                 progress: bool = False):
    """(trace, metrics, seconds) of one scenario with controllers from make_controller."""
    from ..scenarios.definitions import build_scenario
    from ..scenarios.metrics import compute_metrics
    from ..scenarios.simulate import simulate

    scenario = build_scenario(name, cfg)
    t0 = time.perf_counter()
    trace = simulate(scenario, cfg, make_controller, duration=duration, progress=progress)
    seconds = time.perf_counter() - t0
    metrics = compute_metrics(trace, cfg.controller.sample_time, name)
    return trace, metrics, seconds


#: points of each plotted trace column kept by `reduce_run`
PLOT_POINTS = 4000
#: the trace columns of the report's closed-loop figures
PLOT_COLUMNS = ("t", "omega_ref_l", "omega_dm_l", "T_cmd_l", "T_shaft_l", "T_theory_l", "T_model_l")


def trace_digest(trace: dict) -> dict:
    """Per column the sha256 of its bits (float64, NaN and -0.0 as they are), and the
    number of samples: what a bit-for-bit comparison needs of a trace that is not kept."""
    import hashlib
    return {"samples": int(len(trace["t"])),
            "columns": {k: hashlib.sha256(_bits(v).tobytes()).hexdigest() for k, v in trace.items()}}


def plot_columns(trace: dict, points: int = PLOT_POINTS) -> dict:
    """Decimated columns of a trace for the report's figures."""
    n = len(trace["t"])
    idx = np.unique(np.linspace(0, n - 1, min(n, points)).astype(np.int64))
    return {c: np.asarray(trace[c])[idx].tolist() for c in PLOT_COLUMNS if c in trace}


def reduce_run(run: dict) -> dict:
    """A run (`python_run`, one precision of `c_runs`) with its trace replaced by its
    digest and its plotted columns, so whole traces need not travel between processes."""
    if "trace" in run:
        tr = run.pop("trace")
        run["digest"] = trace_digest(tr)
        run["plot"] = plot_columns(tr)
    return run


def compare_digests(reference: dict, got: dict) -> dict:
    """`compare_traces` from two digests: which columns differ (the first differing
    sample needs the traces themselves: `first_mismatch` is None)."""
    problems = []
    a, b = reference["columns"], got["columns"]
    if set(a) != set(b):
        problems.append("the traces have different columns")
    if reference["samples"] != got["samples"]:
        problems.append(f"{got['samples']} samples, reference {reference['samples']}")
    bad = sorted(k for k in a if k in b and a[k] != b[k])
    return {"identical": not problems and not bad, "columns_compared": len(set(a) & set(b)),
            "samples": reference["samples"], "mismatching_columns": bad, "first_mismatch": None,
            "problems": problems, "compared": "sha256 of every column's bits"}


def _compare(reference: dict, got: dict) -> dict:
    if "trace" in reference and "trace" in got:
        return compare_traces(reference["trace"], got["trace"])
    ref_d = reference.get("digest") or trace_digest(reference["trace"])
    got_d = got.get("digest") or trace_digest(got["trace"])
    return compare_digests(ref_d, got_d)


def _plot(run: dict) -> dict:
    return run["plot"] if "plot" in run else run["trace"]


@dataclass
class ScenarioResult:
    scenario: str
    duration: float
    f64: dict = field(default_factory=dict)
    f32: dict = field(default_factory=dict)
    traces: dict = field(default_factory=dict, repr=False)    # for plots

    def as_dict(self) -> dict:
        return {"duration_s": self.duration, "f64": self.f64, "f32": self.f32}


def scenario_duration(name: str, cfg, quick: bool) -> float:
    from ..scenarios.definitions import build_scenario
    full = build_scenario(name, cfg).duration
    return min(full, QUICK_SECONDS[name]) if quick else full


#: simulated seconds per scenario in quick mode
QUICK_SECONDS = {"dlc": 4.0, "split-mu": 3.0, "drive-cycle": 3.0}
#: window compared bit for bit against the float32 Python reference in the loop
F32_WINDOW_SECONDS = 1.0


def c_runs(model, name: str, cfg, builds: dict[str, Build], precisions, duration: float,
           f32_window: float = F32_WINDOW_SECONDS, progress=None, reduce: bool = False) -> dict:
    """The model's C in the loop: f64 trace; f32 metrics, targets and the window
    compared with the model's float32 Python reference in the loop. reduce: each trace
    replaced by its digest and plotted columns as soon as it is done with
    (`reduce_run`), so no two whole traces are held at once."""
    keep = reduce_run if reduce else (lambda run: run)
    from ..controller import ControllerRunner
    from ..ops import FLOAT32

    def say(msg):
        if progress:
            progress(msg)

    show = progress is not None
    out: dict = {}
    if "f64" in precisions:
        b = builds["f64"]
        say(f"{model.name}: closed loop {name} ({duration:g} s), f64 C in the loop")
        tr, m, sec = run_scenario(name, cfg, lambda side: CController(b, "f64"), duration, show)
        out["f64"] = keep({"trace": tr, "metrics": m, "seconds": sec})
        del tr
    if "f32" in precisions:
        b = builds["f32"]
        say(f"{model.name}: closed loop {name} ({duration:g} s), f32 C in the loop")
        tr, m, sec = run_scenario(name, cfg, lambda side: CController(b, "f32"), duration, show)
        window = min(duration, f32_window)
        say(f"{model.name}: closed loop {name} (first {window:g} s), f32 Python reference in the loop")
        tr_w, _m, _s = run_scenario(name, cfg, lambda side: ControllerRunner(model, cfg, FLOAT32),
                                    window, False)
        n = len(tr_w["t"])
        cmp = compare_traces(tr_w, {k: v[:n] for k, v in tr.items()})
        out["f32"] = keep({"trace": tr, "metrics": m, "seconds": sec,
                           "window": dict(cmp, seconds=window)})
    return out


def sil_runs(model, name: str, cfg, precisions, duration: float, progress=None) -> dict:
    """The scenario in the SIL executable, per precision of the controller: its trace's
    digest and plotted columns, metrics, the loop's timing."""
    from ..scenarios.definitions import build_scenario
    from ..scenarios.metrics import compute_metrics
    from ..sil.loop import run_sil

    out: dict = {}
    for p in precisions:
        if progress:
            progress(f"{model.name}: {name} ({duration:g} s) in the SIL executable, {p} controller")
        t0 = time.perf_counter()
        trace, facts = run_sil(build_scenario(name, cfg), model, cfg, p, duration)
        seconds = time.perf_counter() - t0
        metrics = compute_metrics(trace, cfg.controller.sample_time, name)
        out[p] = reduce_run({"trace": dict(trace), "metrics": metrics, "seconds": seconds,
                             "realtime_factor": facts["realtime_factor"]})
    return out


def sil_findings(name: str, sil: dict, py: dict | None) -> dict:
    """The SIL runs of a scenario against the Python run: f64 bit for bit, f32 the
    targets the f64 Python run meets."""
    out: dict = {}
    t64 = targets_met(name, py["metrics"]) if py is not None else None
    if "f64" in sil and py is not None:
        out["f64"] = {"comparison": _compare(py, sil["f64"]),
                      "seconds": round(sil["f64"]["seconds"], 2),
                      "realtime_factor": sil["f64"]["realtime_factor"]}
    if "f32" in sil:
        m = sil["f32"]["metrics"]
        targets = targets_met(name, m)
        met = same_targets(targets, t64) if t64 is not None else gated_targets_met(targets)
        out["f32"] = {"targets_met": bool(met and m["finite"]), "metrics": _brief(m),
                      "seconds": round(sil["f32"]["seconds"], 2)}
    return out


def python_run(model, name: str, cfg, duration: float, progress=None) -> dict:
    """The model's f64 Python reference in the loop."""
    from ..controller import ControllerRunner

    if progress:
        progress(f"{model.name}: closed loop {name} ({duration:g} s), Python reference in the loop")
    tr, m, sec = run_scenario(name, cfg, lambda side: ControllerRunner(model, cfg), duration,
                              progress is not None)
    return {"trace": tr, "metrics": m, "seconds": sec}


def same_targets(targets32: dict, targets64: dict) -> bool:
    """The f32 run meets every gated target the f64 (Python) run meets."""
    return all(t["met"] for key, t in targets32.items()
               if t["gated"] and targets64.get(key, {}).get("met"))


def combine(name: str, duration: float, c: dict, py: dict | None) -> ScenarioResult:
    """The scenario's findings from the C runs and the Python run (f64); runs may carry
    their whole trace or, reduced (`reduce_run`), its digest and plotted columns."""
    res = ScenarioResult(name, duration)
    t64 = targets_met(name, py["metrics"]) if py is not None else None
    if "f64" in c:
        if py is None:
            raise ValueError("the f64 comparison needs the Python run")
        cmp = _compare(py, c["f64"])
        res.f64 = {"comparison": cmp, "seconds_c": round(c["f64"]["seconds"], 2),
                   "seconds_python": round(py["seconds"], 2),
                   "metrics": _brief(c["f64"]["metrics"]),
                   "targets": targets_met(name, c["f64"]["metrics"])}
        res.traces["f64_c"], res.traces["f64_py"] = _plot(c["f64"]), _plot(py)
    if "f32" in c:
        m = c["f32"]["metrics"]
        targets = targets_met(name, m)
        met = same_targets(targets, t64) if t64 is not None else gated_targets_met(targets)
        res.f32 = {"metrics": _brief(m), "targets": targets,
                   "targets_met": bool(met and m["finite"]),
                   "paper_targets_met": gated_targets_met(targets),
                   "targets_met_by_f64": sorted(k for k, t in (t64 or {}).items()
                                                if t["gated"] and t["met"]),
                   "seconds_c": round(c["f32"]["seconds"], 2),
                   "window_vs_float32_reference": c["f32"]["window"]}
        res.traces["f32_c"] = _plot(c["f32"])
        if py is not None and "f64_py" not in res.traces:
            res.traces["f64_py"] = _plot(py)
    return res


def run_closed_loop(model, name: str, cfg, builds: dict[str, Build], precisions, duration: float,
                    f32_window: float = F32_WINDOW_SECONDS, progress=None) -> ScenarioResult:
    """One scenario, sequentially: f64 C vs the Python reference (bit for bit), f32 C
    metrics against the targets the f64 run meets."""
    c = c_runs(model, name, cfg, builds, precisions, duration, f32_window, progress)
    py = python_run(model, name, cfg, duration, progress)
    return combine(name, duration, c, py)


def _brief(m: dict) -> dict:
    keys = ("max_lateral_deviation_m", "speed_error_max_pct", "speed_error_rms_pct",
            "load_error_rms_nm", "load_error_max_nm", "load_error_vs_model_rms_nm",
            "load_ripple_pp_nm", "work_error_pct", "work_error_vs_model_pct",
            "speed_error_max_pct_after_first_launch", "finite", "duration_s")
    return {k: m[k] for k in keys if k in m}
