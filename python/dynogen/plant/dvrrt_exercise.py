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
"""
from __future__ import annotations

import numpy as np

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
    return out
