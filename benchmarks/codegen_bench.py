"""Code generation benchmark, per model: generation time (trace, emit, whole model),
operation counts and generated lines, in one run.

    .venv/bin/python benchmarks/codegen_bench.py [--model NAME|all] [--repeat 3]

Operations are those of the emitted step (the manifest's counts: arithmetic,
comparisons, selects, logic, helper calls), beside CasADi's own count of the traced
Function's instructions and operations. The time of a step of each model's C, of
CasADi's C and of the Python reference is `benchmarks/verify_bench.py`'s, measured
side by side in one run there.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

from dynogen import registry
from dynogen.codegen import emit, generate, trace
from dynogen.config import load_config


def _best(fn, repeat: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="all", help="registered model or all (default)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per timing (best is reported)")
    args = ap.parse_args()
    try:
        models = registry.select(args.model)
    except registry.UnknownModel as exc:
        print(exc, file=sys.stderr)
        return 2
    cfg = load_config()

    total_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        result = generate.generate(cfg, models)
        total_times.append(time.perf_counter() - t0)
    entries = result.manifest["models"]

    print("dynogen code generation benchmark")
    print(f"  generate(): {len(models)} model(s), all precisions: best {min(total_times):.3f} s, "
          f"median {statistics.median(total_times):.3f} s ({args.repeat} runs)")
    head = (f"  {'model':14s}{'prec':>5s}{'trace s':>9s}{'emit s':>8s}{'CasADi instr':>14s}"
            f"{'CasADi ops':>12s}{'C ops':>7s}{'selects':>9s}{'lines .c':>10s}")
    print(head)
    for model in models:
        entry = entries[model.name]
        for p in generate.precisions_of(model, ("f64", "f32")):
            t_trace, tm = _best(lambda: trace.trace_model(model, cfg, p), args.repeat)
            t_emit, _ = _best(lambda: emit.emit_function(tm.step, p), args.repeat)
            info = entry["functions"][f"{model.c_prefix}_step_{p}"]
            lines = result.manifest["lines"][f"{model.c_prefix}_{p}.c"]
            print(f"  {model.name:14s}{p:>5s}{t_trace:>9.3f}{t_emit:>8.3f}"
                  f"{info['casadi_instructions']:>14d}{info['casadi_operations']:>12d}"
                  f"{info['operations']:>7d}{info['operation_counts'].get('select', 0):>9d}"
                  f"{lines:>10d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
