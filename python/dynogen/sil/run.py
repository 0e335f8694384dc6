"""Running the SIL executable: parameters in, trace and timing out, all in binary.

Takes the plan's instances with their SI parameters and a built executable; gives the
`Trace` of the run (the raw float64 rows the executable wrote, one per control sample,
columns in `scenarios.simulate.COLUMNS` order) and the executable's own timing
(sil.json: steps, simulated and loop wall seconds, real-time factor).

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


def run(exe: Path, plan: Plan, params: dict[str, dict], n_steps: int, ts: float,
        mode: str = "run") -> tuple[Trace, dict]:
    """(trace, timing) of n_steps samples of the executable."""
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} not in {MODES}")
    with tempfile.TemporaryDirectory(prefix="dynogen-sil-") as tmp:
        tmp = Path(tmp)
        params_vector(plan, params).tofile(tmp / "params.bin")
        cmd = [str(exe), str(tmp / "params.bin"), str(n_steps), float(ts).hex(),
               str(tmp / "trace.bin"), str(tmp / "sil.json"), mode]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RunError(f"{' '.join(cmd)}\nexit {proc.returncode}\n{proc.stdout}{proc.stderr}")
        rows = np.fromfile(tmp / "trace.bin", dtype="<f8")
        timing = json.loads((tmp / "sil.json").read_text())
    if rows.size != n_steps * len(COLUMNS):
        raise RunError(f"the executable wrote {rows.size} values, expected "
                       f"{n_steps} rows of {len(COLUMNS)}")
    rows = rows.reshape(n_steps, len(COLUMNS))
    timing["process_wall_s"] = wall
    return Trace({name: rows[:, i] for i, name in enumerate(COLUMNS)}), timing
