"""Code generation benchmark: generation time, operation counts, generated lines, and
ns per controller step of the emitted C against CasADi's own generated C for the same
traced Function, side by side in one C timing program.

    .venv/bin/python benchmarks/codegen_bench.py [--steps 200000] [--repeat 7]

Both C variants are compiled with the same compiler and flags (-O2 -std=c99
-ffp-contract=off -fno-fast-math), run the same closed loop (the controller against a
pure inertia, 2 kHz), and are timed with clock_gettime(CLOCK_MONOTONIC), interleaved,
best of --repeat runs. The program also checks that both end in the same plant state.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dynogen.codegen import compilers, emit, generate, trace
from dynogen.config import load_config
from dynogen.controller import snpi_rbf
from dynogen.signals import flatten
from dynogen.ops import float_ops

MAIN = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "dynogen_ctrl_f64.h"
#include "dynogen_ctrl_f32.h"

int dynogen_step_f64(const double **arg, double **res, long long *iw, double *w, int mem);
int dynogen_step_f32(const float **arg, float **res, long long *iw, float *w, int mem);

%(tables)s

#define NREF 4096
static double ref64[NREF], dref64[NREF];
static float ref32[NREF], dref32[NREF];

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static double ours_f64(long n, double *end)
{
    static dynogen_ctrl_f64_t S;
    dynogen_ctrl_in_f64_t in;
    dynogen_ctrl_out_f64_t out;
    double omega = 0.0, t0, t1;
    long k;
    dynogen_ctrl_init_f64(&S, &dynogen_ctrl_default_params_f64);
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        in.omega_ref = ref64[k & (NREF - 1)];
        in.domega_ref = dref64[k & (NREF - 1)];
        in.omega_meas = omega;
        in.fx_max = 3000.0;
        in.enable = 1.0;
        dynogen_ctrl_step_f64(&S, &in, &out);
        omega = omega + 0.0005 * out.torque_cmd / 0.084;
    }
    t1 = now_ns();
    *end = omega;
    return (t1 - t0) / (double)n;
}

static double casadi_f64(long n, double *end)
{
    static double x[2][NX], iw_dummy[1];
    static long long iw[SZ_IW64 + 1];
    static double w[SZ_W64 + 1];
    double u[5], y[NY], omega = 0.0, t0, t1;
    const double *arg[SZ_ARG64 + 3];
    double *res[SZ_RES64 + 2];
    long k;
    int cur = 0, i;
    (void)iw_dummy;
    for (i = 0; i < NX; i++) x[0][i] = X0_F64[i];
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        u[0] = ref64[k & (NREF - 1)];
        u[1] = dref64[k & (NREF - 1)];
        u[2] = omega;
        u[3] = 3000.0;
        u[4] = 1.0;
        arg[0] = x[cur]; arg[1] = u; arg[2] = P_F64;
        res[0] = x[1 - cur]; res[1] = y;
        dynogen_step_f64(arg, res, iw, w, 0);
        cur = 1 - cur;
        omega = omega + 0.0005 * y[0] / 0.084;
    }
    t1 = now_ns();
    *end = omega;
    return (t1 - t0) / (double)n;
}

static double ours_f32(long n, double *end)
{
    static dynogen_ctrl_f32_t S;
    dynogen_ctrl_in_f32_t in;
    dynogen_ctrl_out_f32_t out;
    float omega = 0.0f;
    double t0, t1;
    long k;
    dynogen_ctrl_init_f32(&S, &dynogen_ctrl_default_params_f32);
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        in.omega_ref = ref32[k & (NREF - 1)];
        in.domega_ref = dref32[k & (NREF - 1)];
        in.omega_meas = omega;
        in.fx_max = 3000.0f;
        in.enable = 1.0f;
        dynogen_ctrl_step_f32(&S, &in, &out);
        omega = omega + 0.0005f * out.torque_cmd / 0.084f;
    }
    t1 = now_ns();
    *end = (double)omega;
    return (t1 - t0) / (double)n;
}

static double casadi_f32(long n, double *end)
{
    static float x[2][NX];
    static long long iw[SZ_IW32 + 1];
    static float w[SZ_W32 + 1];
    float u[5], y[NY], omega = 0.0f;
    double t0, t1;
    const float *arg[SZ_ARG32 + 3];
    float *res[SZ_RES32 + 2];
    long k;
    int cur = 0, i;
    for (i = 0; i < NX; i++) x[0][i] = X0_F32[i];
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        u[0] = ref32[k & (NREF - 1)];
        u[1] = dref32[k & (NREF - 1)];
        u[2] = omega;
        u[3] = 3000.0f;
        u[4] = 1.0f;
        arg[0] = x[cur]; arg[1] = u; arg[2] = P_F32;
        res[0] = x[1 - cur]; res[1] = y;
        dynogen_step_f32(arg, res, iw, w, 0);
        cur = 1 - cur;
        omega = omega + 0.0005f * y[0] / 0.084f;
    }
    t1 = now_ns();
    *end = (double)omega;
    return (t1 - t0) / (double)n;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 200000;
    int rep = argc > 2 ? atoi(argv[2]) : 7, r, i;
    double best[4] = {1e30, 1e30, 1e30, 1e30}, end[4], t;
    for (i = 0; i < NREF; i++) {
        double s = 2.0 * 3.141592653589793 * (double)i / (double)NREF;
        ref64[i] = 60.0 * sin(s) + 10.0 * sin(7.0 * s);
        dref64[i] = 60.0 * cos(s) * 2.0 * 3.141592653589793 / (NREF * 0.0005);
        ref32[i] = (float)ref64[i];
        dref32[i] = (float)dref64[i];
    }
    for (r = 0; r < rep; r++) {
        t = ours_f64(n, &end[0]);   if (t < best[0]) best[0] = t;
        t = casadi_f64(n, &end[1]); if (t < best[1]) best[1] = t;
        t = ours_f32(n, &end[2]);   if (t < best[2]) best[2] = t;
        t = casadi_f32(n, &end[3]); if (t < best[3]) best[3] = t;
    }
    printf("%%.3f %%.3f %%.3f %%.3f %%.17g %%.17g %%.9g %%.9g\n", best[0], best[1], best[2], best[3],
           end[0], end[1], end[2], end[3]);
    return 0;
}
"""


