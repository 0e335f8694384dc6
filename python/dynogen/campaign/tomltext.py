"""The bench configuration's data (as `tomllib` reads it) written back as TOML text.

Takes {section: {key: {value, unit, source|assumed}}}; gives text that
`dynogen.config.parse_config` reads back to the same values: floats by `repr` (the
shortest text of the same bits), inf and nan by TOML's names, strings JSON-escaped
(TOML's basic strings take the same escapes).
"""
from __future__ import annotations

import json
import math
from typing import Any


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
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value_text(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {value_text(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def dumps(data: dict[str, dict[str, Any]]) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines.extend(f"{key} = {value_text(entry)}" for key, entry in table.items())
        lines.append("")
    return "\n".join(lines)
