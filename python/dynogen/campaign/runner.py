"""One case, one SIL run: the case's configuration, the executable, the row.

Takes the campaign, a case index and the campaign's executable of the case's controller
(`executable.Executable` fields and the shipped bytes); gives the row:
case, scenario, controller, precision, the varied values, the kept metrics, pass or fail
per criterion and overall, `error` (the message when the case's configuration is
refused or the run fails; such a case fails), the trace's sha256 (the columns in
`scenarios.simulate.COLUMNS` order, float64 little-endian, column after column), the
run time and where it ran. The same function runs on a Dask worker and in
`dynogen campaign rerun`, so a re-run takes the same path to the same bits.
"""
from __future__ import annotations

import hashlib
import math
import os
import socket
import time

import numpy as np

from ..scenarios.metrics import compute_metrics
from ..scenarios.simulate import COLUMNS
from ..sil import build as sil_build
from ..sil import run as sil_run
from . import cases, executable

#: fields of a row that differ from run to run (not part of the campaign's table)
VOLATILE = ("run_s", "loop_s", "worker", "built_on_worker")
FINITE = "finite trace"


def trace_sha256(trace) -> str:
    h = hashlib.sha256()
    for c in COLUMNS:
        h.update(np.ascontiguousarray(trace[c], dtype="<f8").tobytes())
    return h.hexdigest()


def criteria_of(camp, scenario: str, metrics: dict) -> dict[str, bool]:
    out = {FINITE: bool(metrics.get("finite", False))}
    if camp.paper_targets:
        for key, t in metrics["targets"].items():
            if t["gated"]:
                out[f"paper: {t['figure']} <= {t['target']:g}"] = bool(t["met"])
    for c in camp.criteria:
        out[c.text()] = c.passed(metrics[c.metric])
    return out


def _clean(v):
    return float(v) if isinstance(v, (float, np.floating)) else v


def run_case(camp, index: int, exe_path: str, exe_sha: str, harness_sha: str,
             exe_data: bytes | None = None, build_each: bool = False, keep_trace: bool = False):
    """The row of case `index` (and, with keep_trace, (row, trace, full metrics, config text))."""
    t0 = time.perf_counter()
    cs = cases.case(camp, index)
    row = {"case": index, "scenario": cs.scenario, "controller": cs.controller,
           "precision": camp.precision, "values": dict(cs.values)}
    trace = metrics = text = None
    try:
        cfg = cases.case_config(camp, cs)
        text = cfg.source_text
        model, scenario, params, plan = executable.plan_of(camp, cs.controller, cfg, cs.scenario)
        built_here = build_each or executable.harness_sha(plan) != harness_sha
        if built_here:           # a shape changed (or the C depends on a varied value)
            exe = str(sil_build.build(plan, cfg).exe)
        else:
            exe = executable.local_executable(exe_path, exe_sha, exe_data)
        ts = cfg.controller.sample_time
        duration = camp.duration if camp.duration is not None else scenario.duration
        trace, timing = sil_run.run(exe, plan, params, int(round(duration / ts)), ts)
        with np.errstate(all="ignore"):
            metrics = compute_metrics(trace, ts, cs.scenario)
        row["metrics"] = {m: _clean(metrics[m]) for m in camp.metrics}
        row["criteria"] = criteria_of(camp, cs.scenario, metrics)
        row["pass"] = all(row["criteria"].values())
        row["error"] = None
        row["trace_sha256"] = trace_sha256(trace)
        row["loop_s"] = float(timing.get("loop_wall_s", math.nan))
        row["built_on_worker"] = built_here
    except (ValueError, ArithmeticError, sil_build.BuildError, sil_run.RunError) as exc:
        # ConfigError and PlanError are ValueErrors: the case's own failure, a row
        row.update(metrics={m: None for m in camp.metrics}, criteria={}, error=str(exc)[:2000],
                   trace_sha256=None, loop_s=None, built_on_worker=False)
        row["pass"] = False
    row["run_s"] = time.perf_counter() - t0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    if keep_trace:
        return row, trace, metrics, text
    return row


def run_cases(camp, indices, exe_path: str, exe_sha: str, harness_sha: str,
              exe_data: bytes | None = None, build_each: bool = False) -> list[dict]:
    """The rows of several cases of one controller (one Dask task)."""
    return [run_case(camp, i, exe_path, exe_sha, harness_sha, exe_data, build_each)
            for i in indices]


def table_view(row: dict) -> dict:
    """The row without its volatile fields (what two runs of a campaign must agree on)."""
    return {k: v for k, v in row.items() if k not in VOLATILE}
