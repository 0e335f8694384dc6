"""The bench configuration's data written back as TOML text, in a fixed order.

Takes {section: {key: {value, unit, source|assumed}}}; gives text that
`dynogen.config.parse_config` reads back to the same data: sections and keys in the
schema's order, each entry's fields as value, unit, then source or assumed; floats by
`repr` (the shortest text of the same bits), inf and nan by TOML's names; strings as
TOML basic strings. The same data always gives the same bytes, so the text's sha256
names a configuration.
"""
from __future__ import annotations

import datetime
import math
import re
from typing import Any

FIELD_ORDER = ("value", "unit", "source", "assumed")


_ESCAPE = re.compile(r'["\\\x00-\x08\x0a-\x1f\x7f]')


def _escape(m: re.Match) -> str:
    ch = m.group(0)
    return {'"': '\\"', "\\": "\\\\"}.get(ch) or f"\\u{ord(ch):04X}"


def _string(s: str) -> str:
    return '"' + _ESCAPE.sub(_escape, s) + '"'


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
    if isinstance(v, (datetime.date, datetime.time)):        # datetime is a date
        return v.isoformat()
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
