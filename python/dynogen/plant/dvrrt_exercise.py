"""What exercises every decision of the DVRRT model: long drives and full tables.

The DVRRT's decisions are reached by where the vehicle is and how it is driven, not by
one sample's inputs: a table entry is selected only when the time or the position has
passed its breakpoint, a tyre saturates only under a large torque held long enough, the
standstill guards only once the vehicle has stopped. The generic vector set (short
random sequences from reset) reaches few of them. This module gives the model
(`dvrrt.MODEL`):

- `drive_parts`: long DM-torque sequences from reset (rows t_dm_l, t_dm_r): a steady
  drive that rolls through the tables' breakpoints, full drive then full braking through
  standstill into reversing, opposite torques on the two sides, and random levels held
  for a while;
- `coverage_params`: parameter sets whose tables use every entry within those drives
  (the generated C takes the tables as parameters, so the same code runs them): speed
  breakpoints every 0.1 s, once and repeating, lane changes every 6 m, adhesion strips
  every 8 m on each side, starting at 15 m/s (the scenarios' own tables use fewer
  entries; they add no decision these do not reach); and an extreme vehicle (wide lane
  changes at walking pace, a large steering limit, a tall load transfer, a tight slip
  limit) for the tyres' and clamps' far branches. The reset's lookups (the driver's
  first command, at t = 0 from the origin) see one point of each table per parameter
  set, so the sets also put every breakpoint behind the start, the path off to the
  side, and the vehicle rolling backwards.

The steady drive has a fixed length (it must last long enough to pass every table
entry); `scale` shortens the others, to 2000 samples at least.

`coverage_params` also gives corner sets, each with its own short drive (the campaign
runs it instead of the vector set), for the guards no drive of a normal vehicle reaches.
Each changes configuration fields only within the schema's ranges (checked by
`configured`), with a chosen start and scenario tables:
- the reset's driver inside a steep lane change (cos of the path heading below the
  0.1 floor, the blend and slope of a transition), with no integral headroom
  (driver.integral_limit = 0) and a reference far above the speed; and the reset at
  rest (the pedal's no-braking-at-rest fade), the path to the right (the lower wheel
  angle clip), the reference below the speed;
- the periodic speed profile's exact remainder at its corners: a time just below a
  multiple of the period whose quotient rounds up (the remainder below 0, put back),
  and a time a hair below 0 (the remainder rounds to the period itself, taken off);
- tyre.slip_ratio_limit = 1, the limit's upper end: a locked or backwards-turning wheel
  (lambda <= -1) reaches the pole guard 1 + lambda <= 0 of Dugoff's unsaturated branch;
  the rear wheels, undriven, do so on a slick strip while the car goes from rolling
  backwards to forwards (they keep turning backwards: lambda < -1 is clipped);
- a slick road (tyre.mu_nominal = 1e-17): the cancelled saturated branch of (14) then
  gives dFx/dlambda a rounding error larger than its value, a little below 0, and the
  wheel integrator's clip of dFx/domega at 0 acts (the exact derivative is never
  negative; in floating point it is for mu Fz about 1e-16 of Cx |lambda|);
- spinning at standstill with the rear on a slick strip and tyre.slip_speed_floor =
  0.1 m/s: rear slip angles beyond atan 2.44 on both rear wheels, atan's last
  reduction ranges.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .. import elementary
from ..ops import FLOAT64
from . import tables

#: samples of each long drive (4 s at 2 kHz: past the last entry of the full tables)
DRIVE_SAMPLES = 8000
SPEED_STEP = 0.1          # s between the full speed table's breakpoints
LANE_SPACING = 6.0        # m between the full path's transitions
LANE_LENGTH = 4.0         # m of each transition
LANE_OFFSET = 0.5         # m, the transitions' lateral step (the driver follows, still rolling)
STRIP_SPACING = 8.0       # m between the adhesion strips of one side
STRIP_LENGTH = 4.0        # m of each strip
DRIVE_SPEED = 15.0        # m/s at reset: the drives pass every entry within DRIVE_SAMPLES
#: the extreme vehicle: wide lane changes at walking pace steer the front wheels to large
#: slip angles, a tall load transfer lifts wheels, a tight slip limit is reached braking
EXTREME_LANE_OFFSET = 4.0
EXTREME_SPEED = 3.0
EXTREME_STEERING = 1.3
EXTREME_TRANSFER = 20.0
EXTREME_SLIP_LIMIT = 0.05
ICE_MU = 0.02             # the rear slides: atan's far reduction ranges
REVERSE_SPEED = -3.0      # m/s: the standstill guards and the resistance's sign at reset
CORNER_SAMPLES = 2000     # samples of a corner set's drive (1000 reach its decisions)
RESET_SAMPLES = 40        # samples of a reset corner set's drive
SLICK_MU = 1e-17          # the slick road: mu Fz far below Cx |lambda| times the precision
SLICK_STRIP_MU = 0.01     # the rear wheels' strip while the front ones grip
FINE_FLOOR = 0.1          # m/s, tyre.slip_speed_floor of the standstill spin
STEEP_RISE = 40.0         # m over a 4 m transition: path slope up to 15.7 (cos 0.064)


def drive_parts(cfg, seed: int, scale: float) -> list[tuple[str, np.ndarray]]:
    """The long drives (module docstring), inputs in dvrrt.INPUTS order."""
    from .dvrrt import params_from_config
    t_max = float(params_from_config(cfg)["dm_torque_max"])
    rng = np.random.default_rng(seed + 17)
    n = max(2000, int(DRIVE_SAMPLES * min(1.0, 2.0 * scale)))    # the other drives

    def both(level: float, count: int) -> np.ndarray:
        return np.full((count, 2), level)

    parts = [("steady drive at a fifth of the DM torque", both(0.2 * t_max, DRIVE_SAMPLES)),
             ("full torque, then full braking through standstill into reverse",
              np.vstack([both(t_max, n // 4), both(-t_max, n - n // 4)])),
             ("opposite torques on the two sides: the vehicle spins",
              np.column_stack([np.full(n, t_max), np.full(n, -t_max)])),
             ("full braking from the start, then full torque",
              np.vstack([both(-t_max, n // 2), both(t_max, n - n // 2)]))]
    rows = []
    while len(rows) < n // 2:
        level = rng.uniform(-t_max, t_max, 2)
        rows += [level] * int(rng.integers(50, 501))
    parts.append(("random torque levels held 50-500 samples", np.array(rows)))
    return parts


def full_tables(params: dict, periodic: bool, lane_offset: float = LANE_OFFSET,
                behind: bool = False, end_offset: bool = False) -> dict:
    """`params` with tables that use every entry of their capacity within a drive;
    behind: every breakpoint already passed at the reset (the speed profile's time
    starts past its end, the lane changes lie behind the start); end_offset: the last
    lane change ends at the offset, not back on the centre."""
    n_speed = len(params["speed_t"])
    times = [SPEED_STEP * (i + 1) for i in range(n_speed)]
    speeds = [5.0 if i % 2 == 0 else 25.0 for i in range(n_speed)]
    # periodic: the reset's time inside the profile, past half of it (the remainder's
    # floor rounds up there and is corrected)
    phase = times[-1] + 1.0 if behind else (0.64 * times[-1] if periodic else 0.0)
    speed = tables.speed_table(times, speeds, phase=phase, periodic=periodic, capacity=n_speed)
    n_path = len(params["path_x0"])
    start = -(5.0 + LANE_SPACING * n_path) if behind else 5.0
    transitions, y = [], 0.0
    for i in range(n_path):
        x0 = start + LANE_SPACING * i
        y1 = lane_offset if i % 2 == (1 if end_offset else 0) else 0.0
        transitions.append((x0, x0 + LANE_LENGTH, y, y1))
        y = y1
    path = tables.path_table(transitions, 0.0, capacity=n_path)
    n_strips = len(params["mu_l_x0"])
    strips = []
    for i in range(n_strips):
        x0 = 3.0 + STRIP_SPACING * i
        strips.append((x0, x0 + STRIP_LENGTH, "l", 0.3))
        strips.append((x0 + STRIP_LENGTH, x0 + 2.0 * STRIP_LENGTH, "r", 0.5))
    adhesion = tables.adhesion_table(params["mu_nominal"], strips, capacity=n_strips)
    return dict(params, vx0=DRIVE_SPEED, **speed.params(), **path.params(), **adhesion.params())


def coverage_params(cfg) -> list[tuple[str, str, dict]]:
    """The coverage campaign's parameter sets of the DVRRT model (module docstring)."""
    from .dvrrt import params_from_config
    base = params_from_config(cfg)
    out = [("every table entry", f"speed breakpoints every {SPEED_STEP:g} s, lane changes "
            f"every {LANE_SPACING:g} m, adhesion strips every {STRIP_SPACING:g} m",
            full_tables(base, periodic=False)),
           ("every table entry, repeating speed profile",
            "the same tables, the speed profile periodic with a phase",
            full_tables(base, periodic=True)),
           ("every table entry behind the start", "the same tables, every breakpoint "
            "passed at the reset (the reset's lookups take every entry)",
            full_tables(base, periodic=False, behind=True)),
           ("extreme vehicle", f"the full tables with {EXTREME_LANE_OFFSET:g} m lane changes "
            f"at {EXTREME_SPEED:g} m/s, steering limit {EXTREME_STEERING:g} rad, load transfer "
            f"x{EXTREME_TRANSFER:g} (wheels lift), slip ratio limit {EXTREME_SLIP_LIMIT:g}",
            dict(full_tables(base, periodic=False, lane_offset=EXTREME_LANE_OFFSET),
                 vx0=EXTREME_SPEED, steering_angle_max=EXTREME_STEERING,
                 kx=EXTREME_TRANSFER * base["kx"], ky_f=EXTREME_TRANSFER * base["ky_f"],
                 ky_r=EXTREME_TRANSFER * base["ky_r"], slip_ratio_limit=EXTREME_SLIP_LIMIT)),
           ("extreme vehicle off the path", "the extreme vehicle with every breakpoint "
            f"behind the start and the path {EXTREME_LANE_OFFSET:g} m to the side (the first "
            "command steers to the limit)",
            dict(full_tables(base, periodic=False, lane_offset=EXTREME_LANE_OFFSET, behind=True,
                             end_offset=True),
                 vx0=EXTREME_SPEED, steering_angle_max=EXTREME_STEERING,
                 slip_ratio_limit=EXTREME_SLIP_LIMIT)),
           ("extreme vehicle off the path on ice", f"the same on adhesion {ICE_MU:g}: the "
            "rear slides (slip angles beyond 60 degrees)",
            dict(full_tables(base, periodic=False, lane_offset=EXTREME_LANE_OFFSET, behind=True,
                             end_offset=True),
                 vx0=EXTREME_SPEED, steering_angle_max=EXTREME_STEERING,
                 slip_ratio_limit=EXTREME_SLIP_LIMIT, mu_nominal=ICE_MU)),
           ("reversing", f"the full tables, rolling backwards at {REVERSE_SPEED:g} m/s at "
            "the reset", dict(full_tables(base, periodic=False), vx0=REVERSE_SPEED))]
    return out + corner_params(cfg)


