"""Load a bench TOML file into `BenchConfig`, validating every entry.

Two ways in:
- `parse_config(text, origin)`: one complete configuration (every section and key, each
  entry stating its `source` or `assumed` reason), as the shipped `bench.toml` and the
  texts campaigns derive from it.
- `load_config(path, overrides)`: what a user writes. The file is layered over the
  shipped configuration (`dynogen.config.layers`): it gives only the entries that differ,
  each replacing the shipped entry whole; then each `section.key=value` override
  replaces one value (in the shipped unit).

Errors (`ConfigError`) name the file or `--set`, the key, the value found and what was
expected; nothing is returned half-validated. The returned configuration's
`source_text` is the one text that defines it: the shipped file, a file that gives
every entry, or else the merged configuration written out (`tomlwrite`).
"""
from __future__ import annotations

import functools
import math
import re
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Iterable

from .schema import SECTION_TYPES, BenchConfig, ConfigError
from . import layers, tomlwrite

DEFAULT_CONFIG_NAME = "bench.toml"

#: longest text of a refused value quoted in a message
QUOTE_CHARS = 80


def default_config_text() -> str:
    return resources.files("dynogen.config").joinpath(DEFAULT_CONFIG_NAME).read_text("utf-8")


def load_config(path: str | Path | None = None, overrides: Iterable[str] = ()) -> BenchConfig:
    """Read and validate a bench configuration: the shipped default, with the file at
    `path` (a partial configuration) layered over it, then the `section.key=value`
    overrides (as given to `--set`). Neither: the shipped default itself."""
    overrides = tuple(overrides or ())
    if path is None and not overrides:
        return parse_config(default_config_text(), f"<default {DEFAULT_CONFIG_NAME}>")
    text = None if path is None else read_config_text(path)
    return parse_layered(text, str(path), overrides)


def parse_layered(text: str | None, origin: str = "<config>",
                  overrides: Iterable[str] = ()) -> BenchConfig:
    """Validate a partial configuration `text` (None: none) layered over the shipped
    one, then the `section.key=value` overrides."""
    overrides = tuple(overrides or ())
    base_origin = f"<default {DEFAULT_CONFIG_NAME}>"
    # entries are replaced whole, never changed in place: a copy of each section will do
    data = {s: dict(table) for s, table in _default_data(default_config_text()).items()}
    origins = {(s, k): base_origin for s, table in data.items() for k in table}
    parts = []
    complete_text = None
    if text is not None:
        complete = layers.merge(data, origins, decode_toml(text, origin), origin)
        if complete and not overrides:
            complete_text = text
        parts.append(origin)
    for item in overrides:
        layers.apply_override(data, origins, item)
    if overrides:
        parts.append("--set")
    # the text is written once every entry is valid (a refused value may not be writable)
    merged = (lambda: complete_text) if complete_text is not None else (lambda: tomlwrite.dumps(data))
    return _build(data, lambda s, k: origins[(s, k)], " + ".join(parts) or base_origin,
                  merged)


@functools.lru_cache(maxsize=2)
def _default_data(text: str) -> dict:
    return decode_toml(text, f"<default {DEFAULT_CONFIG_NAME}>")


def read_config_text(path: str | Path) -> str:
    """The text of a configuration file; ConfigError naming the file when it cannot be
    read, is not UTF-8 or starts with a byte-order mark."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the configuration: {exc.strerror or exc}") from exc
    return decode_config_bytes(raw, str(path))


def decode_config_bytes(raw: bytes, origin: str) -> str:
    """The text of a configuration's bytes; ConfigError naming `origin` when they are not
    UTF-8 or start with a byte-order mark."""
    for bom, name in ((b"\xef\xbb\xbf", "UTF-8"), (b"\xff\xfe", "UTF-16 LE"), (b"\xfe\xff", "UTF-16 BE")):
        if raw.startswith(bom):
            raise ConfigError(f"{origin}: starts with a {name} byte-order mark: a configuration "
                              "is TOML in UTF-8 without a byte-order mark")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ConfigError(f"{origin}: not UTF-8 text: byte 0x{raw[exc.start]:02x} at offset "
                          f"{exc.start} (line {line}); a configuration is TOML in UTF-8") from exc


def decode_toml(text: str, origin: str) -> dict:
    """tomllib's reading of `text`; ConfigError naming `origin` and the offending line."""
    if text.startswith("\ufeff"):
        raise ConfigError(f"{origin}: starts with a byte-order mark: a configuration is TOML "
                          "in UTF-8 without a byte-order mark")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{origin}: not valid TOML: {exc}{_line_quote(text, str(exc))}") from exc
    except RecursionError as exc:
        lines = text.splitlines() or [""]
        n = max(range(len(lines)), key=lambda i: lines[i].count("[") + lines[i].count("{")) + 1
        raise ConfigError(f"{origin}: not valid TOML: values nested too deeply (at line {n})"
                          f"{_line_quote(text, f'at line {n}')}") from exc


