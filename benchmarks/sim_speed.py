"""Simulated seconds per wall-clock second of each scenario (model in the loop).

    python benchmarks/sim_speed.py [--seconds 5]

Runs the first --seconds of each scenario with each controller and prints the ratio
(> 1: faster than real time). Figures are ratios within one run, so they compare
scenarios and controllers on the same machine, not machines.
"""
from __future__ import annotations

import argparse
import time

from dynogen.config import load_config
from dynogen import registry
from dynogen.controller import ControllerRunner
from dynogen.scenarios.definitions import SCENARIOS, build_scenario
from dynogen.scenarios.simulate import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    cfg = load_config()
    print(f"{'scenario':<12} {'controller':<10} {'sim s':>6} {'wall s':>7} {'sim s / wall s':>15}")
    for name in SCENARIOS:
        scenario = build_scenario(name, cfg)
        for ctrl in [m.name for m in registry.speed_controllers()]:
            start = time.perf_counter()
            simulate(scenario, cfg, lambda side: ControllerRunner(ctrl, cfg), duration=args.seconds)
            wall = time.perf_counter() - start
            print(f"{name:<12} {ctrl:<10} {args.seconds:6.1f} {wall:7.2f} {args.seconds / wall:15.3f}")


if __name__ == "__main__":
    main()
