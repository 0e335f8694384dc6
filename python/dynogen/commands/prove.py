"""`dynogen prove`: Frama-C Eva over the generated steps (proof of no run-time error)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HELP = "prove the generated steps free of run-time errors with Frama-C Eva"

DESCRIPTION = """\
Run Frama-C's Eva (Debian package frama-c-base) over the generated step of each
model (default: all registered models) in each precision it is generated in. Each
step is analysed from every finite state, with the inputs its input guard accepts
and, one input at a time, with what it rejects (finite out of range, NaN, +Inf, -Inf)
while the others take any value. Counted: alarms of undefined behaviour (invalid
memory access, uninitialised read, integer overflow, shift, float-to-integer
conversion, downcast), and the places where a NaN may be produced, before and after
the arguments of c_src/EVA_ALARMS.md. Writes DIR/prove.json, DIR/prove.md and, per
model and precision, every harness with Eva's log, whole or not at all.

exit status: 0 no undefined-behaviour alarm and every NaN alarm argued, 1 an alarm
remains, an analysis did not complete or frama-c is missing, 2 bad usage or
configuration."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("prove", help=HELP, description=DESCRIPTION,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", metavar="NAME", default="all",
                        help="registered model, or all (default)")
    parser.add_argument("--precision", choices=("f64", "f32", "all"), default="all",
                        help="f64, f32 or all (default; a model is proven in the "
                             "precisions it is generated in)")
    parser.add_argument("--config", metavar="FILE", default=None,
                        help="bench configuration TOML of the generated C (default: the "
                             "shipped bench.toml): the input ranges")
    from .configuration import add_set_argument
    add_set_argument(parser)
    parser.add_argument("--c-dir", metavar="DIR", default=None,
                        help="folder of the generated C (default: the committed c_src/generated)")
    parser.add_argument("--arguments", metavar="FILE", default=None,
                        help="arguments of the NaN alarms (default: c_src/EVA_ALARMS.md)")
    parser.add_argument("--out", metavar="DIR", required=True, help="output folder")
    parser.set_defaults(run=run)


def run(args) -> int:
    from dynogen import registry
    from . import configuration
    from dynogen.verify import eva, eva_arguments, prove, prove_report
    from dynogen.verify.sources import C_SRC, SourcesMissing, find_sources

    from .output import OutputError, staged_output

    try:
        models = registry.select(args.model)
    except registry.UnknownModel as exc:
        print(f"dynogen prove: {exc}", file=sys.stderr)
        return 2
    cfg = configuration.load(args)           # ConfigError -> exit 2 (cli.main)
    precisions = ("f64", "f32") if args.precision == "all" else (args.precision,)
    if args.c_dir is not None and not Path(args.c_dir).is_dir():
        print(f"dynogen prove: --c-dir {args.c_dir} is not a folder", file=sys.stderr)
        return 2
    arguments_path = Path(args.arguments) if args.arguments else C_SRC / "EVA_ALARMS.md"
    if args.arguments and not arguments_path.is_file():
        print(f"dynogen prove: --arguments {args.arguments}: no such file", file=sys.stderr)
        return 2
    try:
        arguments = eva_arguments.load(arguments_path)
    except eva_arguments.ArgumentsError as exc:
        print(f"dynogen prove: {arguments_path}: {exc}", file=sys.stderr)
        return 2
    try:
        version = eva.version()
    except eva.ToolMissing as exc:
        print(f"dynogen prove: {exc}", file=sys.stderr)
        return 1
    sources = find_sources(args.c_dir)
    start = time.perf_counter()
    try:
        with staged_output(Path(args.out)) as staging:
            proofs = prove.prove(models, precisions, cfg, sources, staging, arguments,
                                 progress=lambda line: print(line, flush=True))
            doc = prove_report.document(proofs, version, time.perf_counter() - start,
                                        arguments_path.name)
            doc["config"] = configuration.record(cfg, args)
            (staging / "prove.json").write_text(json.dumps(doc, indent=2) + "\n", "utf-8")
            (staging / "prove.md").write_text(prove_report.markdown(doc), "utf-8")
    except SourcesMissing as exc:
        print(f"dynogen prove: {exc}", file=sys.stderr)
        return 2
    except eva.EvaFailed as exc:
        print(f"dynogen prove: {exc}; nothing written", file=sys.stderr)
        return 1
    except OutputError as exc:
        print(f"dynogen prove: {exc}", file=sys.stderr)
        return 1
    for r in doc["models"]:
        print(f"  {r['model']} {r['precision']}: {r['ub_alarms']} UB alarm(s), NaN alarms "
              f"{r['nan_alarms_raw']} raw, {r['nan_alarms_after']} after ({r['seconds']:.1f} s)")
    print(f"dynogen prove: {doc['ub_alarms']} UB alarm(s), {doc['nan_alarms_after']} NaN "
          f"alarm(s) not argued, {doc['seconds']:.1f} s; report {Path(args.out) / 'prove.md'}")
    ok = doc["completed"] and doc["ub_alarms"] == 0 and doc["nan_alarms_after"] == 0
    return 0 if ok else 1
