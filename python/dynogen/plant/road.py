"""Road: the desired path (a centreline y(x)) and the adhesion map mu(x, side).

A `Path` is a sequence of straight sections joined by lane-change transitions; each
transition from y0 to y1 over [x0, x1] is a cosine blend
    y(x) = y0 + (y1 - y0) (1 - cos(pi s)) / 2,   s = (x - x0) / (x1 - x0),
which is continuous in y and in its slope (zero slope at both ends), so the path and
its heading are continuous everywhere.

The ISO 3888-1 double lane change is described by its cone lanes; `dlc_path` gives
the centreline assumed here: section lengths 15 m (entry lane), 30 m (change over),
25 m (offset lane), 25 m (change back), 15 m (exit lane), then a straight run-out,
with a centreline offset of 3.5 m in the offset lane. The 3.5 m is the assumed lateral
offset of the centreline between the entry and the offset lane; the cone-lane widths
of the standard depend on the vehicle width and are not modelled.
"""
from __future__ import annotations

import math

from ..ops import FLOAT64
from . import tables

ISO3888_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0)   # m: entry, change, offset, change back, exit
ISO3888_OFFSET = 3.5                                 # m, assumed centreline offset (see above)


class Path:
    """Centreline y(x) made of straights and cosine lane-change transitions.

    transitions: sequence of (x_start, x_end, y_from, y_to) with x_end > x_start,
    sorted, not overlapping and continuous (each y_from equals the y before it,
    y_initial for the first). Between and after transitions y holds the last y_to.
    """

    def __init__(self, transitions, y_initial: float = 0.0):
        prev_end, prev_y = -math.inf, y_initial
        segs = []
        for x0, x1, y0, y1 in transitions:
            if not x1 > x0:
                raise ValueError(f"transition [{x0}, {x1}]: x_end must exceed x_start")
            if x0 < prev_end:
                raise ValueError(f"transition starting at {x0} overlaps the previous one")
            if y0 != prev_y:
                raise ValueError(f"transition starting at {x0} leaves from y = {y0}, "
                                 f"but the path is at y = {prev_y} there")
            segs.append((float(x0), float(x1), float(y0), float(y1)))
            prev_end, prev_y = x1, y1
        self.transitions = tuple(segs)
        self.y_initial = float(y_initial)
        self._tables = {}

    def table(self, capacity: int | None = None) -> tables.PathTable:
        """The parameter table of the path (tables.path_table), padded to `capacity`
        (default: its own length)."""
        return tables.path_table(self.transitions, self.y_initial,
                                 max(1, len(self.transitions)) if capacity is None else capacity)

    def lookup(self, x, ops=FLOAT64):
        """(y, dy/dx) at x in the number system of `ops` (tables.path_at)."""
        key = (type(ops), ops.precision)
        tb = self._tables.get(key)
        if tb is None:
            tb = self._tables[key] = self.table().converted(ops)
        return tables.path_at(x, tb, ops)

    def lateral(self, x: float) -> float:
        """Lateral position y of the centreline at x, m."""
        return self.lookup(x)[0]

    def slope(self, x: float) -> float:
        """dy/dx of the centreline at x."""
        return self.lookup(x)[1]

    def heading(self, x: float) -> float:
        """Heading of the centreline at x, rad (atan of dy/dx, the portable atan)."""
        return FLOAT64.atan(self.lookup(x)[1])


def lane_change_path(changes, y_initial: float = 0.0) -> Path:
    """Path from lane changes [(x_start, x_end, y_to), ...] starting at y_initial."""
    y = y_initial
    segs = []
    for x0, x1, y_to in changes:
        segs.append((x0, x1, y, y_to))
        y = y_to
    return Path(segs, y_initial)


def dlc_path(start_x: float, offset: float = ISO3888_OFFSET) -> Path:
    """ISO 3888-1 double-lane-change centreline starting at start_x (m), see module doc.

    The change over runs over section 2, the change back over section 4; the exit lane
    and the run-out beyond it are straight at y = 0.
    """
    s1, s2, s3, s4, _ = ISO3888_SECTIONS
    x_a = start_x + s1
    x_b = x_a + s2
    x_c = x_b + s3
    x_d = x_c + s4
    return lane_change_path([(x_a, x_b, offset), (x_c, x_d, 0.0)])


class AdhesionMap:
    """Adhesion coefficient mu(x, side): mu_nominal except on strips.

    strips: sequence of (x_start, x_end, side, mu), side 'l' or 'r' (the side of the
    vehicle's wheels); a wheel whose ground x lies in [x_start, x_end) on that side
    sees mu. The first matching strip wins (tables.mu_at).
    """

    def __init__(self, mu_nominal: float, strips=()):
        for x0, x1, side, mu in strips:
            if side not in ("l", "r"):
                raise ValueError(f"strip side must be 'l' or 'r', not {side!r}")
            if not x1 > x0:
                raise ValueError(f"strip [{x0}, {x1}]: x_end must exceed x_start")
        self.mu_nominal = float(mu_nominal)
        self.strips = tuple((float(a), float(b), s, float(m)) for a, b, s, m in strips)
        n = max([1] + [sum(1 for s in self.strips if s[2] == side) for side in ("l", "r")])
        self._table = self.table(n)

    def table(self, capacity: int = tables.ADHESION_STRIPS) -> tables.AdhesionTable:
        """The parameter table of the map (tables.adhesion_table)."""
        return tables.adhesion_table(self.mu_nominal, self.strips, capacity)

    def mu(self, x: float, side: str) -> float:
        return tables.mu_at(x, side, self._table, FLOAT64)
