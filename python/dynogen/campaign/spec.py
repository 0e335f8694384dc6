"""The campaign file: TOML, read and validated into a frozen `Campaign`.

Takes the path of a campaign file; gives the `Campaign` or raises `CampaignError` (a
`ConfigError`, so the command exits 2) naming the key, the value and what was expected.
Every varied key must be a scalar entry of the bench configuration
(`dynogen.config.schema`); each value a grid or list gives, and the bounds of every
random draw, are written over the base configuration and validated by its loader here,
so a value out of its range is refused before anything runs.

    [campaign]
    name = "robustness"
    base_config = "bench.toml"        # optional, relative to this file (default: the shipped one)
    scenarios = ["dlc", "split-mu"]
    controllers = ["snpi-rbf", "pi"]
    precision = "f64"                 # optional: f64 or f32 (the controller's)
    duration = 4.0                    # optional: simulated seconds of each case (default: the scenario's)
    batch_size = 32                   # optional: rows per results file

    [set]                             # optional: fixed values over the base, every case
    "controller.eta" = 0.8
    [grid]                            # optional: every combination of the values
    "tyre.mu_nominal" = [0.3, 0.4]
    [lists]                           # optional: lists of one length, taken position by position
    "controller.kp_initial" = [2.0, 5.0]
    "controller.ki_initial" = [10.0, 20.0]
    [random]                          # optional: `samples` seeded draws of every key
    seed = 14
    samples = 10
    "vehicle.mass" = { distribution = "uniform", low = 1700.0, high = 2600.0 }
    "bench.encoder_counts_per_rev" = { distribution = "log-uniform", low = 4096, high = 131072 }
    "vehicle.cg_height" = { distribution = "normal", mean = 0.7, std = 0.05, low = 0.5, high = 0.9 }
    [metrics]
    keep = ["speed_error_max_pct", "load_error_rms_nm"]   # optional (default: DEFAULT_METRICS)
    [criteria]                        # optional (default: paper_targets = true alone)
    paper_targets = true              # the paper's gated targets of each scenario (metrics.targets_met)
    load_ripple_pp_nm = { max = 5.0 }

Keys are written "section.key" (quoted) or as sub-tables ([grid.tyre] mu_nominal = [...]).
The cases are scenarios x controllers x grid combinations x list positions x random
samples (`dynogen.campaign.cases`).
"""
from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .. import registry
from ..config import ConfigError, default_config_text
from ..config.schema import SECTION_TYPES
from ..scenarios.definitions import SCENARIOS

DISTRIBUTIONS = ("uniform", "normal", "log-uniform")
PRECISIONS = ("f64", "f32")
DEFAULT_METRICS = ("max_lateral_deviation_m", "speed_error_max_pct", "speed_error_rms_pct",
                   "load_error_rms_nm", "load_error_vs_model_rms_nm", "load_ripple_pp_nm",
                   "work_error_pct")
DEFAULT_BATCH = 32
TOP_KEYS = ("campaign", "set", "grid", "lists", "random", "metrics", "criteria", "faults")
CAMPAIGN_KEYS = ("name", "base_config", "scenarios", "controllers", "precision", "duration",
                 "batch_size")


class CampaignError(ConfigError):
    """The campaign file is unreadable, or a key is unknown, missing or out of range."""


@dataclass(frozen=True)
class Draw:
    """A seeded random draw of one key: uniform in [low, high], log-uniform in
    [low, high], or normal(mean, std) clipped to [low, high] when they are given."""
    distribution: str
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None


