"""Scenario data as parameter tables (dynogen.plant.tables): the lookups give the bits of
the former plain-Python interpolation (bisect over the corner points, Python's %), and
the generated C gives the bits of the Python lookups (tests/data/tables_probe.py, the
drive-cycle tables plus adhesion strips), at every corner point, strip edge and wrap.
"""
from __future__ import annotations

import bisect
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dynogen.config import load_config
from dynogen.ops import FLOAT64
from dynogen.plant import tables
from dynogen.plant.road import AdhesionMap, Path as RoadPath, dlc_path, lane_change_path
from dynogen.scenarios.definitions import SCENARIOS, build_scenario

import model_gates as G

CFG = load_config()

_spec = importlib.util.spec_from_file_location(
    "tables_probe", Path(__file__).parent / "data" / "tables_probe.py")
probe = importlib.util.module_from_spec(_spec)
sys.modules["tables_probe"] = probe
_spec.loader.exec_module(probe)


# the former implementations (plain Python, bisect), as references of the semantics
def speed_reference(profile, t):
    tau = t + profile.phase
    if profile.periodic:
        tau = tau % profile.times[-1]
    if tau <= profile.times[0]:
        return profile.speeds[0], 0.0
    if tau >= profile.times[-1]:
        return profile.speeds[-1], 0.0
    i = bisect.bisect_right(profile.times, tau) - 1
    t0, t1 = profile.times[i], profile.times[i + 1]
    v0, v1 = profile.speeds[i], profile.speeds[i + 1]
    slope = (v1 - v0) / (t1 - t0)
    return v0 + slope * (tau - t0), slope


def path_reference(path, x):
    """(y, slope) with the bisect segment search and the same cos/sin (the portable ones)."""
    i = bisect.bisect_right([s[0] for s in path.transitions], x) - 1
    if i < 0:
        return path.y_initial, 0.0
    x0, x1, y0, y1 = path.transitions[i]
    if x >= x1:
        return y1, 0.0
    s, c = FLOAT64.sincos(math.pi * (x - x0) / (x1 - x0))
    return (y0 + (y1 - y0) * 0.5 * (1.0 - c),
            (y1 - y0) * 0.5 * math.pi / (x1 - x0) * s)


def mu_reference(strips, nominal, x, side):
    for x0, x1, s, m in strips:
        if s == side and x0 <= x < x1:
            return m
    return nominal


def _bits(a, b) -> bool:
    return np.float64(a).tobytes() == np.float64(b).tobytes()


@pytest.mark.parametrize("name", SCENARIOS)
def test_speed_lookup_is_the_former_interpolation_to_the_bit(name):
    prof = build_scenario(name, CFG).speed
    ts = CFG.controller.sample_time
    times = [k * ts for k in range(0, int(round(420.0 / ts)), 37)]
    times += [tc - prof.phase + d for tc in prof.times for d in (0.0, 1e-9, -1e-9)
              if tc - prof.phase + d >= 0.0]
    times += [tc - prof.phase + prof.times[-1] for tc in prof.times]      # the next period
    for t in times:
        got, want = prof.at(t), speed_reference(prof, t)
        assert _bits(got[0], want[0]) and _bits(got[1], want[1]), t
    table = prof.table(tables.SPEED_POINTS)                               # padded: the same bits
    for t in times[::7]:
        assert tables.speed_at(t, table, FLOAT64) == prof.at(t)


@pytest.mark.parametrize("path", [dlc_path(40.0), lane_change_path([(30.0, 70.0, 3.5)]),
                                  build_scenario("drive-cycle", CFG).path, RoadPath([], 1.5)],
                         ids=["dlc", "split-mu", "drive-cycle", "straight"])
def test_path_lookup_is_the_former_interpolation_to_the_bit(path):
    xs = list(np.linspace(-20.0, 400.0, 4001))
    xs += [v + d for seg in path.transitions for v in seg[:2] for d in (0.0, 1e-9, -1e-9)]
    padded = path.table(tables.PATH_SEGMENTS)
    for x in xs:
        want = path_reference(path, x)
        got = path.lookup(x)
        assert _bits(got[0], want[0]) and _bits(got[1], want[1]), x
        assert tables.path_at(x, padded, FLOAT64) == got
        assert path.lateral(x) == got[0] and path.heading(x) == FLOAT64.atan(got[1])


def test_adhesion_lookup_is_the_former_map():
    amap = AdhesionMap(0.4, probe.STRIPS)
    for x in list(np.linspace(-10.0, 200.0, 2101)) + [40.0, 80.0, 100.0, 120.0, 60.0, 150.0]:
        for side in "lr":
            assert amap.mu(x, side) == mu_reference(probe.STRIPS, 0.4, x, side)


def test_tables_refuse_what_does_not_fit():
    with pytest.raises(tables.CapacityError):
        tables.speed_table(list(range(tables.SPEED_POINTS + 1)), [0.0] * (tables.SPEED_POINTS + 1))
    with pytest.raises(tables.CapacityError):
        tables.path_table([(i, i + 0.5, 0.0, 0.0) for i in range(tables.PATH_SEGMENTS + 1)], 0.0)
    with pytest.raises(tables.CapacityError):
        tables.adhesion_table(0.4, [(i, i + 0.5, "l", 0.1) for i in range(tables.ADHESION_STRIPS + 1)])


def _probe_rows():
    prof = build_scenario("drive-cycle", CFG)
    rng = np.random.default_rng(3)
    xs = list(rng.uniform(-20.0, 400.0, 1500))
    xs += [v + d for seg in prof.path.transitions for v in seg[:2] for d in (0.0, 1e-9, -1e-9)]
    xs += [v for s in probe.STRIPS for v in s[:2]] + [math.inf, -math.inf, math.nan]
    ts = list(rng.uniform(0.0, 500.0, len(xs)))
    ts[:len(prof.speed.times)] = [tc - prof.speed.phase + prof.speed.times[-1]
                                  for tc in prof.speed.times]
    return list(zip(xs, ts))


@pytest.mark.filterwarnings("ignore:invalid value encountered")
def test_generated_lookups_equal_the_python_lookups_bit_for_bit(tmp_path):
    c_dir = G.generate_c(probe.MODEL, CFG, tmp_path / "c", ("f64",))
    ffi, lib, iface = G.load(probe.MODEL, CFG, c_dir, "f64", tmp_path)
    params = probe.MODEL.params_from_config(CFG)
    rows = _probe_rows()
    with np.errstate(all="ignore"):
        ref = G.run_python(probe.MODEL, iface, "f64", params, rows)
    got = G.run_c(ffi, lib, probe.MODEL, iface, "f64", params, rows)
    assert G.same_bits(ref, got, "f64", G.column_names(iface)) == []
    assert G.gate_objects(probe.MODEL, c_dir, "gcc", tmp_path) == []
