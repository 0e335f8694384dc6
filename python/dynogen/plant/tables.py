"""Scenario data as parameter tables of fixed capacity, and their lookups on `ops`.

The DVRRT model (`plant.dvrrt`) reads the desired path, the reference speed and the
adhesion map from its parameters, so one generated C model runs every scenario with the
parameter set of that scenario. Each table has a fixed capacity (the length of its C
array); entries beyond a scenario's own are padding that no lookup ever selects. A
lookup is a bounded chain of selects over every entry, then the interpolation of the
selected entry: the same operations on floats and in the C, so Python and C interpolate
to the bit. `road.Path`, `road.AdhesionMap` and `scenarios.definitions.SpeedProfile`
answer through these same functions.

path, PATH_SEGMENTS lane-change transitions (road.Path): path_x0, path_x1, path_y0,
    path_y1 and path_y_initial. The segment is the last one with x0 <= x (Python's
    bisect_right); before the first, y_initial; past its x1, y1; inside, the cosine
    blend y0 + (y1 - y0) (1 - cos(pi s)) / 2, s = (x - x0) / (x1 - x0), and its slope
    (y1 - y0) pi / (2 (x1 - x0)) sin(pi s) (0 outside the transitions). Padding: x0 = x1 = +inf (never <= a finite x), y0 = y1 = the last y.
speed, SPEED_POINTS corner points of a piecewise-linear v(t) (SpeedProfile): speed_t,
    speed_v, speed_slope (the slope of the segment starting at each point,
    (v[i+1] - v[i]) / (t[i+1] - t[i]), computed in Python: the bits the lookup itself
    would compute; 0 at the last point), speed_t_end, speed_v_end (the last point),
    speed_phase and speed_periodic (1: t + phase wrapped into [0, t_end) by an exact
    remainder, Python's %; 0: not). At or before the first point v[0] and slope 0, at or
    after t_end v_end and 0. Padding: t = +inf.
adhesion, ADHESION_STRIPS strips per side (road.AdhesionMap): mu_nominal, and per side
    (l, r) mu_<side>_x0, mu_<side>_x1, mu_<side>_value: the first strip of the wheel's side
    with x0 <= x < x1 gives mu, else mu_nominal. Padding: x0 = x1 = 0 (matches nothing).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import elementary
from ..ops import FLOAT64
from ..signals import Signal

PATH_SEGMENTS = 8
SPEED_POINTS = 32
ADHESION_STRIPS = 4
SIDES = ("l", "r")


class CapacityError(ValueError):
    """A scenario's table does not fit the fixed capacity of the model's parameters."""


def _numbers(values) -> bool:
    """Plain numbers (the float references), not symbols (the trace)."""
    return all(isinstance(v, (float, np.floating)) for v in values)


class _Cache:
    """The table of a parameter dict, made once per dict (a parameter dict is never
    changed in place once stepped with, see params.ParamView). On numbers the padding is
    left out: no lookup ever selects it (module docstring), so the float references skip
    it and give the same bits; the trace keeps every entry (the C's fixed capacity)."""

    def __init__(self, make) -> None:
        self.make = make
        self.hits: dict = {}

    def __call__(self, p: dict):
        hit = self.hits.get(id(p))
        if hit is None or hit[0] is not p:
            if len(self.hits) > 64:
                self.hits.clear()
            hit = self.hits[id(p)] = (p, self.make(p))
        return hit[1]


# --------------------------------------------------------------------------------------
# path
# --------------------------------------------------------------------------------------
class PathTable(NamedTuple):
    x0: tuple
    x1: tuple
    y0: tuple
    y1: tuple
    y_initial: object

    def lookup(self, x, ops=FLOAT64, slope: bool = True):
        """(y, dy/dx) of the centreline at x: see `path_at`."""
        return path_at(x, self, ops, slope)

    def params(self) -> dict:
        return {"path_x0": self.x0, "path_x1": self.x1, "path_y0": self.y0,
                "path_y1": self.y1, "path_y_initial": self.y_initial}

    @classmethod
    def from_params(cls, p: dict) -> "PathTable":
        return cls(p["path_x0"], p["path_x1"], p["path_y0"], p["path_y1"], p["path_y_initial"])

    @classmethod
    def of(cls, p: dict) -> "PathTable":
        """The table of a model's parameters (see _Cache)."""
        return _PATHS(p)

    def without_padding(self) -> "PathTable":
        n = max(1, sum(1 for v in self.x0 if v != math.inf)) if _numbers(self.x0) else len(self.x0)
        return PathTable(self.x0[:n], self.x1[:n], self.y0[:n], self.y1[:n], self.y_initial)

    def converted(self, ops) -> "PathTable":
        c = ops.const
        return PathTable(*(tuple(c(v) for v in col) for col in self[:4]), c(self.y_initial))


def path_table(transitions, y_initial: float, capacity: int = PATH_SEGMENTS) -> PathTable:
    """The table of transitions ((x0, x1, y0, y1), ...), padded to `capacity`."""
    if len(transitions) > capacity:
        raise CapacityError(f"a path of {len(transitions)} transitions: at most {capacity} fit "
                            "the model's path table (tables.PATH_SEGMENTS)")
    rows = [tuple(float(v) for v in t) for t in transitions]
    last = rows[-1][3] if rows else float(y_initial)
    rows += [(math.inf, math.inf, last, last)] * (capacity - len(rows))
    return PathTable(*(tuple(r[i] for r in rows) for i in range(4)), float(y_initial))


def path_at(x, tb: PathTable, ops, slope: bool = True):
    """(y, dy/dx) of the path at x (module docstring); the slope None if not asked."""
    c = ops.const
    seg = (c(0.0), c(1.0), tb.y_initial, tb.y_initial)     # before the first: not used
    for i in range(len(tb.x0)):                   # the last segment started at or before x
        seg = ops.where_tree(tb.x0[i] <= x, (tb.x0[i], tb.x1[i], tb.y0[i], tb.y1[i]), seg)
    x0, x1, y0, y1 = seg
    before = x < tb.x0[0]
    after = x1 <= x
    arg = c(math.pi) * (x - x0) / (x1 - x0)
    if slope:
        sn, cs = ops.sincos(arg)
    else:
        sn, cs = None, ops.cos(arg)
    y = ops.where(before, tb.y_initial, ops.where(after, y1, y0 + (y1 - y0) * c(0.5) * (c(1.0) - cs)))
    if not slope:
        return y, None
    dydx = (y1 - y0) * c(0.5) * c(math.pi) / (x1 - x0) * sn
    return y, ops.where(ops.logic_or(before, after), c(0.0), dydx)


# --------------------------------------------------------------------------------------
# speed
# --------------------------------------------------------------------------------------
class SpeedTable(NamedTuple):
    t: tuple
    v: tuple
    slope: tuple
    t_end: object
    v_end: object
    phase: object
    periodic: object

    def params(self) -> dict:
        return {"speed_t": self.t, "speed_v": self.v, "speed_slope": self.slope,
                "speed_t_end": self.t_end, "speed_v_end": self.v_end,
                "speed_phase": self.phase, "speed_periodic": self.periodic}

    @classmethod
    def from_params(cls, p: dict) -> "SpeedTable":
        return cls(p["speed_t"], p["speed_v"], p["speed_slope"], p["speed_t_end"],
                   p["speed_v_end"], p["speed_phase"], p["speed_periodic"])

    @classmethod
    def of(cls, p: dict) -> "SpeedTable":
        """The table of a model's parameters (see _Cache)."""
        return _SPEEDS(p)

    def without_padding(self) -> "SpeedTable":
        n = max(1, sum(1 for v in self.t if v != math.inf)) if _numbers(self.t) else len(self.t)
        return self._replace(t=self.t[:n], v=self.v[:n], slope=self.slope[:n])


def speed_table(times, speeds, phase: float = 0.0, periodic: bool = False,
                capacity: int = SPEED_POINTS) -> SpeedTable:
    """The table of a piecewise-linear profile through (times[i], speeds[i])."""
    n = len(times)
    if n != len(speeds) or n < 1:
        raise ValueError("a speed profile needs as many speeds as times, at least one")
    if n > capacity:
        raise CapacityError(f"a speed profile of {n} points: at most {capacity} fit the "
                            "model's speed table (tables.SPEED_POINTS)")
    t = [float(v) for v in times]
    v = [float(s) for s in speeds]
    slope = [(v[i + 1] - v[i]) / (t[i + 1] - t[i]) for i in range(n - 1)] + [0.0]
    pad = capacity - n
    return SpeedTable(tuple(t + [math.inf] * pad), tuple(v + [v[-1]] * pad),
                      tuple(slope + [0.0] * pad), t[-1], v[-1], float(phase),
                      1.0 if periodic else 0.0)


def speed_at(t, tb: SpeedTable, ops):
    """(v_ref, dv_ref/dt) at time t (module docstring)."""
    c = ops.const
    tau = t + tb.phase
    periodic = tb.periodic != c(0.0)
    period = ops.where(periodic, tb.t_end, c(1.0))          # a divisor in both cases
    tau = ops.where(periodic, elementary.fmod_positive(tau, period, ops), tau)
    seg = (tb.t[0], tb.v[0], tb.slope[0])
    for i in range(1, len(tb.t)):                  # Python's bisect_right(times, tau) - 1
        seg = ops.where_tree(tb.t[i] <= tau, (tb.t[i], tb.v[i], tb.slope[i]), seg)
    t0, v0, slope = seg
    before = tau <= tb.t[0]
    after = tb.t_end <= tau
    v = ops.where(before, tb.v[0], ops.where(after, tb.v_end, v0 + slope * (tau - t0)))
    dv = ops.where(ops.logic_or(before, after), c(0.0), slope)
    return v, dv


# --------------------------------------------------------------------------------------
# adhesion
# --------------------------------------------------------------------------------------
class AdhesionTable(NamedTuple):
    nominal: object
    x0: dict          # side -> tuple
    x1: dict
    mu: dict

    def params(self) -> dict:
        out = {"mu_nominal": self.nominal}
        for side in SIDES:
            out.update({f"mu_{side}_x0": self.x0[side], f"mu_{side}_x1": self.x1[side],
                        f"mu_{side}_value": self.mu[side]})
        return out

    @classmethod
    def from_params(cls, p: dict) -> "AdhesionTable":
        return cls(p["mu_nominal"], {s: p[f"mu_{s}_x0"] for s in SIDES},
                   {s: p[f"mu_{s}_x1"] for s in SIDES}, {s: p[f"mu_{s}_value"] for s in SIDES})

    @classmethod
    def of(cls, p: dict) -> "AdhesionTable":
        """The table of a model's parameters (see _Cache)."""
        return _ADHESIONS(p)

    def without_padding(self) -> "AdhesionTable":
        keep = {}
        for s in SIDES:
            x0, x1 = self.x0[s], self.x1[s]
            keep[s] = [i for i in range(len(x0)) if x0[i] != x1[i]] if _numbers(x0 + x1) \
                else list(range(len(x0)))
        return AdhesionTable(self.nominal, *({s: tuple(col[s][i] for i in keep[s]) for s in SIDES}
                                             for col in (self.x0, self.x1, self.mu)))


def adhesion_table(mu_nominal: float, strips, capacity: int = ADHESION_STRIPS) -> AdhesionTable:
    """The table of strips ((x0, x1, side, mu), ...), per side in their order."""
    x0, x1, mu = {}, {}, {}
    for side in SIDES:
        rows = [(float(a), float(b), float(m)) for a, b, s, m in strips if s == side]
        if len(rows) > capacity:
            raise CapacityError(f"{len(rows)} adhesion strips on side {side!r}: at most "
                                f"{capacity} fit the model's table (tables.ADHESION_STRIPS)")
        rows += [(0.0, 0.0, float(mu_nominal))] * (capacity - len(rows))
        x0[side], x1[side], mu[side] = (tuple(r[i] for r in rows) for i in range(3))
    return AdhesionTable(float(mu_nominal), x0, x1, mu)


def mu_at(x, side: str, tb: AdhesionTable, ops):
    """Adhesion coefficient at ground x on the wheel side 'l' or 'r' (module docstring)."""
    mu = tb.nominal
    x0, x1, value = tb.x0[side], tb.x1[side], tb.mu[side]
    for i in reversed(range(len(x0))):            # the first matching strip wins
        inside = ops.logic_and(x0[i] <= x, x < x1[i])
        mu = ops.where(inside, value[i], mu)
    return mu


_PATHS = _Cache(lambda p: PathTable.from_params(p).without_padding())
_SPEEDS = _Cache(lambda p: SpeedTable.from_params(p).without_padding())
_ADHESIONS = _Cache(lambda p: AdhesionTable.from_params(p).without_padding())


# --------------------------------------------------------------------------------------
# parameter declarations
# --------------------------------------------------------------------------------------
def signals() -> tuple[Signal, ...]:
    """The tables as parameter signals of a model."""
    out = [
        Signal("path_x0", (PATH_SEGMENTS,), "m", "start x of each lane-change transition (+inf: unused)"),
        Signal("path_x1", (PATH_SEGMENTS,), "m", "end x of each transition"),
        Signal("path_y0", (PATH_SEGMENTS,), "m", "lateral position the transition leaves"),
        Signal("path_y1", (PATH_SEGMENTS,), "m", "lateral position the transition reaches"),
        Signal("path_y_initial", (), "m", "lateral position before the first transition"),
        Signal("speed_t", (SPEED_POINTS,), "s", "times of the reference speed's corner points (+inf: unused)"),
        Signal("speed_v", (SPEED_POINTS,), "m/s", "reference speed at each corner point"),
        Signal("speed_slope", (SPEED_POINTS,), "m/s^2", "slope of the segment from each point to the next"),
        Signal("speed_t_end", (), "s", "time of the last corner point (the period if periodic)"),
        Signal("speed_v_end", (), "m/s", "speed of the last corner point"),
        Signal("speed_phase", (), "s", "profile time at scenario time 0"),
        Signal("speed_periodic", (), "1", "1: the profile repeats with period speed_t_end; 0: it holds its ends"),
        Signal("mu_nominal", (), "1", "adhesion coefficient outside every strip"),
    ]
    for side, name in (("l", "left"), ("r", "right")):
        out += [
            Signal(f"mu_{side}_x0", (ADHESION_STRIPS,), "m", f"start x of each strip under the {name} wheels"),
            Signal(f"mu_{side}_x1", (ADHESION_STRIPS,), "m", f"end x of each {name} strip (x0 = x1: unused)"),
            Signal(f"mu_{side}_value", (ADHESION_STRIPS,), "1", f"adhesion coefficient on each {name} strip"),
        ]
    return tuple(out)
