"""Adversarial long run of the SNPI-RBF speed controllers: hostile but valid inputs.

    python benchmarks/adversarial_run.py [--model snpi-rbf] [--examples 60]
        [--steps 20000] [--reference-every 1] [--reference-steps 2000] [--out FILE.json]

For each model (default: snpi-rbf and snpi-rbf-ff) a hypothesis search
(`dynogen.verify.adversarial`) draws --examples sequences of --steps samples each; every
sequence runs through the generated C in f64 and in f32 (one harness call each), and the
first --reference-steps samples of every --reference-every-th sequence through the
Python reference of the same precision, compared with the C bit for bit. Then
`hypothesis.find` looks for the simplest sequence that fires the state-health reset.
Writes a JSON of the statistics (steps per side and precision, worst state magnitudes
per group, resets, failures) and prints a summary; exits 1 when a property failed.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from dynogen import registry
from dynogen.config import load_config
from dynogen.verify import adversarial, cbuild
from dynogen.verify.layout import Layout
from dynogen.verify.sources import generate_sources

MODELS = ("snpi-rbf", "snpi-rbf-ff")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", choices=MODELS,
                        help="model to run (repeatable; default: both)")
    parser.add_argument("--examples", type=int, default=60, help="sequences per model")
    parser.add_argument("--steps", type=int, default=20000, help="samples per sequence")
    parser.add_argument("--reference-every", type=int, default=1,
                        help="the Python reference runs on every n-th sequence (0: never)")
    parser.add_argument("--reference-steps", type=int, default=2000,
                        help="samples of each such sequence the Python reference runs")
    parser.add_argument("--find-examples", type=int, default=100,
                        help="examples of the search for a sequence that fires the reset")
    parser.add_argument("--out", type=Path, default=Path("adversarial.json"))
    args = parser.parse_args(argv)
    if args.examples < 1 or args.steps < 2:
        parser.error("--examples must be >= 1 and --steps >= 2")
    cfg = load_config()
    models = [registry.get(m) for m in (args.model or MODELS)]
    tmp = Path(tempfile.mkdtemp(prefix="dynogen-adversarial-"))
    try:
        sources = generate_sources(cfg, models, ("f64", "f32"), tmp / "generated")
        return _run(args, cfg, models, sources)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _run(args, cfg, models, sources) -> int:
    report = {"config": "shipped bench.toml", "examples_per_model": args.examples,
              "steps_per_example": args.steps, "reference_every": args.reference_every,
              "reference_steps": args.reference_steps, "models": {}}
    ok = True
    for model in models:
        params = model.params_from_config(cfg)
        build = cbuild.build(model, sources, precisions=("f64", "f32"),
                             layout=Layout.of(model, params))
        builds = {"f64": build, "f32": build}
        t0 = time.monotonic()
        camp = adversarial.run_campaign(
            model, builds, params, args.examples, args.steps,
            reference_every=args.reference_every, reference_steps=args.reference_steps,
            progress=lambda msg: print("  " + msg, file=sys.stderr, flush=True))
        entry = camp.as_dict()
        print(f"{model.name}: search {time.monotonic() - t0:.0f} s; finding a reset ...",
              file=sys.stderr, flush=True)
        t1 = time.monotonic()
        seq = adversarial.first_reset(model, build, params, min(args.steps, 4000),
                                      max_examples=args.find_examples)
        entry["first_reset"] = (adversarial.describe(seq) if seq is not None else
                                f"none found in {args.find_examples} examples of "
                                f"{min(args.steps, 4000)} samples")
        entry["first_reset_seconds"] = round(time.monotonic() - t1, 1)
        entry["passed"] = camp.passed
        ok = ok and camp.passed
        report["models"][model.name] = entry
        for p in ("f64", "f32"):
            c, py = camp.c[p], camp.python[p]
            print(f"{model.name} {p}: C {c.steps} steps, Python {py.steps} steps, "
                  f"resets C {c.resets} in {c.reset_runs} sequences, "
                  f"non-finite state steps {c.nonfinite_state_steps + py.nonfinite_state_steps}, "
                  f"torque out of limits {c.torque_out_of_limits + py.torque_out_of_limits}, "
                  f"out of band {c.torque_out_of_band + py.torque_out_of_band}, "
                  f"runs not bit-identical {camp.reference_mismatches[p]}; "
                  f"worst share of a bound {c.worst_share:.3g} ({c.worst_share_group})")
        print(f"{model.name}: worst |element| per group (C, f64): "
              + ", ".join(f"{g} {v:.4g}" for g, v in camp.c['f64'].worst_abs.items()))
    args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", "utf-8")
    print(f"wrote {args.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
