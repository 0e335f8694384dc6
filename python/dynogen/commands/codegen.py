"""`dynogen codegen`: generate the controller's MISRA-style C from the reference model."""
from __future__ import annotations

import argparse
import sys

HELP = "generate a model's C code (f64/f32) and manifest.json"

DESCRIPTION = """\
Trace a registered model's step (default: the SNPI-RBF controller; `dynogen models`
lists them) with CasADi and write MISRA-style C99 for it: per model and precision a
header (instance, parameter, state, input and output structs, status bits, API),
the init/reset/step source and a file of default parameters taken from the bench
configuration, all named by the model's C prefix, plus manifest.json (generator
version, per model the hashes of its source and parameters and its operation counts,
and the sha256 of every file). The same inputs give byte-identical files. The files
are written to a temporary folder inside DIR and moved into place only when all are
complete; on any error nothing is written. Generated files of any registered model
or precision not generated this time (left by an earlier run) are removed
afterwards, so DIR holds exactly what manifest.json lists.

exit status: 0 success, 1 output folder not writable or code generation failed,
2 bad configuration or usage."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("codegen", help=HELP, description=DESCRIPTION,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", metavar="NAME", default=None,
                        help="registered model to generate, or 'all' (default: snpi-rbf; "
                             "see `dynogen models`)")
    parser.add_argument("--config", metavar="FILE", default=None,
                        help="bench configuration TOML, only what differs from the shipped "
                             "bench.toml (default: the shipped bench.toml)")
    from .configuration import add_set_argument
    add_set_argument(parser)
    parser.add_argument("--precision", choices=("f64", "f32", "all"), default="all",
                        help="which variant to generate: f64 (float64_t), f32 (float32_t) "
                             "or all (both; default)")
    parser.add_argument("--out", metavar="DIR", required=True,
                        help="output folder (created if missing; existing files of the "
                             "same names are replaced, stale generated files removed)")
    parser.set_defaults(run=run)


def run(args) -> int:
    from dynogen import registry
    from dynogen.codegen import emit, generate
    from . import configuration, interrupts

    try:
        models = registry.select(args.model or registry.DEFAULT)
    except registry.UnknownModel as exc:
        print(f"dynogen codegen: {exc}", file=sys.stderr)
        return 2
    cfg = configuration.load(args)          # ConfigError -> exit 2 (cli.main)
    precisions = generate.PRECISION_CHOICES[args.precision]
    try:
        result = generate.generate(cfg, models, precisions)
        with interrupts.deferred():         # all files renamed into place, or none
            written = generate.write_files(result.files, args.out)
    except generate.OutputError as exc:
        print(f"dynogen codegen: {exc}; nothing written", file=sys.stderr)
        return 1
    except emit.CodegenError as exc:
        print(f"dynogen codegen: code generation failed: {exc}; nothing written", file=sys.stderr)
        return 1
    try:
        removed = generate.remove_stale(args.out, result.files, registry.models())
    except generate.OutputError as exc:
        print(f"dynogen codegen: {exc}", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    for path in removed:
        print(f"removed {path} (stale: not of this generation)")
    for name, entry in result.manifest["models"].items():
        steps = ", ".join(f"{fn} {info['operations']} operations"
                          for fn, info in entry["functions"].items() if "_step_" in fn)
        print(f"  {name}: {steps} ({result.model_seconds[name]:.2f} s)")
    print(f"dynogen codegen: {len(written)} files in {args.out} ({result.seconds:.2f} s)")
    return 0
