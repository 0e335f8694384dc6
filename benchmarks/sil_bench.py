"""SIL against simulate: simulated seconds per wall second, and where the C loop's time goes.

    python benchmarks/sil_bench.py [--controller snpi-rbf] [--sim-seconds 2] [--repeat 3]

Per scenario, the whole scenario in the SIL executable (`dynogen.sil`: the loop's own
clock, the best of --repeat runs, and the whole `run_sil` call including the process and
the binary trace) against the first --sim-seconds of `dynogen simulate`'s loop (Python
reference models; its rate does not depend on the length). Then the DLC with the sides
stepped one by one (`--no-pairs`) against the vector pairs, and one DLC run in the
executable's profile mode: ns per step of each instance or pair (each call timed with
CLOCK_MONOTONIC, so each figure includes one clock read, about 20-30 ns). Figures are
ratios within one run on one machine; no load control.
"""
from __future__ import annotations

import argparse
import time

from dynogen import registry
from dynogen.config import load_config
from dynogen.controller import ControllerRunner
from dynogen.scenarios.definitions import SCENARIOS, build_scenario
from dynogen.scenarios.simulate import simulate
from dynogen.sil.loop import run_sil


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default=registry.DEFAULT)
    parser.add_argument("--sim-seconds", type=float, default=2.0,
                        help="simulated seconds of the simulate run per scenario")
    parser.add_argument("--repeat", type=int, default=3, help="SIL runs per scenario (best kept)")
    args = parser.parse_args()
    cfg = load_config()
    ctrl = args.controller
    print(f"controller {ctrl}; SIL: whole scenario, best of {args.repeat}; "
          f"simulate: first {args.sim_seconds:g} s")
    print(f"{'scenario':<12} {'sim s':>6} {'SIL loop x RT':>14} {'ns/sample':>10} "
          f"{'SIL call x RT':>14} {'simulate x RT':>14} {'SIL/simulate':>13}")
    for name in SCENARIOS:
        scenario = build_scenario(name, cfg)
        run_sil(scenario, ctrl, cfg, duration=0.01)            # build (or reuse) outside the timing
        best = None
        call_best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            _trace, facts = run_sil(scenario, ctrl, cfg)
            call = time.perf_counter() - t0
            best = facts if best is None or facts["loop_wall_s"] < best["loop_wall_s"] else best
            call_best = call if call_best is None else min(call, call_best)
        t0 = time.perf_counter()
        simulate(scenario, cfg, lambda side: ControllerRunner(ctrl, cfg), duration=args.sim_seconds)
        sim_rate = args.sim_seconds / (time.perf_counter() - t0)
        sil_rate = best["realtime_factor"]
        print(f"{name:<12} {best['simulated_s']:6.1f} {sil_rate:14.0f} {best['ns_per_step']:10.0f} "
              f"{best['simulated_s'] / call_best:14.0f} {sim_rate:14.2f} {sil_rate / sim_rate:13.0f}")
    dlc = build_scenario("dlc", cfg)
    run_sil(dlc, ctrl, cfg, duration=0.01, pairs=False)
    ns = {True: [], False: []}
    for _ in range(args.repeat):            # interleaved, so both see the same load
        for pairs in (True, False):
            ns[pairs].append(run_sil(dlc, ctrl, cfg, pairs=pairs)[1]["ns_per_step"])
    print(f"\ndlc, best of {args.repeat}: sides as vector pairs {min(ns[True]):.0f} ns per sample, "
          f"one by one {min(ns[False]):.0f} ns ({min(ns[False]) / min(ns[True]):.2f}x)")
    per = None
    for _ in range(args.repeat):            # per instance the best of the runs
        _trace, facts = run_sil(build_scenario("dlc", cfg), ctrl, cfg, mode="profile")
        got = facts["ns_per_step_of"]
        per = got if per is None else {k: min(v, got[k]) for k, v in per.items()}
    total = sum(per.values())
    print(f"\nns per step of each instance (dlc, profile mode, best of {args.repeat}; sum {total:.0f} ns, "
          f"last run's whole loop {facts['ns_per_step']:.0f} ns per sample):")
    for inst, ns in per.items():
        print(f"  {inst:<8} {ns:8.0f} ns  {100.0 * ns / total:5.1f} %")
    _trace, plain = run_sil(build_scenario("dlc", cfg), ctrl, cfg)
    print(f"  plain run: loop {plain['ns_per_step']:.0f} ns per sample of wall time, "
          f"{1e9 * plain['loop_cpu_s'] / plain['steps']:.0f} ns of the loop's CPU time "
          f"(realtime_factor {plain['realtime_factor']:.0f}, on CPU time "
          f"{plain['realtime_factor_cpu']:.0f}); writing the trace file after the loop "
          f"{1e9 * plain['io_wall_s'] / plain['steps']:.0f} ns per sample")


if __name__ == "__main__":
    main()