def _c_array(name: str, ctype: str, values, precision: str) -> str:
    lits = ", ".join(emit.c_literal(float(v), precision) for v in values)
    return f"static const {ctype} {name}[] = {{ {lits} }};"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200000, help="steps per timing run")
    ap.add_argument("--repeat", type=int, default=7, help="timing runs (best is reported)")
    ap.add_argument("--cc", default="gcc", help="C compiler (gcc or clang)")
    args = ap.parse_args()

    cfg = load_config()
    m, n = cfg.controller.rbf_nodes, cfg.controller.rbf_inputs
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        result = generate.generate(cfg)
        times.append(time.perf_counter() - t0)
    per_precision = {}
    for p in ("f64", "f32"):
        t0 = time.perf_counter()
        tc = trace.trace_controller(cfg, p)
        t1 = time.perf_counter()
        emit.emit_function(tc.step, p)
        per_precision[p] = (t1 - t0, time.perf_counter() - t1, tc)
    man = result.manifest

    with tempfile.TemporaryDirectory(prefix="dynogen-bench-") as tmp:
        tmp = Path(tmp)
        gen = tmp / "gen"
        generate.write_files(result.files, gen)
        params = snpi_rbf.params_from_config(cfg)
        tables, defs, objs = [], [], []
        cas_lines = {}
        for p, ctype in (("f64", "double"), ("f32", "float")):
            ops = float_ops(p)
            pp = snpi_rbf.params_in(params, ops)
            tc = per_precision[p][2]
            fn = tc.step.function
            tables.append(_c_array(f"P_{p.upper()}", ctype, flatten(tc.params, pp), p))
            tables.append(_c_array(f"X0_{p.upper()}", ctype,
                                   flatten(tc.state, snpi_rbf.initial_state(pp, ops)), p))
            sfx = p[1:]
            defs += [f"-DSZ_IW{sfx}={fn.sz_iw()}", f"-DSZ_W{sfx}={fn.sz_w()}",
                     f"-DSZ_ARG{sfx}={fn.sz_arg()}", f"-DSZ_RES{sfx}={fn.sz_res()}"]
            src = compilers.casadi_codegen(fn, tmp / "casadi", ctype)
            cas_lines[p] = src.read_text().count("\n")
            obj = tmp / f"casadi_{p}.o"
            subprocess.run([args.cc, *compilers.STD_FLAGS, *compilers.FP_FLAGS, "-O2", "-c", str(src),
                            "-o", str(obj)], check=True)
            objs.append(obj)
        nx = sum(s.size for s in per_precision["f64"][2].state)
        ny = sum(s.size for s in per_precision["f64"][2].outputs)
        main_c = tmp / "bench_main.c"
        main_c.write_text(MAIN % {"tables": "\n".join(tables)})
        ours = compilers.controller_sources(("f64", "f32"), gen)
        for src in ours:
            obj = tmp / f"ours_{src.stem}.o"
            subprocess.run([args.cc, *compilers.BASE_FLAGS, "-O2", *compilers.include_flags(gen), "-c",
                            str(src), "-o", str(obj)], check=True)
            objs.append(obj)
        exe = tmp / "bench"
        subprocess.run([args.cc, "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L", f"-DNX={nx}",
                        f"-DNY={ny}", *defs, *compilers.include_flags(gen), str(main_c),
                        *map(str, objs), "-lm", "-o", str(exe)], check=True)
        out = subprocess.run([str(exe), str(args.steps), str(args.repeat)], check=True,
                             capture_output=True, text=True).stdout.split()
    ns = [float(v) for v in out[:4]]
    ends = out[4:]

    print("dynogen code generation benchmark")
    print(f"  generate(): all files, both precisions: best {min(times):.3f} s, "
          f"median {statistics.median(times):.3f} s (3 runs)")
    for p in ("f64", "f32"):
        tt, te, _ = per_precision[p]
        print(f"  {p}: trace {tt:.3f} s, emit step {te:.3f} s")
    print()
    print(f"  {'':26s}{'f64':>12s}{'f32':>12s}")
    rows = [
        ("CasADi SX instructions", [man["functions"][f"dynogen_ctrl_step_{p}"]["casadi_instructions"] for p in ("f64", "f32")]),
        ("CasADi SX operations", [man["functions"][f"dynogen_ctrl_step_{p}"]["casadi_operations"] for p in ("f64", "f32")]),
        ("emitted C operations", [man["functions"][f"dynogen_ctrl_step_{p}"]["operations"] for p in ("f64", "f32")]),
        ("  of which selects", [man["functions"][f"dynogen_ctrl_step_{p}"]["operation_counts"].get("select", 0) for p in ("f64", "f32")]),
        ("lines dynogen_ctrl_*.c", [man["lines"][f"dynogen_ctrl_{p}.c"] for p in ("f64", "f32")]),
        ("lines dynogen_ctrl_*.h", [man["lines"][f"dynogen_ctrl_{p}.h"] for p in ("f64", "f32")]),
        ("lines dynogen_ctrl_params_*.c", [man["lines"][f"dynogen_ctrl_params_{p}.c"] for p in ("f64", "f32")]),
        ("lines CasADi's C", [cas_lines["f64"], cas_lines["f32"]]),
    ]
    for label, vals in rows:
        print(f"  {label:26s}{vals[0]:>12}{vals[1]:>12}")
    print()
    print(f"  ns per step ({args.cc} -O2, {args.steps} steps, best of {args.repeat}):")
    print(f"  {'':26s}{'f64':>12s}{'f32':>12s}")
    print(f"  {'emitted C (dynogen)':26s}{ns[0]:>12.1f}{ns[2]:>12.1f}")
    print(f"  {'CasADi generated C':26s}{ns[1]:>12.1f}{ns[3]:>12.1f}")
    print(f"  {'CasADi / dynogen':26s}{ns[1] / ns[0]:>12.2f}{ns[3] / ns[2]:>12.2f}")
    same = ends[0] == ends[1] and ends[2] == ends[3]
    print(f"  closed loop end state equal (ours vs CasADi): {'yes' if same else 'NO'} "
          f"(f64 {ends[0]}, f32 {ends[2]})")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
