"""ns per controller step: the generated C (f64, f32) in the C loop against the Python reference.

    python benchmarks/verify_bench.py [--steps N] [--repeat R] [--toolchain "gcc -O2"]

The C runs `dynogen_harness_bench_<p>` of the verification build (dynogen.verify.cbuild,
-std=c99 -ffp-contract=off -fno-fast-math): N steps in one C call over the operating
rows of the vector set (the closed-loop-like and random sequences, no bad values),
nothing recorded, so the figure is the step itself plus loading five inputs. The
Python reference steps `snpi_rbf.step` over the same rows with FLOAT64 (plain floats)
and FLOAT32 (numpy.float32 op by op). Best of R repetitions for each. Both run in
this one process, so the ratio compares like with like on this machine.
Aim (issue 4): C step <= 150 ns, ratio >= 50x.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from dynogen.controller.snpi_rbf import initial_state, params_in, step
from dynogen.ops import float_ops
from dynogen.verify import cbuild
from dynogen.verify.testing import config_and_params, generated_sources, interface
from dynogen.verify.vectors import generate_vectors

AIM_NS, AIM_RATIO = 150.0, 50.0


def operating_rows(vectors, names) -> np.ndarray:
    """The rows of the operating sequences, columns in `names` order."""
    keep = np.zeros(vectors.n_steps, dtype=bool)
    for start, (label, n) in zip(vectors.starts(), vectors.sequences):
        if label.startswith(("dlc", "split-mu", "drive-cycle", "load steps", "random")):
            keep[start:start + n] = True
    return vectors.data[keep][:, [vectors.names.index(n) for n in names]]


def c_ns_per_step(build, precision: str, rows: np.ndarray, steps: int, repeat: int) -> float:
    data = np.ascontiguousarray(rows, dtype=cbuild.REAL_NP[precision])
    fn = getattr(build.lib, f"dynogen_harness_bench_{precision}")
    ptr = build.pointer(precision, data)
    params = build.params_pointer(precision)
    fn(params, ptr, data.shape[0], min(steps, 10000))           # warm-up
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        fn(params, ptr, data.shape[0], steps)
        best = min(best, (time.perf_counter_ns() - t0) / steps)
    return best


def python_ns_per_step(precision: str, rows: np.ndarray, steps: int, repeat: int) -> float:
    _, params = config_and_params()
    ops = float_ops(precision)
    p = params_in(params, ops)
    conv = float if precision == "f64" else np.float32
    names = interface().input_names
    data = [{n: conv(v) for n, v in zip(names, r)} for r in rows[:steps]]
    best = float("inf")
    with np.errstate(all="ignore"):
        for _ in range(repeat):
            state = initial_state(p, ops)
            t0 = time.perf_counter_ns()
            for inputs in data:
                state, _out = step(state, inputs, p, ops)
            best = min(best, (time.perf_counter_ns() - t0) / len(data))
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="C steps per repetition")
    ap.add_argument("--python-steps", type=int, default=4000, help="Python steps per repetition")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--toolchain", default="gcc -O2", choices=[tc.name for tc in cbuild.MATRIX])
    args = ap.parse_args()
    cc, opt = args.toolchain.split()
    cfg, _ = config_and_params()
    build = cbuild.build(generated_sources(), cbuild.Toolchain(cc, opt), iface=interface())
    rows = operating_rows(generate_vectors(cfg), build.iface.input_names)
    print(f"controller step, {rows.shape[0]} operating rows of the vector set, best of {args.repeat}; "
          f"C built with {args.toolchain} -std=c99 -ffp-contract=off -fno-fast-math")
    print(f"{'precision':<10} {'C ns/step':>10} {'Python ns/step':>15} {'ratio':>9}   aim: C <= "
          f"{AIM_NS:g} ns, ratio >= {AIM_RATIO:g}x")
    ok = True
    for precision in ("f64", "f32"):
        c_ns = c_ns_per_step(build, precision, rows, args.steps, args.repeat)
        py_ns = python_ns_per_step(precision, rows, min(args.python_steps, rows.shape[0]), args.repeat)
        ratio = py_ns / c_ns
        met = c_ns <= AIM_NS and ratio >= AIM_RATIO
        ok &= met
        print(f"{precision:<10} {c_ns:10.1f} {py_ns:15.0f} {ratio:8.0f}x   {'met' if met else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
