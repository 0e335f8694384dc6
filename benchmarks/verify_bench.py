"""ns per step of every model: the generated C (f64, f32) in a C loop, CasADi's own C of
the same traced Function in a C loop, and the Python reference, in one run.

    python benchmarks/verify_bench.py [--model NAME|all] [--steps N] [--repeat R]
                                      [--toolchain "gcc -O2"] [--no-casadi]

The generated C runs `<prefix>_harness_bench_<p>` of the verification build
(dynogen.verify.cbuild, -std=c99 -ffp-contract=off -fno-fast-math -fno-math-errno): N
steps in one C call over the operating rows of the model's vector set (the steps whose inputs are all
valid, and enabled for a speed controller: no bad values), nothing recorded, so the
figure is the step itself plus filling the inputs from an array. CasADi's C
(casadi.CodeGenerator, casadi_real = the precision's type) runs the same rows in the
same kind of loop (templates/casadi_bench.c.j2), feeding its next state back, built
with the same compiler and flags (and -lm: CasADi's C calls libm). The Python reference
steps `model.step` over the same rows with FLOAT64 (plain floats) and FLOAT32
(numpy.float32 op by op). Best of R repetitions for each; all in this one process, so
the ratios compare like with like on this machine.
Aim (issue 4, for the speed controllers' step): the generated C <= 150 ns, and >= 50x
the Python reference; the other models' figures are printed without an aim.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from dynogen import registry
from dynogen.model import params_in
from dynogen.ops import float_ops
from dynogen.signals import flatten
from dynogen.verify import cbuild, ctext, faults
from dynogen.verify.testing import config, model_build, model_vectors, params_of

AIM_NS, AIM_RATIO = 150.0, 50.0


def operating_rows(model, vectors) -> np.ndarray:
    """The rows of the vector set whose inputs are all valid (and enabled), columns in
    the model's input order."""
    valid, enabled = faults.input_validity(model, vectors, "f64", params_of(model))
    cols = [vectors.names.index(s.name) for s in model.inputs]
    return vectors.data[valid & enabled][:, cols]


def c_ns_per_step(build, precision: str, rows: np.ndarray, steps: int, repeat: int) -> float:
    data = np.ascontiguousarray(rows, dtype=cbuild.REAL_NP[precision])
    fn = build.fn("harness_bench", precision)
    ptr = build.pointer(data)
    params = build.params_pointer(precision)
    fn(params, ptr, data.shape[0], min(steps, 10000))           # warm-up
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        fn(params, ptr, data.shape[0], steps)
        best = min(best, (time.perf_counter_ns() - t0) / steps)
    return best


def python_ns_per_step(model, precision: str, rows: np.ndarray, steps: int, repeat: int) -> float:
    ops = float_ops(precision)
    p = params_in(params_of(model), ops)
    conv = float if precision == "f64" else np.float32
    names = [s.name for s in model.inputs]
    data = [{n: conv(v) for n, v in zip(names, r)} for r in rows[:steps]]
    best = float("inf")
    with np.errstate(all="ignore"):
        for _ in range(repeat):
            state = model.initial_state(p, ops)
            t0 = time.perf_counter_ns()
            for inputs in data:
                state, _out = model.step(state, inputs, p, ops)
            best = min(best, (time.perf_counter_ns() - t0) / len(data))
    return best


