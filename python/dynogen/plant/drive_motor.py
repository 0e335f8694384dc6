"""Drive motors (DM) of the DEP under test, modelled as torque sources.

The MCU's torque loop is a first-order lag with time constant
driveline.dm_torque_time_constant, discretised exactly for a command held over the
step (zero-order hold):
    T(k+1) = T_c + (T(k) - T_c) exp(-dt / tau),
where the effective command T_c is the command clipped to +-dm_torque_max and set to
zero if it would motor the machine (torque in the direction of rotation) at or beyond
dm_speed_max. Generating (braking) torque stays available at any speed.
"""
from __future__ import annotations

import math

from .params import PlantParams


def dm_torque_step(torque: float, torque_cmd: float, speed: float, p: PlantParams,
                   dt: float) -> float:
    """DM air-gap torque after dt (N m) from the torque now, the command and the shaft speed (rad/s)."""
    t_max = p.dm_torque_max
    cmd = t_max if torque_cmd > t_max else (-t_max if torque_cmd < -t_max else torque_cmd)
    if abs(speed) >= p.dm_speed_max and cmd * speed > 0.0:
        cmd = 0.0                                          # no motoring beyond top speed
    return cmd + (torque - cmd) * math.exp(-dt / p.dm_tau)  # exact first-order lag
