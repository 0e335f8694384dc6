"""`dynogen simulate`: model-in-the-loop run of a scenario with a dyno controller."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import registry
from ..controller import ControllerRunner
from ..scenarios.definitions import SCENARIOS, build_scenario
from ..scenarios.metrics import compare_controllers_text, compute_metrics
from ..scenarios.plots import plot_trace
from ..scenarios.simulate import simulate
from .. import mdf
from . import configuration
from .output import staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="run a scenario closed loop (model in the loop)",
        description="Run one of the paper's test conditions with the DVRRT model, the bench "
                    "model and a dyno speed controller; write trace.csv (SI units, one row per "
                    "control sample), metrics.json and PNG figures into --out. With "
                    "--controller all, every registered speed controller runs in turn, each into its own "
                    "sub-folder, and comparison.md holds the side-by-side table.")
    p.add_argument("--scenario", required=True, choices=SCENARIOS,
                   help="dlc: ISO 3888-1 double lane change at 20 km/h; split-mu: lane change on "
                        "a bisectional road (left mu 0.4 -> 0.03 for x in 40-80 m); drive-cycle: "
                        "ECE-15 with lane changes from 28 to 55 s")
    controllers = tuple(m.name for m in registry.speed_controllers())
    p.add_argument("--controller", default=registry.DEFAULT, choices=controllers + ("all",),
                   help=f"dyno speed controller: a registered model of the speed-controller "
                        f"role (default: {registry.DEFAULT}; all: {', '.join(controllers)})")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML, only what differs from the shipped "
                        "bench.toml (default: the shipped bench.toml)")
    configuration.add_set_argument(p)
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default: the scenario's full length)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    mdf.add_format_argument(p)
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    cfg = configuration.load(args)
    config_record = configuration.record(cfg, args)
    if args.duration is not None and not args.duration > 0.0:
        print(f"dynogen simulate: --duration {args.duration} must be positive", file=sys.stderr)
        return 2
    missing = mdf.check_format(args.format)
    if missing:
        print(f"dynogen simulate: --format {args.format}: {missing}", file=sys.stderr)
        return 1
    scenario = build_scenario(args.scenario, cfg)
    names = [m.name for m in registry.speed_controllers()] if args.controller == "all" \
        else [args.controller]
    results = {}
    with staged_output(args.out) as out:
        for name in names:
            folder = out / name if len(names) > 1 else out
            folder.mkdir(parents=True, exist_ok=True)
            print(f"simulating {scenario.name} with {name} ...", file=sys.stderr, flush=True)
            trace = simulate(scenario, cfg, lambda side: ControllerRunner(name, cfg),
                             duration=args.duration, progress=True)
            metrics = compute_metrics(trace, cfg.controller.sample_time, scenario.name)
            metrics.update({"scenario": scenario.name, "controller": name})
            mdf.write_traces(trace, folder, args.format, name,
                             title=f"dynogen simulate, {scenario.name}, {name}")
            (folder / "metrics.json").write_text(
                json.dumps({**metrics, "config": config_record}, indent=2) + "\n")
            if not args.no_plots:
                plot_trace(trace, folder, f"{scenario.name}, {name}")
            results[name] = metrics
        table = compare_controllers_text(scenario.name, results)
        if len(names) > 1:
            (out / "comparison.md").write_text(table)
    print(table)
    print(f"results written to {args.out}")
    return 0