def _line_quote(text: str, message: str) -> str:
    """The key and text of the line a TOML error points at (tomllib names neither)."""
    m = re.search(r"at line (\d+)", message)
    if not m:
        return ""
    lines = text.splitlines()
    n = int(m.group(1))
    if not 1 <= n <= len(lines):
        return ""
    line = lines[n - 1].strip()
    quoted = line if len(line) <= QUOTE_CHARS else line[:QUOTE_CHARS - 3] + "..."
    key = re.match(r"([A-Za-z0-9_.\-]+)\s*=", line)
    if not key:
        return f": {quoted}"
    table = ""
    for before in reversed(lines[:n - 1]):
        header = re.match(r"\s*\[\s*([A-Za-z0-9_.\-]+)\s*\]", before)
        if header:
            table = header.group(1) + "."
            break
    return f": {table}{key.group(1)} (line {n}: {quoted})"


def _r(value: Any) -> str:
    """repr of a value, cut (for messages)."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<{type(value).__name__} nested too deeply>"
    return text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS - 3] + "..."


def parse_config(text: str, origin: str = "<config>") -> BenchConfig:
    """Validate one complete configuration text (every section and key given)."""
    raw = decode_toml(text, origin)
    layers.check_names(raw, origin)
    return _build(raw, lambda s, k: origin, origin, lambda: text)


def _build(raw: dict, origin_of: Callable[[str, str], str], origin: str,
           text: Callable[[], str]) -> BenchConfig:
    sections = {}
    for name, cls in SECTION_TYPES.items():
        if name not in raw:
            raise ConfigError(f"{origin}: missing section [{name}]")
        sections[name] = _parse_section(origin_of, origin, name, cls, raw[name])
    config = BenchConfig(**sections, source_text=text())
    _check_consistency(origin, config)
    return config


def _parse_section(origin_of, origin: str, section: str, cls: type, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{origin}: [{section}] must be a table")
    expected = {f.name: f for f in fields(cls)}
    values = {}
    for key, fld in expected.items():
        where = f"{origin_of(section, key) if key in table else origin}: {section}.{key}"
        if key not in table:
            raise ConfigError(f"{where} is missing (expected a value in {fld.metadata['unit']})")
        values[key] = _parse_entry(where, table[key], fld.metadata)
    return cls(**values)


def _parse_entry(where: str, entry: Any, meta: dict) -> Any:
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise ConfigError(f"{where} = {_r(entry)}: expected an inline table "
                          f"{{ value = ..., unit = \"{meta['unit']}\", source|assumed = \"...\" }}")
    extra = sorted(set(entry) - {"value", "unit", "source", "assumed"})
    if extra:
        raise ConfigError(f"{where}: unknown field {_r(extra[0])} (expected value, unit, source or assumed)")
    if ("source" in entry) == ("assumed" in entry):
        raise ConfigError(f"{where}: give exactly one of 'source' (where the value comes from) "
                          "or 'assumed' (why it was chosen)")
    for name in ("source", "assumed"):
        if name in entry and not isinstance(entry[name], str):
            raise ConfigError(f"{where}: {name} = {_r(entry[name])}: expected a string")
    if entry["unit"] != meta["unit"]:
        raise ConfigError(f"{where}: unit {_r(entry['unit'])} given, expected {meta['unit']!r}")
    value = entry["value"]
    kind = meta["kind"]
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {_r(value)}: expected an integer")
        _check_range(where, value, meta)
        return value
    if kind == "vector":
        vec = _real_vector(where, value)
        for item in vec:
            _check_range(where, item, meta)
        return vec
    if kind == "matrix":
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{where} = {_r(value)}: expected a list of rows")
        rows = tuple(_real_vector(f"{where}[{i}]", row) for i, row in enumerate(value))
        return rows
    return _real(where, value, meta)


def _real(where: str, value: Any, meta: dict) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {_r(value)}: expected a number")
    try:
        value = float(value)
    except OverflowError as exc:
        raise ConfigError(f"{where} = {_r(value)}: too large for a float") from exc
    if math.isnan(value):
        raise ConfigError(f"{where} = nan: expected a number")
    _check_range(where, value, meta)
    return value


def _real_vector(where: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where} = {_r(value)}: expected a non-empty list of numbers")
    out = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ConfigError(f"{where}[{i}] = {_r(item)}: expected a finite number")
        try:
            item = float(item)
        except OverflowError as exc:
            raise ConfigError(f"{where}[{i}] = {_r(item)}: too large for a float") from exc
        if not math.isfinite(item):
            raise ConfigError(f"{where}[{i}] = {_r(item)}: expected a finite number")
        out.append(item)
    return tuple(out)


def _check_range(where: str, value: float, meta: dict) -> None:
    lo, hi, lo_open = meta["lo"], meta["hi"], meta["lo_open"]
    low_bad = value <= lo if lo_open else value < lo
    if low_bad or value > hi:
        left = "(" if lo_open else "["
        raise ConfigError(f"{where} = {_r(value)}: expected a value in {left}{lo}, {hi}]")
def _check_consistency(origin: str, c: BenchConfig) -> None:
    def fail(msg: str) -> None:
        raise ConfigError(f"{origin}: {msg}")

    v, ctl, dl = c.vehicle, c.controller, c.driveline
    if not math.isclose(v.wheelbase, v.cg_to_front_axle + v.cg_to_rear_axle, rel_tol=0.0, abs_tol=1e-9):
        fail(f"vehicle.wheelbase = {v.wheelbase} must equal cg_to_front_axle + cg_to_rear_axle "
             f"= {v.cg_to_front_axle + v.cg_to_rear_axle}")
    if v.rolling_radius > v.wheel_radius:
        fail(f"vehicle.rolling_radius = {v.rolling_radius} must not exceed wheel_radius = {v.wheel_radius}")
    if dl.part1_inertia < dl.wheel_inertia:
        fail(f"driveline.part1_inertia = {dl.part1_inertia} includes the wheel and must be at least "
             f"wheel_inertia = {dl.wheel_inertia}")
    if not ctl.kp_min <= ctl.kp_initial <= ctl.kp_max:
        fail(f"controller.kp_initial = {ctl.kp_initial} must lie in [kp_min, kp_max] = "
             f"[{ctl.kp_min}, {ctl.kp_max}]")
    if not ctl.ki_min <= ctl.ki_initial <= ctl.ki_max:
        fail(f"controller.ki_initial = {ctl.ki_initial} must lie in [ki_min, ki_max] = "
             f"[{ctl.ki_min}, {ctl.ki_max}]")
    m, n = ctl.rbf_nodes, ctl.rbf_inputs
    for key, vec in (("rbf_base_widths", ctl.rbf_base_widths), ("rbf_weights", ctl.rbf_weights)):
        if len(vec) != m:
            fail(f"controller.{key} has {len(vec)} entries, expected rbf_nodes = {m}")
    if len(ctl.rbf_centres) != n or any(len(row) != m for row in ctl.rbf_centres):
        shape = [len(row) for row in ctl.rbf_centres]
        fail(f"controller.rbf_centres has row lengths {shape}, expected {n} rows of {m} "
             "(rbf_inputs x rbf_nodes)")
    if min(ctl.rbf_base_widths) < ctl.rbf_base_width_min:
        fail(f"controller.rbf_base_widths has {min(ctl.rbf_base_widths)}, below rbf_base_width_min "
             f"= {ctl.rbf_base_width_min}")
    if ctl.torque_max > c.bench.dyno_torque_max:
        fail(f"controller.torque_max = {ctl.torque_max} exceeds bench.dyno_torque_max = "
             f"{c.bench.dyno_torque_max}")
    if ctl.load_model_limit < ctl.torque_max:
        fail(f"controller.load_model_limit = {ctl.load_model_limit} is below torque_max = "
             f"{ctl.torque_max}: a load the dyno can emulate would be refused as a fault")
    ratio = ctl.sample_time / c.bench.plant_step
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        fail(f"controller.sample_time = {ctl.sample_time} must be a whole multiple of "
             f"bench.plant_step = {c.bench.plant_step}")
    sc = c.scenarios
    if sc.split_mu_end <= sc.split_mu_start:
        fail(f"scenarios.split_mu_end = {sc.split_mu_end} must exceed split_mu_start = {sc.split_mu_start}")
    if sc.cycle_lane_change_end <= sc.cycle_lane_change_start:
        fail(f"scenarios.cycle_lane_change_end = {sc.cycle_lane_change_end} must exceed "
             f"cycle_lane_change_start = {sc.cycle_lane_change_start}")
    if sc.split_mu_low > c.tyre.mu_nominal:
        fail(f"scenarios.split_mu_low = {sc.split_mu_low} must not exceed tyre.mu_nominal = "
             f"{c.tyre.mu_nominal}")