def configured(cfg, changes: dict) -> dict:
    """The DVRRT parameters of `cfg` with configuration fields changed
    ({"section.key": value}); ValueError if a value lies outside the field's range in the
    configuration schema (the corner sets stay valid configurations)."""
    from .dvrrt import params_from_config
    for key, value in changes.items():
        section, name = key.split(".")
        part = getattr(cfg, section)
        meta = next(f.metadata for f in dataclasses.fields(part) if f.name == name)
        lo, hi = meta["lo"], meta["hi"]
        if (value <= lo if meta["lo_open"] else value < lo) or value > hi:
            raise ValueError(f"{key} = {value!r} lies outside its range "
                             f"{'(' if meta['lo_open'] else '['}{lo}, {hi}]")
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(part, **{name: value})})
    return params_from_config(cfg)


def _rounds_up(x: float, period: float) -> bool:
    """Whether the remainder of `elementary.fmod_positive` comes out below 0 at x: the
    quotient x / period rounds up to an integer (x just below a multiple of it)."""
    q = elementary.floor(x / period, FLOAT64)
    return x - q * period < 0.0


def _phase_rounding_up(period: float) -> float:
    """A time just below a multiple of `period` whose quotient by it rounds up."""
    for multiple in range(1, 1000):
        x = multiple * period
        for _ in range(8):
            x = float(np.nextafter(x, 0.0))
            if _rounds_up(x, period):
                return x
    raise ValueError(f"no time rounding up found for the period {period!r}")


