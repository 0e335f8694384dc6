"""Road: ISO 3888-1 double-lane-change centreline, lane-change paths, adhesion map."""
import math

import pytest

from dynogen.plant.road import AdhesionMap, Path, dlc_path, lane_change_path

START = 40.0
SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0)      # ISO 3888-1 section lengths, m
OFFSET = 3.5


def test_dlc_geometry():
    path = dlc_path(START, OFFSET)
    x1 = START + SECTIONS[0]
    x2 = x1 + SECTIONS[1]
    x3 = x2 + SECTIONS[2]
    x4 = x3 + SECTIONS[3]
    x5 = x4 + SECTIONS[4]
    for x in (-100.0, 0.0, START, x1 - 1e-9):                 # entry lane and run-up
        assert path.lateral(x) == 0.0 and path.heading(x) == 0.0
    for k in range(101):                                      # the whole offset lane
        x = x2 + SECTIONS[2] * k / 100
        assert path.lateral(x) == pytest.approx(OFFSET, abs=1e-12)
    for x in (x4, x4 + 1.0, x5, x5 + 200.0):                  # exit lane and run-out
        assert path.lateral(x) == pytest.approx(0.0, abs=1e-12)
        assert path.heading(x) == pytest.approx(0.0, abs=1e-12)
    assert path.lateral(x1 + SECTIONS[1] / 2) == pytest.approx(OFFSET / 2)   # cosine midpoint
    assert path.lateral(x3 + SECTIONS[3] / 2) == pytest.approx(OFFSET / 2)
    assert path.heading(x1 + SECTIONS[1] / 2) == pytest.approx(math.atan(OFFSET * math.pi / (2 * SECTIONS[1])))
    assert path.heading(x3 + SECTIONS[3] / 2) == pytest.approx(-math.atan(OFFSET * math.pi / (2 * SECTIONS[3])))


def test_dlc_path_is_continuous_with_continuous_heading():
    path = dlc_path(START)
    h = 2e-3
    max_slope = OFFSET * math.pi / (2 * min(SECTIONS[1], SECTIONS[3]))       # cosine blend
    max_curv = OFFSET * math.pi ** 2 / (2 * min(SECTIONS[1], SECTIONS[3]) ** 2)
    xs = [START - 5.0 + k * h for k in range(int((sum(SECTIONS) + 10.0) / h))]
    ys = [path.lateral(x) for x in xs]
    ths = [path.heading(x) for x in xs]
    worst_slope = worst_turn = worst_mismatch = 0.0
    for k in range(1, len(xs)):
        slope = (ys[k] - ys[k - 1]) / h
        worst_slope = max(worst_slope, abs(slope))
        worst_turn = max(worst_turn, abs(ths[k] - ths[k - 1]) / h)
        # the heading is the direction of the path: tan(heading) = dy/dx
        worst_mismatch = max(worst_mismatch, abs(math.tan(0.5 * (ths[k] + ths[k - 1])) - slope))
    assert worst_slope <= max_slope * (1 + 1e-9)            # no jump in y
    assert worst_slope > 0.99 * max_slope
    assert worst_turn <= max_curv * 1.01                    # no jump in the heading
    assert worst_mismatch < 1e-5


def test_dlc_default_offset_is_the_iso_value():
    assert dlc_path(0.0).lateral(15.0 + 30.0 + 10.0) == pytest.approx(3.5)


def test_lane_change_path():
    path = lane_change_path([(10.0, 30.0, 3.5), (50.0, 60.0, -1.0)])
    assert path.lateral(0.0) == 0.0
    assert path.lateral(20.0) == pytest.approx(1.75)
    assert path.lateral(40.0) == pytest.approx(3.5)
    assert path.lateral(55.0) == pytest.approx(1.25)
    assert path.lateral(100.0) == pytest.approx(-1.0)
    assert path.heading(40.0) == 0.0 and path.heading(55.0) < 0.0
    assert lane_change_path([]).lateral(12.0) == 0.0
    with pytest.raises(ValueError):
        lane_change_path([(10.0, 5.0, 1.0)])
    with pytest.raises(ValueError):
        lane_change_path([(10.0, 30.0, 1.0), (20.0, 40.0, 0.0)])
    with pytest.raises(ValueError):
        Path([(0.0, 10.0, 1.0, 2.0)], y_initial=0.0)          # would jump at x = 0


def test_adhesion_map_split_mu():
    amap = AdhesionMap(0.4, [(40.0, 80.0, "l", 0.03)])
    assert amap.mu(39.99, "l") == 0.4
    assert amap.mu(40.0, "l") == 0.03
    assert amap.mu(79.9, "l") == 0.03
    assert amap.mu(80.0, "l") == 0.4
    assert amap.mu(60.0, "r") == 0.4
    with pytest.raises(ValueError):
        AdhesionMap(0.4, [(0.0, 1.0, "left", 0.1)])
