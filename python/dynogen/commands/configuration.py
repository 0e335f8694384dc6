"""The bench configuration of a command: `--config FILE` and `--set SECTION.KEY=VALUE`,
and the record of it each command writes with its results.

`add_set_argument(parser)` beside a command's `--config`; `load(args)` gives the
validated configuration (the file layered over the shipped bench.toml, then the
overrides in order; `ConfigError` -> exit 2 in `dynogen.cli`); `record(cfg, args)` is
what the command's JSON (metrics.json, sil.json, verify.json, pil.json) says of it:
{file, set, sha256, toml}, the merged configuration's text and its sha256, so a run can
be repeated from its results alone (`toml` saved as a file and given to `--config`)
and its configuration named by one hash (the same hash as codegen's
manifest.json `config_sha256`).
"""
from __future__ import annotations

import argparse
import hashlib

from ..config import BenchConfig, load_config
from ..config.layers import OVERRIDE_FORM


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar=OVERRIDE_FORM,
                        dest="set",
                        help="override one configuration value, in the unit of the shipped "
                             "bench.toml, after --config (repeatable), e.g. --set "
                             "controller.kp_max=40")


def load(args: argparse.Namespace) -> BenchConfig:
    return load_config(getattr(args, "config", None), getattr(args, "set", None) or ())


def sha256(cfg: BenchConfig) -> str:
    return hashlib.sha256(cfg.source_text.encode("utf-8")).hexdigest()


def record(cfg: BenchConfig, args: argparse.Namespace) -> dict:
    """What the command's JSON says of its configuration."""
    path = getattr(args, "config", None)
    return {"file": str(path) if path is not None else None,
            "set": list(getattr(args, "set", None) or ()),
            "sha256": sha256(cfg), "toml": cfg.source_text}
