"""The bench configuration's data written back as TOML text, in a fixed order.

Takes {section: {key: {value, unit, source|assumed}}}; gives text that
`dynogen.config.parse_config` reads back to the same data: sections and keys in the
schema's order, each entry's fields as value, unit, then source or assumed; floats by
`repr` (the shortest text of the same bits), inf and nan by TOML's names; strings as
TOML basic strings. The same data always gives the same bytes, so the text's sha256
names a configuration.
"""
from __future__ import annotations

import math
from typing import Any

FIELD_ORDER = ("value", "unit", "source", "assumed")


def _string(s: str) -> str:
    out = []
    for ch in s:
        code = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\t":
            out.append(ch)
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def value_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value_text(x) for x in v) + "]"
    if isinstance(v, dict):
        keys = [k for k in FIELD_ORDER if k in v] + sorted(k for k in v if k not in FIELD_ORDER)
        return "{ " + ", ".join(f"{k} = {value_text(v[k])}" for k in keys) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def dumps(data: dict[str, dict[str, Any]]) -> str:
    """TOML text of the data, sections and keys in the order given."""
    lines = []
    for section, table in data.items():
        if lines:
            lines.append("")
        lines.append(f"[{section}]")
        lines.extend(f"{key} = {value_text(entry)}" for key, entry in table.items())
    return "\n".join(lines) + "\n"
