"""`dynogen faults`: the fault-injection campaign in the SIL loop."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .. import registry
from ..faults import campaign, catalogue
from . import configuration
from .output import staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "faults", help="inject faults into the SIL bench loop and measure the supervisor",
        description="Run every fault of the catalogue (encoder dropout, frozen, glitch and "
                    "noise; stale, NaN and jumping references; F_x,max faults; DM torque "
                    "steps; dyno torque loss; enable toggling; lost samples) at three times "
                    "in each scenario, in the SIL executable of the bench loop with the fault "
                    "injectors in place, plus one run without a fault per scenario. Writes "
                    "faults.json (every case: detected, latency, peak dyno torque, speed "
                    "error and shaft torque until safe, the criterion and whether it is met) "
                    "and faults.md (the table per fault). Exit 0 when every case meets its "
                    "criterion, 1 when one does not.")
    controllers = tuple(m.name for m in registry.speed_controllers())
    p.add_argument("--controller", default=registry.DEFAULT, choices=controllers,
                   help=f"dyno speed controller (default: {registry.DEFAULT})")
    p.add_argument("--precision", default="f64", choices=("f64", "f32"),
                   help="the controller's precision (default f64; the plant and the "
                        "supervisor run in f64 in the loop)")
    p.add_argument("--scenario", action="append", choices=tuple(catalogue.TIMES), default=None,
                   help="a scenario to inject in (repeatable; default: all three)")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML, only what differs from the shipped bench.toml")
    configuration.add_set_argument(p)
    p.add_argument("--workers", type=int, default=2, help="cases run at once (default 2)")
    p.add_argument("--pil", action="store_true",
                   help="also play a subset of the faults through the generated supervisor on "
                        "the Cortex-M7 (f64) and the Cortex-M4F (f32) under QEMU, and compare "
                        "its detections with the loop's (needs gcc-arm-none-eabi, newlib and "
                        "qemu-system-arm)")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    cfg = configuration.load(args)
    record = configuration.record(cfg, args)
    if args.workers < 1:
        print(f"dynogen faults: --workers {args.workers} must be at least 1", file=sys.stderr)
        return 2
    model = registry.get(args.controller)
    if args.precision not in model.precisions:
        print(f"dynogen faults: {model.name} is not generated in {args.precision}", file=sys.stderr)
        return 2
    scenarios = tuple(dict.fromkeys(args.scenario or catalogue.TIMES))
    started = time.monotonic()

    def progress(msg: str) -> None:
        print(f"  [{time.monotonic() - started:6.1f} s] {msg}", file=sys.stderr, flush=True)

    from ..verify.pil import PilError
    try:
        with staged_output(args.out) as out:
            result = campaign.run_campaign(cfg, model, args.precision, scenarios, args.workers, progress)
            text = campaign.markdown(result)
            if args.pil:
                from ..faults import pil
                from ..verify.pil import check_tools
                check_tools()                  # ToolMissing names the Debian packages
                result["pil"] = pil.run_subset(cfg, out, args.controller, progress)
                text += pil.markdown(result["pil"])
            result["config"] = record
            result["wall_s"] = time.monotonic() - started
            (out / "faults.json").write_text(json.dumps(result, indent=1, allow_nan=False) + "\n")
            (out / "faults.md").write_text(text)
    except PilError as exc:
        print(f"dynogen faults: PIL: {exc}; nothing written", file=sys.stderr)
        return 1
    print(text, end="")
    s = result["summary"]
    ok = s["passed"] == s["cases"] and s["tolerated_passed"] == s["tolerated"] and s["nominal_passed"]
    if "pil" in result:
        ok = ok and all(t["same_results"] for t in result["pil"]["targets"].values())
    print(f"dynogen faults: {s['passed']} of {s['cases']} cases met their criteria "
          f"({s['detected']} detected) in {result['wall_s']:.1f} s; results in {args.out}",
          file=sys.stderr)
    return 0 if ok else 1
