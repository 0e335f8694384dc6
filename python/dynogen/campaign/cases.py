"""Cases of a campaign: index -> scenario, controller, varied values, bench configuration.

Takes a `Campaign` and a case index; gives the `Case` and its `BenchConfig`, derived
from nothing else, so `dynogen campaign rerun FILE --case N` is the same run:
- index = variation * (scenarios x controllers) + scenario * controllers + controller,
  so the first cases already cover every scenario and controller;
- variation = (grid combination * list length + list position) * samples + sample; the
  grid's combinations in the order of its keys, the last key fastest;
- a random draw of key K for sample s takes u = random.Random(f"{seed}:{K}:{s}").random()
  (the Mersenne Twister's `random()`, which Python keeps the same across versions) and
  maps it: uniform low + (high - low) u, log-uniform exp(ln low + (ln high - ln low) u),
  normal the inverse of the normal CDF at u (`statistics.NormalDist`), clipped to
  [low, high] when given; an integer entry is rounded to the nearest integer;
- the configuration: the base configuration's data, [set] and the case's values written
  over a copy, written as TOML (`config.tomlwrite`) and validated by `dynogen.config.parse_config`.
"""
from __future__ import annotations

import copy
import functools
import math
import random
import statistics
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import BenchConfig, ConfigError, parse_config
from ..config import tomlwrite

#: campaigns up to this many cases have every case's configuration validated before running
FULL_CHECK_CASES = 1000


@dataclass(frozen=True)
class Case:
    index: int
    scenario: str
    controller: str
    values: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        vals = ", ".join(f"{k} = {v:.6g}" for k, v in self.values)
        return f"case {self.index}: {self.scenario}, {self.controller}" + (f", {vals}" if vals else "")


@functools.lru_cache(maxsize=1)
def metric_names() -> tuple[str, ...]:
    """The scalar figures `compute_metrics` gives (from a short synthetic trace)."""
    from ..scenarios.metrics import compute_metrics
    from ..scenarios.simulate import COLUMNS, Trace
    n = 64
    trace = Trace({c: np.ones(n) for c in COLUMNS})
    trace["t"] = np.arange(n) * 0.01
    with np.errstate(all="ignore"):
        m = compute_metrics(trace, 0.01, "dlc")
    return tuple(k for k, v in m.items() if isinstance(v, float))


def n_variations(c) -> int:
    grid = math.prod(len(v) for _k, v in c.grid)
    lists = len(c.lists[0][1]) if c.lists else 1
    return grid * lists * c.samples


def n_cases(c) -> int:
    return n_variations(c) * len(c.scenarios) * len(c.controllers)


def draw(c, key: str, d, sample: int, kind: str):
    rng = random.Random(f"{c.seed}:{key}:{sample}")
    u = rng.random()
    while u == 0.0:
        u = rng.random()
    if d.distribution == "uniform":
        v = d.low + (d.high - d.low) * u
    elif d.distribution == "log-uniform":
        lo, hi = math.log(d.low), math.log(d.high)
        v = math.exp(lo + (hi - lo) * u)
    else:
        v = statistics.NormalDist(d.mean, d.std).inv_cdf(u)
    if d.low is not None:
        v = max(v, d.low)
    if d.high is not None:
        v = min(v, d.high)
    return int(round(v)) if kind == "int" else float(v)


def _kind(key: str) -> str:
    from .spec import config_field
    return config_field("<campaign>", "key", key)[2]["kind"]


def variation(c, v: int) -> tuple[tuple[str, Any], ...]:
    """The varied values of variation v."""
    sample = v % c.samples
    rest = v // c.samples
    n_list = len(c.lists[0][1]) if c.lists else 1
    pos, combo = rest % n_list, rest // n_list
    values = []
    sizes = [len(vals) for _k, vals in c.grid]
    picks = []
    for size in reversed(sizes):
        picks.append(combo % size)
        combo //= size
    for (k, vals), i in zip(c.grid, reversed(picks)):
        values.append((k, vals[i]))
    for k, vals in c.lists:
        values.append((k, vals[pos]))
    for k, d in c.random:
        values.append((k, draw(c, k, d, sample, _kind(k))))
    return tuple(values)


def case(c, index: int) -> Case:
    total = n_cases(c)
    if not 0 <= index < total:
        raise IndexError(f"case {index} is not in the campaign's 0..{total - 1}")
    n_sc, n_ctl = len(c.scenarios), len(c.controllers)
    v, rest = divmod(index, n_sc * n_ctl)
    s, k = divmod(rest, n_ctl)
    return Case(index, c.scenarios[s], c.controllers[k], variation(c, v))


@functools.lru_cache(maxsize=8)
def _base_data(base_text: str, fixed: tuple) -> dict:
    data = tomllib.loads(base_text)
    for key, value in fixed:
        section, name = key.split(".")
        data[section][name]["value"] = value
    return data


def config_text(c, values) -> str:
    data = copy.deepcopy(_base_data(c.base_text, c.fixed))
    for key, value in values:
        section, name = key.split(".")
        data[section][name]["value"] = value
    return tomlwrite.dumps(data)


def case_config(c, cs: Case) -> BenchConfig:
    """The validated bench configuration of a case (ConfigError names the key)."""
    return parse_config(config_text(c, cs.values), f"{c.path} case {cs.index}")


def check_values(c) -> None:
    """Refuse (CampaignError naming the key) a base configuration, a [set] value, a grid or
    list value or a draw's bound that the bench configuration's loader refuses; and, up to
    FULL_CHECK_CASES cases, every variation's configuration."""
    from .spec import CampaignError

    def check(values, where: str) -> None:
        try:
            parse_config(config_text(c, values), where)
        except ConfigError as exc:
            raise CampaignError(str(exc)) from exc

    try:
        tomllib.loads(c.base_text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{c.path}: base configuration {c.base_origin}: not valid TOML: {exc}") from exc
    check((), f"{c.path}: [set] over the base configuration {c.base_origin}")
    for table, items in (("grid", c.grid), ("lists", c.lists)):
        for k, vals in items:
            for i, v in enumerate(vals):
                check(((k, v),), f"{c.path}: {table}.{k}[{i}]")
    for k, d in c.random:
        for bound in ("low", "high", "mean"):
            b = getattr(d, bound)
            if b is not None:
                kind = _kind(k)
                check(((k, int(round(b)) if kind == "int" else b),), f"{c.path}: random.{k}.{bound}")
    if n_cases(c) <= FULL_CHECK_CASES:
        for v in range(n_variations(c)):
            values = variation(c, v)
            check(values, f"{c.path}: variation {v} (cases {v * len(c.scenarios) * len(c.controllers)}"
                  f"...; {', '.join(f'{k} = {x!r}' for k, x in values)})")


def all_cases(c) -> list[Case]:
    return [case(c, i) for i in range(n_cases(c))]

