"""`dynogen fmu`: a model's generated C as an FMI Co-Simulation FMU."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import registry
from . import configuration


def register(sub) -> None:
    p = sub.add_parser(
        "fmu", help="build a Co-Simulation FMU (FMI 2.0 or 3.0) of a model's generated C",
        description="Build an FMI Co-Simulation FMU of a registered model: its generated C, "
                    "an FMI wrapper from templates, modelDescription.xml from the model's "
                    "signal declarations (names, units, descriptions, start values from the "
                    "configuration) and a binary for this platform compiled with gcc "
                    "-ffp-contract=off against the FMI headers fmpy ships. One "
                    "communication step is one sample ts: the outputs at t(k+1) are the "
                    "step of the inputs set at t(k). FMI 3 has Float32 variables for f32; "
                    "FMI 2 is f64 only.")
    p.add_argument("--model", default=registry.DEFAULT,
                   help=f"registered model (default: {registry.DEFAULT}; `dynogen models` "
                        "lists them)")
    p.add_argument("--fmi", default="3", choices=("2", "3"), help="FMI version (default: 3)")
    p.add_argument("--precision", default="f64", choices=("f64", "f32"),
                   help="the model's C precision (default: f64; f32 needs --fmi 3)")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML, only what differs from the shipped "
                        "bench.toml (default: the shipped bench.toml)")
    configuration.add_set_argument(p)
    p.add_argument("--sources-only", action="store_true",
                   help="no binary: the importer compiles the sources (e.g. `fmpy compile`)")
    p.add_argument("--out", type=Path, required=True,
                   help="the .fmu file to write (replaced when complete)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..fmu import FmuError, ToolMissing, build_fmu

    def err(msg: str) -> None:
        print(f"dynogen fmu: {msg}", file=sys.stderr)

    try:
        model = registry.get(args.model)
    except registry.UnknownModel as exc:
        err(str(exc))
        return 2
    if args.fmi == "2" and args.precision != "f64":
        err("FMI 2.0 has no single-precision real type: --fmi 2 needs --precision f64 "
            "(use --fmi 3 for f32)")
        return 2
    if args.precision not in model.precisions:
        err(f"{model.name} is generated in {', '.join(model.precisions)} only, "
            f"not {args.precision}")
        return 2
    if args.out.suffix != ".fmu":
        err(f"--out {args.out}: the file name must end in .fmu")
        return 2
    if args.out.is_dir():
        err(f"--out {args.out} is a folder")
        return 2
    cfg = configuration.load(args)
    print(f"fmu: {model.name} ({args.precision}, FMI {args.fmi}) ...", file=sys.stderr,
          flush=True)
    try:
        built = build_fmu(model, cfg, args.precision, args.fmi, args.out,
                          binary=not args.sources_only,
                          progress=lambda m: print(f"  {m}", file=sys.stderr, flush=True))
    except ToolMissing as exc:
        err(str(exc))
        return 1
    except FmuError as exc:
        err(str(exc))
        return 1
    print(f"fmu: {built.path}: FMI {built.fmi}, {built.precision}, {built.variables} "
          f"variables, {built.size_bytes} bytes (binary {built.binary_bytes} bytes), built "
          f"in {built.seconds['total_s']:.2f} s")
    return 0
