"""`dynogen` command line: models, simulate, codegen, verify, pil.

Each subcommand lives in `dynogen.commands.<name>` with `register(subparsers)`;
a command returns its exit status. Configuration errors exit with status 2; SIGINT and
SIGTERM stop a command with 130 and 143 (`dynogen.commands.interrupts`).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .config import ConfigError
from .registry import RegistryError

COMMANDS = ("models", "simulate", "codegen", "verify", "pil", "sil", "fmu", "a2l", "campaign", "faults", "prove")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dynogen",
        description="Reference models, C code generator and back-to-back verification for the "
                    "dynamometer speed controllers (SNPI-RBF and others) of a DEP HIL test "
                    "bench. `dynogen models` lists the registered models.")
    parser.add_argument("--version", action="version", version=f"dynogen {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"dynogen.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .commands import interrupts
    try:
        with interrupts.handled():
            return _main(argv)
    except interrupts.Interrupted as exc:
        why = " (the process that started it ended)" if interrupts.orphaned() else ""
        print(f"dynogen: interrupted by {exc.name}{why}; unfinished output removed",
              file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("dynogen: interrupted", file=sys.stderr)
        return 130


def _main(argv: list[str] | None) -> int:
    try:
        parser = build_parser()
    except RegistryError as exc:
        print(f"dynogen: model registry: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except ConfigError as exc:
        print(f"dynogen: configuration error: {exc}", file=sys.stderr)
        return 2
    except RegistryError as exc:
        print(f"dynogen: model registry: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"dynogen: {exc}", file=sys.stderr)
        return 1
