"""Running the SIL executable: parameters in, trace and timing out, all in binary.

Takes the plan's instances with their SI parameters and a built executable; gives the
`Trace` of the run (the raw float64 rows the executable wrote, one per control sample,
columns in `scenarios.simulate.COLUMNS` order) and the executable's own timing
(sil.json: steps, simulated and loop wall seconds, real-time factor).

The executable also writes trace.csv (`csv_path`, or `write_csv` for any trace), with
the bytes of `scenarios.simulate.write_trace_csv` in a third of the time (C's "%.9g";
numpy's savetxt formats every value in Python).

Parameters are converted to each instance's precision exactly as the reference's
`ops.const` does (`model.params_in`), then written as float64 (exact for float32
values) in the plan's order; the C converts each to its struct field.
"""
from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ..model import params_in
from ..ops import float_ops
from ..scenarios.simulate import COLUMNS, Trace
from ..signals import flatten
from .harness import Plan

MODES = ("run", "profile", "realtime")
#: runs of the whole scenario `dynogen sil` asks for in "run" mode, at most (the
#: executable stops after 0.3 s of loop time): the loop time it reports is the fastest
#: (the executable's usage text), every run's rows the same bits
PASSES = 10


class RunError(RuntimeError):
    """The executable failed or wrote something unexpected."""


def params_vector(plan: Plan, params: dict[str, dict]) -> np.ndarray:
    """Every instance's parameters, flat, in the plan's order (float64)."""
    out = []
    for inst in plan.instances:
        values = flatten(inst.layout.iface.params, params_in(params[inst.name],
                                                             float_ops(inst.precision)))
        out.extend(float(v) for v in values)
    vec = np.array(out, dtype="<f8")
    if vec.size != plan.n_params:
        raise RunError(f"{vec.size} parameters for a plan of {plan.n_params}")
    return vec


def _csv(exe: Path, trace_bin: Path, csv_path: Path) -> float:
    """trace_bin -> csv_path by the executable; the seconds it took."""
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe), "csv", str(trace_bin), str(csv_path)], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise RunError(f"{exe} csv: exit {proc.returncode}\n{proc.stderr}")
    return time.perf_counter() - t0


def write_csv(exe: Path, trace: Trace, csv_path: Path) -> None:
    """trace.csv of any trace (columns in COLUMNS order) by the executable's writer."""
    with tempfile.TemporaryDirectory(prefix="dynogen-sil-") as tmp:
        rows = np.column_stack([np.asarray(trace[c], dtype="<f8") for c in COLUMNS])
        rows.tofile(Path(tmp) / "trace.bin")
        _csv(exe, Path(tmp) / "trace.bin", csv_path)


def run(exe: Path, plan: Plan, params: dict[str, dict], n_steps: int, ts: float,
        mode: str = "run", csv_path: Path | None = None, passes: int = 1) -> tuple[Trace, dict]:
    """(trace, timing) of n_steps samples of the executable; csv_path: trace.csv too;
    passes: runs of the scenario in "run" mode (the fastest one's loop time)."""
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} not in {MODES}")
    with tempfile.TemporaryDirectory(prefix="dynogen-sil-") as tmp:
        tmp = Path(tmp)
        params_vector(plan, params).tofile(tmp / "params.bin")
        cmd = [str(exe), str(tmp / "params.bin"), str(n_steps), float(ts).hex(),
               str(tmp / "trace.bin"), str(tmp / "sil.json"), mode]
        if mode == "run" and passes > 1:
            cmd.append(str(int(passes)))
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RunError(f"{' '.join(cmd)}\nexit {proc.returncode}\n{proc.stdout}{proc.stderr}")
        rows = np.fromfile(tmp / "trace.bin", dtype="<f8")
        timing = json.loads((tmp / "sil.json").read_text())
        if not timing.get("passes_identical", True):
            raise RunError(f"{exe}: the runs of the scenario gave different bits (the loop "
                           "must be deterministic)")
        if csv_path is not None and rows.size == n_steps * len(COLUMNS):
            timing["csv_wall_s"] = _csv(exe, tmp / "trace.bin", Path(csv_path))
    if rows.size != n_steps * len(COLUMNS):
        raise RunError(f"the executable wrote {rows.size} values, expected "
                       f"{n_steps} rows of {len(COLUMNS)}")
    rows = rows.reshape(n_steps, len(COLUMNS))
    timing["process_wall_s"] = wall
    return Trace({name: rows[:, i] for i, name in enumerate(COLUMNS)}), timing
