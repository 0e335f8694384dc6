"""Limits of a model's parameters from the bench configuration's validated ranges.

Takes: a model and a bench configuration. Gives: per parameter element the (lower,
upper) range its configuration entry is validated against (dynogen.config.schema),
or None when the parameter is not a multiple of one configuration entry.

The model's `params_from_config` is the only link between the two, so it is asked
rather than read: each real entry of the configuration is set to X1 (every element
of a vector or matrix), and the parameter elements that change are noted (a section
none of whose entries matters is passed over after one run). A parameter element
that follows exactly one entry as p = a * x (a = p(X1) / X1, confirmed by the
configured value, or for vectors and matrices by p(2 X1) = 2 p(X1)) gets that
entry's range times a, e.g.
lock_error = lock_error[rpm] * 2 pi / 60; an infinite entry (ki_max) is followed
like any other. A parameter computed
from several entries (the emulated inertia of (32)) has no validated range of its
own. A range is closed in the A2L even where the configuration's lower bound is open.
"""
from __future__ import annotations

import dataclasses
import math

from ..config.schema import SECTION_TYPES
from ..signals import flatten

#: the two settings of an entry (X2 = 2 X1)
X1 = 1.75
#: relative tolerance of the linearity test (the factor may be an inexact product)
REL_TOL = 1e-9


def _moved(value, setting: float):
    if isinstance(value, tuple):
        return tuple(_moved(v, setting) for v in value)
    return setting


def _flat_params(model, params) -> list[float]:
    sigs = model.param_signals(params)
    return [float(x) for x in flatten(sigs, params)]


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=1e-300)


def _params_with(model, cfg, section: str, changes: dict) -> list[float] | None:
    """The flat parameters with some entries of one section set; None when the model
    cannot take them."""
    entry = dataclasses.replace(getattr(cfg, section), **changes)
    try:
        return _flat_params(model, model.params_from_config(
            dataclasses.replace(cfg, **{section: entry})))
    except (ValueError, ArithmeticError, KeyError, TypeError, IndexError):
        return None


def _followers(model, cfg, base: list[float]):
    """Per parameter element: (entry, factor or NaN, lo, hi) of each entry it follows."""
    followers: list[list[tuple[str, float, float, float]]] = [[] for _ in base]
    for section, cls in SECTION_TYPES.items():
        obj = getattr(cfg, section)
        reals = [f for f in dataclasses.fields(cls)
                 if f.metadata.get("kind") in ("real", "vector", "matrix")]   # not integers:
        if not reals:                                                          # they size arrays
            continue
        # one run with the whole section set tells whether it matters at all
        screen = _params_with(model, cfg, section,
                              {f.name: _moved(getattr(obj, f.name), X1) for f in reals})
        if screen is not None and len(screen) == len(base) and screen == base:
            continue
        for f in reals:
            value = getattr(obj, f.name)
            p1 = _params_with(model, cfg, section, {f.name: _moved(value, X1)})
            if p1 is None or len(p1) != len(base):
                continue
            changed = [i for i, (p, q) in enumerate(zip(base, p1)) if p != q]
            if not changed:
                continue
            if isinstance(value, tuple):
                p2 = _params_with(model, cfg, section, {f.name: _moved(value, 2.0 * X1)})
                confirm = (lambda i, a: _close(p2[i], 2.0 * p1[i])) if p2 else (lambda i, a: False)
            else:
                confirm = (lambda i, a, x=float(value): _close(base[i], a * x)
                           if math.isfinite(x) else base[i] == math.copysign(math.inf, a) * x)
            for i in changed:
                a = p1[i] / X1
                linear = a != 0.0 and math.isfinite(a) and confirm(i, a)
                followers[i].append((f"{section}.{f.name}", a if linear else math.nan,
                                     f.metadata["lo"], f.metadata["hi"]))
    return followers


def parameter_limits(model, cfg) -> list[tuple[float, float] | None]:
    """Per parameter element (flatten order of the parameter signals): its validated
    range, or None."""
    base = _flat_params(model, model.params_from_config(cfg))
    out: list[tuple[float, float] | None] = []
    for entries in _followers(model, cfg, base):
        if len(entries) != 1 or math.isnan(entries[0][1]):
            out.append(None)
            continue
        _, a, lo, hi = entries[0]
        if _close(a, 1.0):
            a = 1.0
        ends = sorted((_scaled(lo, a), _scaled(hi, a)))
        out.append((ends[0], ends[1]))
    return out


def _scaled(bound: float, a: float) -> float:
    if math.isinf(bound):
        return math.copysign(math.inf, bound * a)
    return bound * a
