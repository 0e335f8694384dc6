"""Partial configurations and `--set` overrides, layered over the shipped configuration.

Takes the shipped configuration's data ({section: {key: entry}}) and writes over it, in
place:
- `merge`: a user's TOML data. Per section, per key: an entry given replaces the shipped
  entry whole (`{ value = ..., unit = ... }`; the unit must still be the expected one).
  An entry that states neither `source` nor `assumed` is recorded with
  `source = "<file>"`, so the merged configuration says where each value came from.
- `apply_override`: one `section.key=value` of the command line; the value is read as a
  TOML value, the unit is the schema's (the shipped entry's), `source = "--set"`.
Unknown sections and keys are refused here, naming the key; values are checked by the
loader afterwards, against the entry's origin.
"""
from __future__ import annotations

import tomllib
from dataclasses import fields
from typing import Any

from .schema import SECTION_TYPES, ConfigError

#: how an override is written on the command line
OVERRIDE_FORM = "SECTION.KEY=VALUE"


def _expected_keys(section: str) -> dict:
    return {f.name: f for f in fields(SECTION_TYPES[section])}


def check_names(raw: dict, origin: str) -> None:
    """Refuse an unknown section or key of `raw`, naming it."""
    unknown = sorted(set(raw) - set(SECTION_TYPES))
    if unknown:
        raise ConfigError(f"{origin}: unknown section [{unknown[0]}]; expected one of "
                          + ", ".join(f"[{s}]" for s in SECTION_TYPES))
    for section, table in raw.items():
        if not isinstance(table, dict):
            raise ConfigError(f"{origin}: [{section}] must be a table")
        expected = _expected_keys(section)
        extra = sorted(set(table) - set(expected))
        if extra:
            raise ConfigError(f"{origin}: unknown key {section}.{extra[0]}; expected one of: "
                              + ", ".join(expected))


def merge(data: dict, origins: dict, layer: dict, origin: str) -> bool:
    """Write `layer` over `data` (entries replaced whole), recording each replaced entry's
    origin in `origins`; True when the layer gives every section and key."""
    check_names(layer, origin)
    for section, table in layer.items():
        for key, entry in table.items():
            if isinstance(entry, dict) and "source" not in entry and "assumed" not in entry:
                entry = {**entry, "source": origin}
            data[section][key] = entry
            origins[(section, key)] = origin
    return all(set(_expected_keys(s)) <= set(layer.get(s, {})) for s in SECTION_TYPES)


def parse_override(item: str) -> tuple[str, str, Any]:
    """(section, key, value) of `section.key=value`; ConfigError naming the item."""
    where = f"--set {item}" if item.isprintable() else f"--set {item!r}"
    name, sep, text = item.partition("=")
    name = name.strip()
    section, dot, key = name.partition(".")
    if not sep or not dot or not section or not key:
        raise ConfigError(f"{where}: expected {OVERRIDE_FORM}, e.g. controller.kp_max=40")
    if section not in SECTION_TYPES:
        raise ConfigError(f"{where}: unknown section [{section}]; expected one of "
                          + ", ".join(f"[{s}]" for s in SECTION_TYPES))
    expected = _expected_keys(section)
    if key not in expected:
        raise ConfigError(f"{where}: unknown key {section}.{key}; expected one of: "
                          + ", ".join(expected))
    unit = expected[key].metadata["unit"]
    try:
        parsed = tomllib.loads(f"value = {text.strip()}\n")
    except tomllib.TOMLDecodeError:
        parsed = None
    except RecursionError:
        parsed = None
    if parsed is None or set(parsed) != {"value"}:
        raise ConfigError(f"{where}: {text.strip()!r} is not one TOML value (a number as 40 or "
                          f"4e1, a list as [1.0, 2.0]; the unit is {unit!r})")
    value = parsed["value"]
    if isinstance(value, dict):
        raise ConfigError(f"{where}: give the value alone (its unit is {unit!r}), not a table")
    return section, key, value


def apply_override(data: dict, origins: dict, item: str) -> None:
    """Replace one entry's value from `section.key=value`."""
    section, key, value = parse_override(item)
    unit = _expected_keys(section)[key].metadata["unit"]
    data.setdefault(section, {})[key] = {"value": value, "unit": unit, "source": "--set"}
    origins[(section, key)] = f"--set {item}" if item.isprintable() else f"--set {item!r}"
