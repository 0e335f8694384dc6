"""Modelled VCU of the DEP under test: pedal -> left/right DM torque commands.

  1. total demand T = pedal * 2 dm_torque_max;
  2. split: T_l = T/2 - dT/2, T_r = T/2 + dT/2 with the optional direct-yaw-moment
     term dT = vcu.yaw_moment_gain (r_ref - r) (more torque on the right yaws the car
     to the left, see vehicle.py); off with the default gain 0 (equal split);
  3. anti-slip, per front wheel: when |lambda| exceeds the onset
         lambda_on = vcu.slip_ratio_max - dm_torque_max / vcu.anti_slip_gain,
     the torque magnitude on that side is reduced by vcu.anti_slip_gain
     (|lambda| - lambda_on), towards zero and never past it;
  4. each command clipped to +-dm_torque_max.

The onset is placed so that the cut reaches dm_torque_max, i.e. removes any command,
at |lambda| = slip_ratio_max: a wheel that cannot carry the demanded torque settles
where the remaining torque equals what the tyre transmits, which is always below
slip_ratio_max (0.2, the paper's bound). A cut starting at slip_ratio_max itself (a
plain proportional regulator) would settle at slip_ratio_max + excess / gain, above
the bound. The configuration must therefore have anti_slip_gain = 0 (anti-slip off) or
anti_slip_gain >= dm_torque_max / slip_ratio_max (checked in params).

Stateless: the slip ratios are the vehicle model's (or an estimator's) of the last
sample.
"""
from __future__ import annotations

from .driver import yaw_rate_gain
from .params import PlantParams


def _anti_slip(torque: float, slip: float, p: PlantParams) -> float:
    excess = abs(slip) - p.anti_slip_onset
    if excess <= 0.0:
        return torque
    if abs(slip) >= p.slip_ratio_max:
        return 0.0                       # the full cut, exactly (no rounding residue)
    cut = p.anti_slip_gain * excess
    if torque > 0.0:
        return torque - cut if torque > cut else 0.0
    return torque + cut if -torque > cut else 0.0


def torque_split(pedal: float, slip_ratio_fl: float, slip_ratio_fr: float, yaw_rate: float,
                 yaw_rate_ref: float, p: PlantParams) -> tuple[float, float]:
    """(T_l, T_r) DM torque commands, N m."""
    t_max = p.dm_torque_max
    total = pedal * 2.0 * t_max
    dt_yaw = p.yaw_moment_gain * (yaw_rate_ref - yaw_rate)
    t_l = _anti_slip(0.5 * (total - dt_yaw), slip_ratio_fl, p)
    t_r = _anti_slip(0.5 * (total + dt_yaw), slip_ratio_fr, p)
    t_l = t_max if t_l > t_max else (-t_max if t_l < -t_max else t_l)
    t_r = t_max if t_r > t_max else (-t_max if t_r < -t_max else t_r)
    return t_l, t_r


def yaw_rate_reference(vx: float, delta: float, p: PlantParams) -> float:
    """Desired yaw rate for the yaw-moment term, rad/s: the steady-state response
    r = V_x delta / (l + k V_x^2) of the weakly understeering vehicle the driver model
    assumes ((10) divided by V_x), with V_x kept >= 0."""
    return yaw_rate_gain(vx if vx > 0.0 else 0.0, p) * delta
