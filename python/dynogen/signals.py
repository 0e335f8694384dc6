"""Named, shaped signals of a model: its state, inputs, outputs and parameters.

A model declares its interface as tuples of `Signal`; values travel as plain
dicts of name -> scalar, tuple, or tuple of tuples (row-major). The code generator
reads the same declarations to write the C structs, so names and layout agree by
construction.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from math import prod
from typing import Any, Iterable, Iterator


@dataclass(frozen=True)
class Signal:
    name: str
    shape: tuple[int, ...] = ()
    unit: str = "1"
    doc: str = ""
    ctype: str = "real"      # "real" (float32_t/float64_t) or "uint32"
    #: valid range (lo, hi) of an input: numbers, or names of parameters ("-name" negated)
    range: tuple | None = None

    @property
    def size(self) -> int:
        return prod(self.shape) if self.shape else 1


Values = dict[str, Any]


def flatten(signals: Iterable[Signal], values: Values) -> list:
    """Values of the signals in declaration order, arrays row-major."""
    out: list = []
    for sig in signals:
        out.extend(_flat(values[sig.name], len(sig.shape)))
    return out


def unflatten(signals: Iterable[Signal], flat: Iterable) -> Values:
    """Inverse of `flatten`."""
    it = iter(flat)
    return {sig.name: _shape(it, sig.shape) for sig in signals}


def element_names(signals: Iterable[Signal]) -> Iterator[str]:
    """'w[2]', 'c[1][0]', ... for every scalar element, in `flatten` order."""
    for sig in signals:
        if not sig.shape:
            yield sig.name
        else:
            for idx in product(*(range(n) for n in sig.shape)):
                yield sig.name + "".join(f"[{i}]" for i in idx)


def _flat(value: Any, depth: int) -> list:
    if depth == 0:
        return [value]
    out: list = []
    for item in value:
        out.extend(_flat(item, depth - 1))
    return out


def _shape(it: Iterator, shape: tuple[int, ...]) -> Any:
    if not shape:
        return next(it)
    return tuple(_shape(it, shape[1:]) for _ in range(shape[0]))