@dataclass(frozen=True)
class Criterion:
    metric: str
    max: float | None = None
    min: float | None = None

    def passed(self, value: float) -> bool:
        ok = isinstance(value, (int, float)) and math.isfinite(value)
        if ok and self.max is not None:
            ok = value <= self.max
        if ok and self.min is not None:
            ok = value >= self.min
        return bool(ok)

    def text(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return f"{self.metric} " + " and ".join(parts)


@dataclass(frozen=True)
class Campaign:
    path: str                              # as given (for the re-run commands)
    text: str                              # the campaign file's text
    name: str
    base_text: str                         # the base bench configuration's text
    base_origin: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    precision: str
    duration: float | None
    batch_size: int
    fixed: tuple[tuple[str, Any], ...]     # [set]
    grid: tuple[tuple[str, tuple], ...]
    lists: tuple[tuple[str, tuple], ...]
    random: tuple[tuple[str, Draw], ...]
    seed: int
    samples: int
    metrics: tuple[str, ...]
    criteria: tuple[Criterion, ...]
    paper_targets: bool

    @property
    def varied(self) -> tuple[str, ...]:
        """The varied keys, grid then lists then random, each once."""
        return tuple(k for k, _ in self.grid + self.lists) + tuple(k for k, _ in self.random)

    @property
    def digest(self) -> str:
        """sha256 of what the cases depend on: the campaign text and the base configuration."""
        h = hashlib.sha256()
        for part in (self.text, self.base_text):
            h.update(part.encode() + b"\0")
        return h.hexdigest()


def _fail(origin: str, msg: str) -> None:
    raise CampaignError(f"{origin}: {msg}")


def config_field(origin: str, where: str, name: str):
    """(section, key, metadata) of a scalar bench configuration entry "section.key"."""
    if not isinstance(name, str) or name.count(".") != 1:
        _fail(origin, f"{where}: {name!r} is not a configuration key \"section.key\"")
    section, key = name.split(".")
    if section not in SECTION_TYPES:
        _fail(origin, f"{where}.{name}: no section [{section}] in the bench configuration; "
              f"expected one of {', '.join(SECTION_TYPES)}")
    meta = {f.name: f.metadata for f in fields(SECTION_TYPES[section])}
    if key not in meta:
        _fail(origin, f"{where}.{name}: no key {key!r} in [{section}]; expected one of "
              + ", ".join(meta))
    if meta[key]["kind"] not in ("real", "int"):
        _fail(origin, f"{where}.{name}: a {meta[key]['kind']} entry cannot be varied (only "
              "scalar entries)")
    return section, key, meta[key]


def _flat(origin: str, where: str, table: Any, reserved=()) -> dict[str, Any]:
    """{"section.key": value} of a table written with quoted dotted keys or sub-tables."""
    if not isinstance(table, dict):
        _fail(origin, f"[{where}] must be a table")
    out = {}
    for k, v in table.items():
        if k in reserved:
            continue
        if "." not in k and k in SECTION_TYPES and isinstance(v, dict) and not (
                "distribution" in v):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def _number(origin: str, where: str, value: Any, kind: str = "real") -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(origin, f"{where} = {value!r}: expected a number")
    if kind == "int":
        if not isinstance(value, int):
            _fail(origin, f"{where} = {value!r}: expected an integer (the entry is an integer)")
        return value
    if not math.isfinite(value):
        _fail(origin, f"{where} = {value!r}: expected a finite number")
    return float(value)


def _strings(origin: str, where: str, value: Any, allowed: tuple[str, ...]) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        _fail(origin, f"{where} = {value!r}: expected a non-empty list of names")
    for v in value:
        if v not in allowed:
            _fail(origin, f"{where}: {v!r} is not one of {', '.join(allowed)}")
    if len(set(value)) != len(value):
        _fail(origin, f"{where} names one twice: {value!r}")
    return tuple(value)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (see the module's text for the format)."""
    origin = str(path)
    try:
        text = Path(path).read_text("utf-8")
    except OSError as exc:
        raise CampaignError(f"{origin}: cannot read the campaign file: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{origin}: not UTF-8 text: {exc}") from exc
    return parse_campaign(text, origin, Path(path).resolve().parent)


def parse_campaign(text: str, origin: str = "<campaign>", folder: Path | None = None) -> Campaign:
    from . import cases as case_mod
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{origin}: not valid TOML: {exc}") from exc
    unknown = sorted(set(raw) - set(TOP_KEYS))
    if unknown:
        _fail(origin, f"unknown table [{unknown[0]}]; expected " + ", ".join(f"[{k}]" for k in TOP_KEYS))
    if "faults" in raw:
        _fail(origin, "[faults]: the bench has no fault injection yet, so a campaign cannot "
              "vary faults (remove the table)")
    head = raw.get("campaign")
    if not isinstance(head, dict):
        _fail(origin, "missing table [campaign] (name, scenarios, controllers)")
    extra = sorted(set(head) - set(CAMPAIGN_KEYS))
    if extra:
        _fail(origin, f"unknown key campaign.{extra[0]}; expected one of {', '.join(CAMPAIGN_KEYS)}")
    name = head.get("name")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0"):
        _fail(origin, f"campaign.name = {name!r}: expected a non-empty name without slashes")
    for key in ("scenarios", "controllers"):
        if key not in head:
            _fail(origin, f"campaign.{key} is missing")
    scenarios = _strings(origin, "campaign.scenarios", head["scenarios"], SCENARIOS)
    controllers = _strings(origin, "campaign.controllers", head["controllers"],
                           tuple(m.name for m in registry.speed_controllers()))
    precision = head.get("precision", "f64")
    if precision not in PRECISIONS:
        _fail(origin, f"campaign.precision = {precision!r}: expected one of {', '.join(PRECISIONS)}")
    for c in controllers:
        if precision not in registry.get(c).precisions:
            _fail(origin, f"campaign.precision = {precision!r}: {c} is not generated in it")
    duration = head.get("duration")
    if duration is not None:
        duration = _number(origin, "campaign.duration", duration)
        if not duration > 0.0:
            _fail(origin, f"campaign.duration = {duration!r}: expected a positive number of seconds")
    batch = head.get("batch_size", DEFAULT_BATCH)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        _fail(origin, f"campaign.batch_size = {batch!r}: expected a positive integer")

    base_rel = head.get("base_config")
    if base_rel is None:
        base_text, base_origin = default_config_text(), "<default bench.toml>"
    else:
        if not isinstance(base_rel, str):
            _fail(origin, f"campaign.base_config = {base_rel!r}: expected a file name")
        base_path = (folder or Path.cwd()) / base_rel
        try:
            base_text = base_path.read_text("utf-8")
        except OSError as exc:
            _fail(origin, f"campaign.base_config = {base_rel!r}: cannot read {base_path}: "
                  f"{exc.strerror}")
        base_origin = str(base_rel)

    def typed(where: str, key: str, value: Any):
        _s, _k, meta = config_field(origin, where, key)
        return _number(origin, f"{where}.{key}", value, meta["kind"])

    fixed = tuple((k, typed("set", k, v)) for k, v in _flat(origin, "set", raw.get("set", {})).items())
    grid = []
    for k, values in _flat(origin, "grid", raw.get("grid", {})).items():
        if not isinstance(values, list) or not values:
            _fail(origin, f"grid.{k} = {values!r}: expected a non-empty list of values")
        grid.append((k, tuple(typed("grid", k, v) for v in values)))
    lists = []
    for k, values in _flat(origin, "lists", raw.get("lists", {})).items():
        if not isinstance(values, list) or not values:
            _fail(origin, f"lists.{k} = {values!r}: expected a non-empty list of values")
        lists.append((k, tuple(typed("lists", k, v) for v in values)))
    if lists and len({len(v) for _k, v in lists}) != 1:
        lengths = ", ".join(f"{k}: {len(v)}" for k, v in lists)
        _fail(origin, f"[lists]: every list must have the same length ({lengths})")

    rnd = raw.get("random", {})
    if not isinstance(rnd, dict):
        _fail(origin, "[random] must be a table")
    draws = []
    for k, d in _flat(origin, "random", rnd, reserved=("seed", "samples")).items():
        draws.append((k, _draw(origin, k, d, typed)))
    seed = rnd.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        _fail(origin, f"random.seed = {seed!r}: expected an integer")
    samples = rnd.get("samples", 1 if not draws else None)
    if draws and samples is None:
        _fail(origin, "random.samples is missing (the number of draws)")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        _fail(origin, f"random.samples = {samples!r}: expected a positive integer")
    if not draws:
        samples = 1
    keys = [k for k, _ in grid] + [k for k, _ in lists] + [k for k, _ in draws]
    twice = sorted({k for k in keys if keys.count(k) > 1} | ({k for k, _ in fixed} & set(keys)))
    if twice:
        _fail(origin, f"{twice[0]} is given in more than one of [set], [grid], [lists], [random]")

    metric_names = case_mod.metric_names()
    met = raw.get("metrics", {})
    if not isinstance(met, dict):
        _fail(origin, "[metrics] must be a table")
    extra = sorted(set(met) - {"keep"})
    if extra:
        _fail(origin, f"unknown key metrics.{extra[0]}; expected keep")
    keep = tuple(met.get("keep", DEFAULT_METRICS))
    if not keep or not all(isinstance(m, str) for m in keep):
        _fail(origin, f"metrics.keep = {met.get('keep')!r}: expected a non-empty list of metric names")
    for m in keep:
        if m not in metric_names:
            _fail(origin, f"metrics.keep: {m!r} is not a metric; expected one of "
                  + ", ".join(metric_names))
    crit_raw = raw.get("criteria", {"paper_targets": True})
    if not isinstance(crit_raw, dict):
        _fail(origin, "[criteria] must be a table")
    paper = crit_raw.get("paper_targets", False)
    if not isinstance(paper, bool):
        _fail(origin, f"criteria.paper_targets = {paper!r}: expected true or false")
    criteria = []
    for m, c in crit_raw.items():
        if m == "paper_targets":
            continue
        if m not in metric_names:
            _fail(origin, f"criteria.{m}: not a metric; expected one of " + ", ".join(metric_names))
        if not isinstance(c, dict) or not c or set(c) - {"max", "min"}:
            _fail(origin, f"criteria.{m} = {c!r}: expected {{ max = ... }} and/or {{ min = ... }}")
        criteria.append(Criterion(m, *(None if c.get(b) is None else
                                       _number(origin, f"criteria.{m}.{b}", c[b])
                                       for b in ("max", "min"))))
    metrics = keep + tuple(c.metric for c in criteria if c.metric not in keep)

    camp = Campaign(origin, text, name,
                    base_text, base_origin, scenarios, controllers, precision, duration, batch,
                    fixed, tuple(grid), tuple(lists), tuple(draws), seed, samples, metrics,
                    tuple(criteria), paper)
    case_mod.check_values(camp)
    return camp


def _draw(origin: str, key: str, d: Any, typed) -> Draw:
    where = f"random.{key}"
    if not isinstance(d, dict) or "distribution" not in d:
        _fail(origin, f"{where} = {d!r}: expected {{ distribution = \"uniform\"|\"normal\"|"
              "\"log-uniform\", ... }}")
    dist = d["distribution"]
    if dist not in DISTRIBUTIONS:
        _fail(origin, f"{where}.distribution = {dist!r}: expected one of {', '.join(DISTRIBUTIONS)}")
    allowed = {"uniform": {"low", "high"}, "log-uniform": {"low", "high"},
               "normal": {"mean", "std", "low", "high"}}[dist]
    extra = sorted(set(d) - allowed - {"distribution"})
    if extra:
        _fail(origin, f"{where}: unknown field {extra[0]!r} for a {dist} draw; expected "
              + ", ".join(sorted(allowed)))
    need = ("low", "high") if dist != "normal" else ("mean", "std")
    for n in need:
        if n not in d:
            _fail(origin, f"{where}.{n} is missing (a {dist} draw needs {' and '.join(need)})")
    vals = {n: _number(origin, f"{where}.{n}", d[n]) for n in allowed if n in d}
    low, high = vals.get("low"), vals.get("high")
    if low is not None and high is not None and not low < high:
        _fail(origin, f"{where}: low = {low!r} must be below high = {high!r}")
    if dist == "log-uniform" and not low > 0.0:
        _fail(origin, f"{where}.low = {low!r}: a log-uniform draw needs low > 0")
    if dist == "normal" and not vals["std"] > 0.0:
        _fail(origin, f"{where}.std = {vals['std']!r}: expected a positive number")
    return Draw(dist, low, high, vals.get("mean"), vals.get("std"))
