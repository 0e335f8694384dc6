"""SI unit strings of the signal declarations as FMI base-unit exponents.

`base_units("rad/s/(N*m)")` -> {"kg": -1, "m": -2, "s": 1, "rad": 1}: the exponents of the
FMI `BaseUnit` element (kg, m, s, A, K, mol, cd, rad). The grammar is the one the
declarations use: names joined by `*` and `/` (left to right), `^` with an integer
exponent, parentheses, and `1` for a dimensionless number. A name the table does not know
gives None: the unit is then declared without a BaseUnit.
"""
from __future__ import annotations

import re

#: each known name as base-unit exponents
KNOWN = {
    "1": {},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "A": {"A": 1},
    "K": {"K": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
}
#: the order of the BaseUnit attributes in FMI
ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_TOKEN = re.compile(r"\s*(?:([A-Za-z]+|1)|(-?\d+)|([*/^()]))")


class _Unknown(Exception):
    pass


def _tokens(text: str) -> list[str]:
    pos, out = 0, []
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise _Unknown(text)
        out.append(m.group(0).strip())
        pos = m.end()
    return out


def _combine(a: dict, b: dict, sign: int) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = out.get(k, 0) + sign * v
    return {k: v for k, v in out.items() if v != 0}


def _parse(tokens: list[str]) -> dict:
    pos = 0

    def factor() -> dict:
        nonlocal pos
        if pos >= len(tokens):
            raise _Unknown("end")
        tok = tokens[pos]
        pos += 1
        if tok == "(":
            inner = expr()
            if pos >= len(tokens) or tokens[pos] != ")":
                raise _Unknown("parenthesis")
            pos += 1
            base = inner
        elif tok in KNOWN:
            base = dict(KNOWN[tok])
        else:
            raise _Unknown(tok)
        if pos < len(tokens) and tokens[pos] == "^":
            if pos + 1 >= len(tokens) or not re.fullmatch(r"-?\d+", tokens[pos + 1]):
                raise _Unknown("exponent")
            n = int(tokens[pos + 1])
            pos += 2
            base = {k: v * n for k, v in base.items() if v * n != 0}
        return base

    def expr() -> dict:
        nonlocal pos
        value = factor()
        while pos < len(tokens) and tokens[pos] in "*/":
            sign = 1 if tokens[pos] == "*" else -1
            pos += 1
            value = _combine(value, factor(), sign)
        return value

    value = expr()
    if pos != len(tokens):
        raise _Unknown("trailing")
    return value


def base_units(unit: str) -> dict[str, int] | None:
    """The base-unit exponents of `unit`, in FMI's order; None if it has an unknown name."""
    try:
        value = _parse(_tokens(unit))
    except _Unknown:
        return None
    return {k: value[k] for k in ORDER if k in value}
