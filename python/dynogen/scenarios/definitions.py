"""The paper's three test conditions (Section V-B), built from the bench configuration.

- `dlc`: ISO 3888-1 double lane change at a constant 20 km/h on mu = 0.4 (Fig. 9).
- `split-mu`: a lane change from 20 km/h on a bisectional road whose left side drops
  from mu = 0.4 to 0.03 for x in 40-80 m, accelerating over the strip so that the
  left driven wheel slides; the VCU's anti-slip is active (Fig. 10).
- `drive-cycle`: one ECE-15 urban cycle with lane changes from 28 to 55 s (Fig. 11).
  ECE-15 idles from 28 s to 49 s of its own time, so the scenario starts the
  (periodic) cycle at its second `cycle_phase` = 33: scenario 28-55 s is then the 32 km/h cruise of
  the cycle's second hill, and one full 195 s period is still driven (wrapping).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cached_property
from importlib import resources

from ..config import BenchConfig
from ..ops import FLOAT64
from ..plant import tables
from ..plant.road import AdhesionMap, Path, dlc_path, lane_change_path

KMH = 1.0 / 3.6

SCENARIOS = ("dlc", "split-mu", "drive-cycle")



@dataclass(frozen=True)
class SpeedProfile:
    """Piecewise-linear reference speed v(t), optionally periodic with a phase."""
    times: tuple[float, ...]
    speeds: tuple[float, ...]
    phase: float = 0.0
    periodic: bool = False

    def table(self, capacity: int | None = None) -> tables.SpeedTable:
        """The parameter table of the profile (plant.tables.speed_table), padded to
        `capacity` (default: its own length)."""
        return tables.speed_table(self.times, self.speeds, self.phase, self.periodic,
                                  len(self.times) if capacity is None else capacity)

    @cached_property
    def _table(self) -> tables.SpeedTable:
        return self.table()

    def at(self, t: float) -> tuple[float, float]:
        """(v_ref, dv_ref/dt) at scenario time t (plant.tables.speed_at: the lookup of the
        DVRRT model)."""
        return tables.speed_at(t, self._table, FLOAT64)

    def distance(self, t_end: float, dt: float = 0.01) -> float:
        """Distance covered from t = 0 to t_end (trapezoidal, for placing path features)."""
        n = max(1, int(round(t_end / dt)))
        h = t_end / n
        total = 0.0
        v_prev = self.at(0.0)[0]
        for k in range(1, n + 1):
            v = self.at(k * h)[0]
            total += 0.5 * (v_prev + v) * h
            v_prev = v
        return total


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float
    speed: SpeedProfile
    path: Path
    adhesion: AdhesionMap
    vx0: float


def ece15_profile() -> SpeedProfile:
    text = resources.files("dynogen.scenarios").joinpath("ece15.csv").read_text("utf-8")
    rows = [r for r in csv.reader(line for line in text.splitlines() if not line.startswith("#"))]
    times, speeds = [], []
    for row in rows[1:]:
        times.append(float(row[0]))
        speeds.append(float(row[1]) * KMH)
    return SpeedProfile(tuple(times), tuple(speeds))


def build_scenario(name: str, cfg: BenchConfig) -> Scenario:
    sc, mu = cfg.scenarios, cfg.tyre.mu_nominal
    if name == "dlc":
        v = sc.dlc_speed * KMH
        return Scenario(name, sc.dlc_duration, SpeedProfile((0.0, 1.0), (v, v)),
                        dlc_path(sc.dlc_start, sc.cycle_lane_offset), AdhesionMap(mu, ()), v)
    if name == "split-mu":
        v = sc.split_mu_speed * KMH
        turn_end = sc.split_mu_turn_start + (sc.split_mu_end - sc.split_mu_start)
        path = lane_change_path([(sc.split_mu_turn_start, turn_end, sc.cycle_lane_offset)])
        strip = (sc.split_mu_start, sc.split_mu_end, "l", sc.split_mu_low)
        t0, t1 = sc.split_mu_acceleration_start, sc.split_mu_acceleration_start + sc.split_mu_acceleration_duration
        v1 = v + sc.split_mu_acceleration * sc.split_mu_acceleration_duration
        speed = SpeedProfile((0.0, t0, t1, t1 + 1.0), (v, v, v1, v1))
        return Scenario(name, sc.split_mu_duration, speed, path, AdhesionMap(mu, (strip,)), v)
    if name == "drive-cycle":
        base = ece15_profile()
        speed = SpeedProfile(base.times, base.speeds, phase=sc.cycle_phase, periodic=True)
        slot = (sc.cycle_lane_change_end - sc.cycle_lane_change_start) / sc.cycle_lane_changes
        changes = []
        for i in range(sc.cycle_lane_changes):
            t0 = sc.cycle_lane_change_start + i * slot
            y_to = sc.cycle_lane_offset if i % 2 == 0 else 0.0
            changes.append((speed.distance(t0), speed.distance(t0 + sc.cycle_lane_change_share * slot), y_to))
        return Scenario(name, base.times[-1], speed, lane_change_path(changes),
                        AdhesionMap(mu, ()), speed.at(0.0)[0])
    raise ValueError(f"unknown scenario {name!r}: expected one of {', '.join(SCENARIOS)}")