class CasadiBench:
    """CasADi's own C of the model's traced step, in a C loop (cffi ABI mode)."""

    def __init__(self, model, precision: str, toolchain: cbuild.Toolchain, work: Path):
        import cffi
        from dynogen.codegen import compilers, trace

        fn = trace.trace_model(model, config(), precision).step.function
        real = ctext.REAL_CDEF[precision]
        src = compilers.casadi_codegen(fn, work, real)
        loop = work / f"{fn.name()}_bench.c"
        loop.write_text(ctext.render(
            "casadi_bench.c.j2", function=fn.name(), real=real,
            n_state=max(1, fn.nnz_in(0)), n_in=fn.nnz_in(1), n_out=max(1, fn.nnz_out(1)),
            n_w=max(1, fn.sz_w()), n_iw=max(1, fn.sz_iw()), n_arg=max(3, fn.sz_arg()),
            n_res=max(2, fn.sz_res())))
        lib = compilers.build_shared([src, loop], work / f"lib{fn.name()}_bench.so",
                                     flags=toolchain.flags, cc=toolchain.cc, extra=(), libs=("-lm",))
        self.ffi = cffi.FFI()
        self.ffi.cdef(f"{real} {fn.name()}_bench(const {real} *params, const {real} *state0, "
                      f"const {real} *inputs, uint32_t n_rows, uint32_t n_steps);")
        self.lib = self.ffi.dlopen(str(lib))
        self.fn = getattr(self.lib, f"{fn.name()}_bench")
        ops = float_ops(precision)
        iface = model.interface(params_of(model))
        p = params_in(params_of(model), ops)
        dt = cbuild.REAL_NP[precision]
        self.params = np.array(flatten(iface.params, p), dtype=dt)
        self.state0 = np.array(flatten(iface.state, model.initial_state(p, ops)), dtype=dt)
        self.real = real

    def ns_per_step(self, rows: np.ndarray, steps: int, repeat: int) -> float:
        data = np.ascontiguousarray(rows, dtype=self.params.dtype)
        buf = (lambda a: self.ffi.from_buffer(f"{self.real}[]", a))
        args = (buf(self.params), buf(self.state0), buf(data), data.shape[0])
        self.fn(*args, min(steps, 10000))
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter_ns()
            self.fn(*args, steps)
            best = min(best, (time.perf_counter_ns() - t0) / steps)
        return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="all", help="registered model or 'all' (default: all)")
    ap.add_argument("--steps", type=int, default=1_000_000, help="C steps per repetition")
    ap.add_argument("--python-steps", type=int, default=4000, help="Python steps per repetition")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--toolchain", default="gcc -O2", choices=[tc.name for tc in cbuild.MATRIX])
    ap.add_argument("--no-casadi", action="store_true", help="leave CasADi's C out")
    args = ap.parse_args()
    cc, opt = args.toolchain.split()
    toolchain = cbuild.Toolchain(cc, opt)
    models = registry.select(args.model)
    print(f"ns per step, best of {args.repeat}, operating rows of each model's vector set; C built "
          f"with {args.toolchain} {' '.join(cbuild.FP_FLAGS)}")
    print(f"{'model':<14} {'prec':<5} {'rows':>6} {'C':>8} {'CasADi C':>9} {'Python':>10} "
          f"{'Python/C':>9}   aim: C <= {AIM_NS:g} ns, Python/C >= {AIM_RATIO:g}x")
    ok = True
    with tempfile.TemporaryDirectory(prefix="dynogen-bench-") as tmp:
        for model in models:
            build = model_build(model, toolchain)
            rows = operating_rows(model, model_vectors(model))
            for precision in model.precisions:
                c_ns = c_ns_per_step(build, precision, rows, args.steps, args.repeat)
                cas = "-"
                if not args.no_casadi:
                    work = Path(tmp) / model.c_prefix / precision
                    work.mkdir(parents=True)
                    cas_ns = CasadiBench(model, precision, toolchain, work).ns_per_step(
                        rows, args.steps, args.repeat)
                    cas = f"{cas_ns:9.1f}"
                py_ns = python_ns_per_step(model, precision, rows,
                                           min(args.python_steps, rows.shape[0]), args.repeat)
                ratio = py_ns / c_ns
                verdict = "-"
                if model.role == "speed-controller":      # the aim is the controller step's
                    met = c_ns <= AIM_NS and ratio >= AIM_RATIO
                    ok &= met
                    verdict = "met" if met else "NOT met"
                print(f"{model.name:<14} {precision:<5} {rows.shape[0]:>6} {c_ns:8.1f} {cas:>9} "
                      f"{py_ns:10.0f} {ratio:8.0f}x   {verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
