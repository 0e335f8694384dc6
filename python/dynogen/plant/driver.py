"""Preview driver model: speed control (6)-(8) and preview steering (9)-(11).

Longitudinal:
  * (6) feed-forward T_r: the resistance torque at the DMs, F_r R_w / (eta G) with F_r
    of (18) at the vehicle speed and the reference acceleration. The printed (6)
    divides F_r by R eta G, which is a force per metre, not a torque; the torque of
    (19) is used (and R_w for R, see params). Its aerodynamic term C_D A v^2 / 21.15
    takes v in km/h (converted to SI in params).
  * (7) read as the ideal PID K_p (e + sat(1/T_i integral e dt) + T_d de/dt): the
    integral torque K_p / T_i integral e dt is held inside +-driver.integral_limit
    (the sat() of (7)). In addition the integral is frozen while the pedal (8) is
    saturated in the direction of the error (conditional integration): the sat()
    alone still lets the integral fill up to its limit during a long saturated
    acceleration and overshoot afterwards (about 25 % on a 5 m/s speed step), the
    over-reaction the paper introduces sat() against.
  * (8) pedal = (T_error + T_r) / T_max clipped to [-1, 1], T_max = 2 dm_torque_max
    (the total DM capacity; the paper's speed-dependent capacity is not modelled).
    With electric braking only (the paper ignores friction brakes) a negative pedal
    is faded out linearly below tyre.slip_speed_floor, so a vehicle at rest is never
    driven backwards.
Lateral:
  * preview point at distance v_x T ahead along the current heading (the vehicle's
    predicted position without lateral motion); Delta y = distance from it to the
    path along the vehicle's lateral axis (path taken as straight with its local
    heading th near the preview point), i.e. the offset in the vehicle frame,
    (y_path - y_p) cos(th) / cos(psi - th), the denominator kept >= 0.1; with the path's
    slope s = tan(th): cos(th) = 1 / sqrt(1 + s^2), cos(psi - th) = cos(psi) cos(th) +
    sin(psi) s cos(th) (no trigonometric function of th);
  * (9) a_y* = 2 / T^2 (Delta y - v_y T); (10) G_ay = V_x^2 / (l + k V_x^2);
    (11) delta_steering = a_y* / G_ay i_steering; the front wheel angle is
    delta_steering / i_steering, clipped to +-driver.steering_angle_max.
  * v_x -> 0: (10) and the preview distance use max(v_x, tyre.slip_speed_floor).
"""
from __future__ import annotations

from typing import NamedTuple

from ..ops import FLOAT64
from .theoretical_load import resistance_torque

_MIN_PROJECTION = 0.1   # cos of the vehicle-to-path heading difference used in Delta y, floor


class DriverState(NamedTuple):
    integral: float     # integral torque of (7), inside +-integral_limit, N m
    error_prev: float   # speed error of the previous step, m/s (derivative term)


def initial_driver_state(error: float = 0.0, ops=FLOAT64) -> DriverState:
    """Zero integral; `error` is the speed error assumed for the previous step."""
    return DriverState(ops.const(0.0), ops.const(error))


def yaw_rate_gain(vx, p, ops=FLOAT64):
    """Steady-state yaw rate per front wheel angle of the weakly understeering vehicle
    the driver assumes, V_x / (l + k V_x^2), 1/s: (10) is G_ay = V_x * this."""
    return vx / (p.l + p.k_us * vx * vx)


def _clip(x, lim, ops):
    return ops.where(x > lim, lim, ops.where(x < -lim, -lim, x))


def driver_step(dstate: DriverState, vstate, v_ref, dv_ref, path, p, dt, ops=FLOAT64,
                sincos_psi=None):
    """One driver sample. Returns (DriverState, pedal in [-1, 1], front wheel angle rad).

    vstate: VehicleState; v_ref, dv_ref: reference speed (m/s) and its derivative
    (m/s^2); path: anything with `lookup(x, ops) -> (y, heading)` (road.Path,
    tables.PathTable; y and dy/dx); sincos_psi: (sin, cos) of the heading, if already
    known.
    """
    c = ops.const
    zero, one = c(0.0), c(1.0)
    vx = vstate.vx
    # --- longitudinal
    e = v_ref - vx
    t_pd = p.speed_kp * (e + p.speed_td * (e - dstate.error_prev) / dt)                     # (7) P, D
    t_r = resistance_torque(vx, dv_ref, p, ops)                                             # (6)
    t_max = c(2.0) * p.dm_torque_max
    integral = _clip(dstate.integral + p.speed_kp / p.speed_ti * e * dt, p.integral_limit, ops)  # sat (7)
    raw = (t_pd + integral + t_r) / t_max                                                   # (8)
    frozen = ops.logic_or(ops.logic_and(raw > one, e > zero),
                          ops.logic_and(raw < -one, e < zero))  # no integration into saturation
    integral = ops.where(frozen, dstate.integral, integral)
    raw = ops.where(frozen, (t_pd + integral + t_r) / t_max, raw)
    pedal = _clip(raw, one, ops)                                                            # (8)
    at_rest = ops.logic_and(pedal < zero, vx < p.slip_speed_floor)
    pedal = ops.where(at_rest, pedal * (ops.where(zero > vx, zero, vx) / p.slip_speed_floor),
                      pedal)                                # no electric braking at rest
    # --- steering
    v = ops.where(vx > p.slip_speed_floor, vx, p.slip_speed_floor)
    t_pre = p.preview_time
    s, co = ops.sincos(vstate.psi) if sincos_psi is None else sincos_psi
    xp = vstate.x + v * t_pre * co                          # preview point
    yp = vstate.y + v * t_pre * s
    y_path, slope = path.lookup(xp, ops)                    # path heading th = atan(slope)
    cos_th = one / ops.sqrt(one + slope * slope)            # cos(atan(slope))
    proj = co * cos_th + s * (slope * cos_th)               # cos(psi - th)
    proj = ops.where(proj < c(_MIN_PROJECTION), c(_MIN_PROJECTION), proj)
    dy = (y_path - yp) * cos_th / proj                      # offset in the vehicle frame
    ay_star = c(2.0) / (t_pre * t_pre) * (dy - vstate.vy * t_pre)   # (9)
    g_ay = v * yaw_rate_gain(v, p, ops)                     # (10)
    delta_steering = ay_star / g_ay * p.steering_ratio      # (11)
    delta = _clip(delta_steering / p.steering_ratio, p.steering_angle_max, ops)
    return DriverState(integral, e), pedal, delta
