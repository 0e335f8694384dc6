"""`dynogen verify`: back-to-back verification of a model's generated C against its reference."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "prove the generated C equal to the Python reference, bit for bit"

DESCRIPTION = """\
Generate a registered model's C from its reference model (default: {default};
--model all: every model; `dynogen models` lists them) or take it from
--c-dir, build it with cffi (-std=c99 -ffp-contract=off -fno-fast-math
-fno-math-errno; gcc and clang at -O0, -O2, -O3), and compare it with the Python
reference:
  open loop    every output and state element of every step of the model's vector
               set, by ULP distance (f64 against the float reference, f32 against
               the float32 reference: 0 ULP each), for every compiler and level;
               input-fault behaviour; decision coverage (every select of the
               generated step taken both ways); ASan + UBSan run;
  closed loop  speed controllers only: the three scenarios with the C in the loop:
               f64 traces identical to the run with the Python reference, f32
               meeting every target the f64 run meets.
Writes verify.json and report.md (one section per model, with PNG figures) into
--out, whole or not at all, and prints the report's path.

exit status: 0 equivalent; 1 not equivalent (the report says where) or the C could
not be built; 2 bad configuration, unknown model or usage."""


def register(subparsers) -> None:
    from .. import registry

    p = subparsers.add_parser("verify", help=HELP, description=DESCRIPTION.format(default=registry.DEFAULT),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", metavar="NAME", default=None,
                   help=f"registered model to verify, or 'all' (default: {registry.DEFAULT}; "
                        "see `dynogen models`)")
    p.add_argument("--config", metavar="FILE", type=Path, default=None,
                   help="bench configuration TOML, only what differs from the shipped "
                        "bench.toml (default: the shipped bench.toml)")
    from .configuration import add_set_argument
    add_set_argument(p)
    p.add_argument("--precision", choices=("f64", "f32", "all"), default="all",
                   help="which variant to verify (default: all)")
    p.add_argument("--c-dir", metavar="DIR", type=Path, default=None,
                   help="verify the C in DIR (the model's files as written by dynogen codegen; "
                        "dynogen_math.* from DIR, its parent or c_src/) instead of generating it")
    p.add_argument("--quick", action="store_true",
                   help="a quarter of the vector set and the first seconds of each scenario "
                        "instead of the full lengths; sanitizers with gcc only")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes for the closed-loop runs (default: number of CPUs, at most 6)")
    p.add_argument("--strict-coverage", action="store_true",
                   help="also fail on selects proved infeasible (dead code in the generated C)")
    p.add_argument("--out", metavar="DIR", type=Path, required=True,
                   help="output folder for verify.json, report.md and the figures (replaced when complete)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from .. import registry
    from . import configuration
    from ..verify import cbuild
    from ..verify.report import write_report
    from ..verify.suite import Progress, verify
    from .output import staged_output

    try:
        models = registry.select(args.model or registry.DEFAULT)
    except registry.UnknownModel as exc:
        print(f"dynogen verify: {exc}", file=sys.stderr)
        return 2
    cfg = configuration.load(args)            # ConfigError -> exit 2 (cli.main)
    if args.jobs is not None and args.jobs < 1:
        print(f"dynogen verify: --jobs {args.jobs} must be at least 1", file=sys.stderr)
        return 2
    if args.c_dir is not None and not args.c_dir.is_dir():
        print(f"dynogen verify: --c-dir {args.c_dir} is not a folder", file=sys.stderr)
        return 2
    precisions = ("f64", "f32") if args.precision == "all" else (args.precision,)
    progress = Progress(True)
    try:
        with staged_output(args.out) as out:
            # the worker processes read the configuration from a file: the merged one
            merged = out / ".config.toml"
            merged.write_text(cfg.source_text, encoding="utf-8")
            result = verify(cfg, models, precisions, args.c_dir, args.quick, merged,
                            jobs=min(args.jobs, 6) if args.jobs else None,
                            strict_coverage=args.strict_coverage, progress=progress)
            merged.unlink()
            result.data["config"] = configuration.record(cfg, args)
            progress("writing verify.json, report.md and the figures")
            write_report(result, out)
    except cbuild.BuildError as exc:
        print(f"dynogen verify: the C could not be built or loaded:\n{exc}", file=sys.stderr)
        return 1
    except Exception as exc:       # the code generator's own errors (CodegenError, ...)
        from dynogen.codegen import emit
        if isinstance(exc, emit.CodegenError):
            print(f"dynogen verify: code generation failed: {exc}", file=sys.stderr)
            return 1
        raise
    failed = [k for k, ok in result.checks.items() if not ok]
    print(f"{'EQUIVALENT' if result.equivalent else 'NOT EQUIVALENT'}: "
          f"{len(result.checks) - len(failed)} of {len(result.checks)} checks passed"
          + (f"; failed: {', '.join(failed)}" if failed else ""))
    print(args.out / "report.md")
    return 0 if result.equivalent else 1