def _remainder_corners(ts: float, samples: int) -> tuple[float, float, int]:
    """(period, phase, n) of a periodic speed profile whose sample times k ts + phase
    pass both corners of the remainder within n <= `samples` samples: one sample after
    the reset the time is -ulp(ts) (phase = -(ts + ulp(ts))), a hair below 0, which the
    remainder puts back to the period itself (taken off again: 0); and a later sample
    time lies just below a multiple of the period and rounds up. The period is a
    multiple of ts of at least 4 ts, so ulp(ts) is below half an ulp of it."""
    phase = -float(np.nextafter(ts, 1.0))
    for j in range(4, 65):
        period = j * ts
        for k in range(1, samples):
            if _rounds_up((k + 1.0) * ts + phase, period):   # the driver of step k
                return period, phase, k + 2
    raise ValueError(f"no period of the speed profile passes both corners for ts = {ts!r}")


def corner_params(cfg) -> list[tuple[str, str, dict, list]]:
    """The corner sets of the module docstring: (name, description, params, drives)."""
    base = configured(cfg, {})
    ts, t_max = base["ts"], base["dm_torque_max"]
    n_speed, n_path, n_strips = len(base["speed_t"]), len(base["path_x0"]), len(base["mu_l_x0"])

    def speed(v: float, period: float, phase: float) -> dict:
        return tables.speed_table([0.0, period], [v, v], phase=phase, periodic=True,
                                  capacity=n_speed).params()

    def path(transitions, y_initial: float = 0.0) -> dict:
        return tables.path_table(transitions, y_initial, capacity=n_path).params()

    def adhesion(nominal: float, strips) -> dict:
        return tables.adhesion_table(nominal, strips, capacity=n_strips).params()

    def hold(label: str, left: float, right: float, n: int) -> list:
        return [(label, np.column_stack([np.full(n, left), np.full(n, right)]))]

    coast = hold("no torque", 0.0, 0.0, RESET_SAMPLES)
    period = 3.2
    preview = DRIVE_SPEED * base["preview_time"]          # x of the reset's preview point
    steep = (preview - 2.0, preview + 2.0, 0.0, STEEP_RISE)
    corner_period, corner_phase, corner_samples = _remainder_corners(ts, CORNER_SAMPLES)
    rear_slick = [(-1e3, 0.0, side, SLICK_STRIP_MU) for side in "lr"]
    return [
        ("reset in a steep lane change",
         f"at {DRIVE_SPEED:g} m/s the preview point mid-way up a {STEEP_RISE:g} m rise, "
         "driver.integral_limit = 0, the reference 25 m/s at a profile time that rounds up",
         dict(configured(cfg, {"driver.integral_limit": 0.0}), vx0=DRIVE_SPEED,
              **speed(25.0, period, _phase_rounding_up(period)), **path([steep])), coast),
        ("reset at rest", "at half the slip speed floor with the reference 0 m/s, the path "
         f"{EXTREME_LANE_OFFSET:g} m to the right, driver.integral_limit = 0, the profile "
         "time -1e-300 s",
         dict(configured(cfg, {"driver.integral_limit": 0.0}), vx0=0.5 * base["slip_speed_floor"],
              **speed(0.0, period, -1e-300), **path([], -EXTREME_LANE_OFFSET)), coast),
        ("speed remainder corners", f"a periodic profile of period {corner_period:g} s, "
         f"phase {corner_phase:.17g} s (the sample times pass a hair below 0 and just below "
         "a multiple of the period)",
         dict(base, **speed(DRIVE_SPEED, corner_period, corner_phase)),
         hold("no torque", 0.0, 0.0, corner_samples)),
        ("slip limit 1, rolling backwards, rear on a slick strip",
         "tyre.slip_ratio_limit = 1, at -2 m/s, grip 0.9 ahead of x = 0 and 1e-6 behind "
         "(the rear wheels), full torque",
         dict(configured(cfg, {"tyre.slip_ratio_limit": 1.0}), vx0=-2.0,
              **adhesion(1e-6, [(0.0, 1e9, side, 0.9) for side in "lr"])),
         hold("full torque", t_max, t_max, CORNER_SAMPLES)),
        ("slick road, slip limit 1", f"tyre.mu_nominal = {SLICK_MU:g}, "
         "tyre.slip_ratio_limit = 1, full braking (the wheels turn backwards)",
         configured(cfg, {"tyre.mu_nominal": SLICK_MU, "tyre.slip_ratio_limit": 1.0}),
         hold("full braking", -t_max, -t_max, CORNER_SAMPLES)),
        ("spin at standstill, rear on a slick strip",
         f"tyre.slip_speed_floor = {FINE_FLOOR:g} m/s, at rest, grip 0.9 with "
         f"{SLICK_STRIP_MU:g} behind x = 0, opposite full torques",
         dict(configured(cfg, {"tyre.slip_speed_floor": FINE_FLOOR}), vx0=0.0,
              **adhesion(0.9, rear_slick)),
         hold("opposite full torques", t_max, -t_max, CORNER_SAMPLES)),
    ]
