"""Theoretical load of the two DMs, (16)-(22), and the exact shaft load of the plant.

Decisions (each differs from, or makes precise, the printed paper):
  * (16)-(17) J_e. The paper's energy balance sums J_k over the two speed levels of
    one driveline (J_e = m R_w^2 / G^2 + J1 / G^2 + J2). (20) is the load of both
    DMs together, so the same energy argument over this vehicle's rotating parts gives
        J_e = (m R_w^2 + 2 J1 + 2 I_w) / G^2 + 2 J2
    (both driven front drivelines and the two free-rolling rear wheels, all at
    omega_1 = v_x / R_w; the DM rotors Jm are the real hardware on the bench and are
    excluded as in the paper). With this J_e, (20) equals the sum of the shaft loads of
    the vehicle model in straight-line running without wheel slip.
  * omega in (20) is the DM speed of (16)-(17), omega_2 = G v_x / R_w, so
    domega = G dv_x/dt / R_w.
  * (18) in (19)-(22): J_e domega already contains the vehicle's translational inertia
    m R_w^2 / G^2 * domega = m dv_x/dt R_w / G, so the F_r that enters T_R in (20)-(22)
    is (18) without its inertia term delta m dv_x/dt (otherwise the mass would be
    counted twice). The full (18) is what the driver's feed-forward (6) uses.
  * (18) aerodynamic term C_D A v^2 / 21.15 takes v in km/h; in SI it is c_aero v|v|
    (see params). The rolling resistance m g cos(theta) f is faded in over
    |v_x| < tyre.slip_speed_floor (m g cos(theta) f sat(v_x / floor)) so that a vehicle at
    rest sees no resistance pushing it backwards; the same function is the road load of
    the vehicle model, so plant and theory describe one vehicle.
  * (21)-(22) term (T R - F_r) sin(delta) a: as printed T R is not a force. The
    derivation of (21) from the yaw equation (2) (with F_yfl = F_yfr, Delta F_xr = 0 and
    cos(delta) = 1 on the left-hand side, as the paper assumes) leaves exactly
    a F_xf sin(delta), with F_xf = F_xfl + F_xfr the front tyres' longitudinal force:
    the front traction force net of what the wheel inertia absorbs. In this plant the
    resistances act at the CG, so nothing is subtracted from it; F_xf is taken from the
    vehicle model's outputs.
  * sign of (21): eta G (T_dr - T_dl) t_w1 / (2 R_w) = I_z dr/dt - ... : more load on the
    right DM (more right-front traction) yaws the vehicle to the left (positive r), which
    is the correct mechanics (see vehicle.py on the sign of Delta F in (2)).
"""
from __future__ import annotations

from ..ops import FLOAT64


def equivalent_inertia(p, ops=FLOAT64):
    """J_e (17) at the DM shaft speed, for both DMs together, kg m^2 (see module doc)."""
    c = ops.const
    return (p.m * p.r_w * p.r_w + c(2.0) * p.j1 + c(2.0) * p.iw) / (p.gear * p.gear) \
        + c(2.0) * p.j2


def resistance_force(vx, dvx, p, ops=FLOAT64):
    """F_r (18), N: grade, rolling resistance, aerodynamic drag, delta m dv_x/dt."""
    c = ops.const
    fade = vx / p.slip_speed_floor
    fade = ops.where(fade > c(1.0), c(1.0), ops.where(fade < c(-1.0), c(-1.0), fade))  # standstill
    return (p.m * p.g * p.sin_grade + p.m * p.g * p.cos_grade * p.f_roll * fade
            + p.c_aero * vx * ops.fabs(vx) + p.mass_factor * p.m * dvx)   # (18)


def resistance_torque(vx, dvx, p, ops=FLOAT64):
    """T_R (19) = F_r R_w / (eta G), N m, total over both DMs."""
    return resistance_force(vx, dvx, p, ops) * p.r_w / (p.eta * p.gear)     # (19)


def distributed_load(vstate, vout, delta, p, ops=FLOAT64, sincos_delta=None):
    """(T_dl, T_dr) of (20)-(22), N m: the load torque on the left and right DM.

    vstate: VehicleState (v_x); vout: VehicleOutputs of the same step (dv_x/dt, dr/dt,
    F_y and F_x per wheel); delta: front wheel angle, rad (its (sin, cos) may be given).
    """
    c = ops.const
    sd, cd = ops.sincos(delta) if sincos_delta is None else sincos_delta
    t_d = equivalent_inertia(p, ops) * (p.gear * vout.dvx / p.r_w) \
        + resistance_torque(vstate.vx, c(0.0), p, ops)                  # (20)
    fx, fy = vout.fx, vout.fy
    yaw = (p.iz * vout.dr - (fy[0] + fy[1]) * cd * p.a
           + (fy[2] + fy[3]) * p.b - (fx[0] + fx[1]) * sd * p.a)        # (21)
    half_diff = p.r_w / (p.tw_f * p.eta * p.gear) * yaw                 # (22)
    return c(0.5) * t_d - half_diff, c(0.5) * t_d + half_diff


def dm_shaft_load(vout, side: str, p, ops=FLOAT64):
    """Load the vehicle model puts on one DM shaft, excluding the DM rotor, N m.

    (J1/G^2 + J2) domega_m + F_x R_w / G (the exact counterpart of (32) with the actual
    tyre force): the DM torque minus Jm domega_m in the plant's wheel equation (1).
    side: 'l' or 'r'.
    """
    if side == "l":
        return p.j_load * vout.ddm_speed_l + vout.fx[0] * p.r_w / p.gear
    if side == "r":
        return p.j_load * vout.ddm_speed_r + vout.fx[1] * p.r_w / p.gear
    raise ValueError(f"side must be 'l' or 'r', not {side!r}")
