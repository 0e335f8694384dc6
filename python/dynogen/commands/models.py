"""`dynogen models`: the registered models and their signal tables."""
from __future__ import annotations

import argparse
import json
import sys

HELP = "list the registered models and their signals (name, shape, unit, doc)"

DESCRIPTION = """\
List every registered model (dynogen.registry): its name, C prefix, role and
precisions, then its inputs, outputs, state and parameters with shape, unit and
description, for the shapes of the bench configuration. Models added with the
environment variable DYNOGEN_MODELS="package.module:ATTR,..." are listed too.

exit status: 0 success, 2 unknown model or bad configuration."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("models", help=HELP, description=DESCRIPTION,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", metavar="NAME", default="all",
                        help="one registered model, or all (default)")
    parser.add_argument("--config", metavar="FILE", default=None,
                        help="bench configuration TOML, only what differs from the shipped "
                             "bench.toml (default: the shipped bench.toml)")
    from .configuration import add_set_argument
    add_set_argument(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(run=run)


def _shape(sig) -> str:
    return "x".join(str(n) for n in sig.shape) if sig.shape else "1"


def _rows(signals) -> list[dict]:
    return [{"name": s.name, "shape": list(s.shape), "unit": s.unit, "type": s.ctype,
             "doc": s.doc} for s in signals]


def describe(model, cfg) -> dict:
    iface = model.interface(model.params_from_config(cfg))
    return {"name": model.name, "c_prefix": model.c_prefix, "role": model.role,
            "precisions": list(model.precisions), "doc": model.doc,
            "inputs": _rows(iface.inputs), "outputs": _rows(iface.outputs),
            "state": _rows(iface.state), "params": _rows(iface.params)}


def _table(title: str, signals) -> list[str]:
    lines = [f"  {title}:"]
    width = max(len(s.name) for s in signals)
    for s in signals:
        unit = s.unit + (" (uint32)" if s.ctype == "uint32" else "")
        lines.append(f"    {s.name.ljust(width)}  {_shape(s):>5}  {unit:<14} {s.doc}".rstrip())
    return lines


def run(args) -> int:
    from dynogen import registry
    from .configuration import load

    try:
        models = registry.select(args.model)
    except registry.UnknownModel as exc:
        print(f"dynogen models: {exc}", file=sys.stderr)
        return 2
    cfg = load(args)
    if args.json:
        print(json.dumps([describe(m, cfg) for m in models], indent=2))
        return 0
    for i, model in enumerate(models):
        iface = model.interface(model.params_from_config(cfg))
        if i:
            print()
        print(f"{model.name}  (C prefix {model.c_prefix}, {model.role}, "
              f"{'/'.join(model.precisions)})")
        print(f"  {model.doc}")
        for title, sigs in (("inputs", iface.inputs), ("outputs", iface.outputs),
                            ("state", iface.state), ("parameters", iface.params)):
            print("\n".join(_table(title, sigs)))
    return 0
