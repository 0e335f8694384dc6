"""Load a bench TOML file into `BenchConfig`, validating every entry.

Errors name the key, the value found and what was expected; nothing is returned
half-validated.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from .schema import SECTION_TYPES, BenchConfig, ConfigError

DEFAULT_CONFIG_NAME = "bench.toml"


def default_config_text() -> str:
    return resources.files("dynogen.config").joinpath(DEFAULT_CONFIG_NAME).read_text("utf-8")


def load_config(path: str | Path | None = None) -> BenchConfig:
    """Read and validate a bench configuration; None loads the shipped default."""
    if path is None:
        text = default_config_text()
        origin = f"<default {DEFAULT_CONFIG_NAME}>"
    else:
        try:
            text = Path(path).read_text("utf-8")
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read the configuration: {exc.strerror}") from exc
        origin = str(path)
    return parse_config(text, origin)


def parse_config(text: str, origin: str = "<config>") -> BenchConfig:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{origin}: not valid TOML: {exc}") from exc
    unknown = sorted(set(raw) - set(SECTION_TYPES))
    if unknown:
        raise ConfigError(f"{origin}: unknown section [{unknown[0]}]; expected one of "
                          + ", ".join(f"[{s}]" for s in SECTION_TYPES))
    sections = {}
    for name, cls in SECTION_TYPES.items():
        if name not in raw:
            raise ConfigError(f"{origin}: missing section [{name}]")
        sections[name] = _parse_section(origin, name, cls, raw[name])
    config = BenchConfig(**sections, source_text=text)
    _check_consistency(origin, config)
    return config


def _parse_section(origin: str, section: str, cls: type, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{origin}: [{section}] must be a table")
    expected = {f.name: f for f in fields(cls)}
    unknown = sorted(set(table) - set(expected))
    if unknown:
        raise ConfigError(f"{origin}: unknown key {section}.{unknown[0]}; expected one of: "
                          + ", ".join(expected))
    values = {}
    for key, fld in expected.items():
        where = f"{origin}: {section}.{key}"
        if key not in table:
            raise ConfigError(f"{where} is missing (expected a value in {fld.metadata['unit']})")
        values[key] = _parse_entry(where, table[key], fld.metadata)
    return cls(**values)


def _parse_entry(where: str, entry: Any, meta: dict) -> Any:
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise ConfigError(f"{where} = {entry!r}: expected an inline table "
                          f"{{ value = ..., unit = \"{meta['unit']}\", source|assumed = \"...\" }}")
    extra = sorted(set(entry) - {"value", "unit", "source", "assumed"})
    if extra:
        raise ConfigError(f"{where}: unknown field '{extra[0]}' (expected value, unit, source or assumed)")
    if ("source" in entry) == ("assumed" in entry):
        raise ConfigError(f"{where}: give exactly one of 'source' (where the value comes from) "
                          "or 'assumed' (why it was chosen)")
    if entry["unit"] != meta["unit"]:
        raise ConfigError(f"{where}: unit {entry['unit']!r} given, expected {meta['unit']!r}")
    value = entry["value"]
    kind = meta["kind"]
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {value!r}: expected an integer")
        _check_range(where, value, meta)
        return value
    if kind == "vector":
        vec = _real_vector(where, value)
        for item in vec:
            _check_range(where, item, meta)
        return vec
    if kind == "matrix":
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{where} = {value!r}: expected a list of rows")
        rows = tuple(_real_vector(f"{where}[{i}]", row) for i, row in enumerate(value))
        return rows
    return _real(where, value, meta)


def _real(where: str, value: Any, meta: dict) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {value!r}: expected a number")
    value = float(value)
    if math.isnan(value):
        raise ConfigError(f"{where} = nan: expected a number")
    _check_range(where, value, meta)
    return value


def _real_vector(where: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where} = {value!r}: expected a non-empty list of numbers")
    out = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise ConfigError(f"{where}[{i}] = {item!r}: expected a finite number")
        out.append(float(item))
    return tuple(out)


def _check_range(where: str, value: float, meta: dict) -> None:
    lo, hi, lo_open = meta["lo"], meta["hi"], meta["lo_open"]
    low_bad = value <= lo if lo_open else value < lo
    if low_bad or value > hi:
        left = "(" if lo_open else "["
        raise ConfigError(f"{where} = {value!r}: expected a value in {left}{lo}, {hi}]")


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
