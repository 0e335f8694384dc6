"""3-DOF vehicle body with four wheels: (1)-(5), (12), (13) and the Dugoff tyre (14).

Frames and signs: ground frame x forward along the track, y to the left, psi
counter-clockwise; body frame x forward, y left, yaw rate r positive to the left.
delta is the front wheel angle (positive = left turn), the same on both front wheels
(no Ackermann). Wheel order everywhere is (fl, fr, rl, rr).

Equations and the decisions made on them:
  * (2) body: m (dVx/dt - r Vy) = Fxf cos(delta) - Fyf sin(delta) + Fxr - F_road,
    m (dVy/dt + r Vx) = Fxf sin(delta) + Fyf cos(delta) + Fyr. F_road (added, not in
    (2)) is the road load of (18) without its inertia term: grade, rolling resistance
    f * sum(Fz) (sum(Fz) = m g cos(theta)) and aerodynamic drag c_aero Vx |Vx| (the
    paper's C_D A v^2 / 21.15 in SI), applied at the CG along the body x axis. With it
    the front DMs carry the whole road load, so the theoretical load (18)-(22) and this
    plant describe the same vehicle.
  * (2) yaw, (4), (5): with the differences of (4) taken left minus right
    (Delta F = F_l - F_r), a force (Fx_b, Fy_b) in the body frame applied at (x_i, y_i)
    gives the moment x_i Fy_b - y_i Fx_b. Summed over the four wheels:
        I_z dr/dt = a (Fxf sin(delta) + Fyf cos(delta)) + (t_w1/2) Delta Fyf sin(delta)
                    - b Fyr + M_d,
        M_d = -(Delta Fxf cos(delta) t_w1/2 + Delta Fxr t_w2/2)          (5)
    The printed (2) and (5) carry +Delta Fxf: with left-minus-right that would make
    more left traction yaw the car to the left, which is wrong; the sign used here is
    the one the paper's own (21) implies (more right traction -> positive r).
  * (3) load transfer with the body accelerations a_x = dVx/dt - r Vy,
    a_y = dVy/dt + r Vx of the previous step (held in the state; a one-step delay
    breaks the algebraic loop Fz -> F -> a -> Fz). The paper prints dVx/dt, dVy/dt; in
    steady cornering dVy/dt = 0 and there would be no lateral load transfer at all.
    The static part uses m g cos(theta).
  * (12) hub speeds along each wheel's heading; the lateral hub speed across the wheel
    gives the slip angle tan(alpha_i) = -V_wy,i / max(V_w,i, floor) (i.e.
    alpha_f = delta - atan((Vy + a r)/(Vx -+ t_w1 r / 2)) at speed).
  * (13) lambda_i = (omega_i R_w - V_w,i) / max(V_w,i, tyre.slip_speed_floor): the
    floor is the standstill guard (also used for tan(alpha)). One radius R_w, see
    params.
  * (1) wheels: front (driven): (J1 + G^2 (J2 + Jm)) domega = G T_dm - R_w Fx; rear
    (free rolling): I_w domega = -R_w Fx. No friction brakes (the paper brakes
    electrically only); the gear is lossless.

Integration at the control sample dt (1 ms):
  * wheel speeds, linearly implicit (backward Euler with Fx linearised in omega):
        (J + dt R_w k) domega = T - R_w Fx(omega_n),   k = dFx/domega
                              = dFx/dlambda R_w / max(V_w, floor) >= 0.
    For the linearised slip mode the step multiplies the deviation by 1 / (1 + dt/tau)
    with tau = J max(V_w, floor) / (R_w^2 dFx/dlambda): in (0, 1] for every tau > 0, so
    it is stable (and free of oscillation) at any dt, down to standstill where tau is
    below 1 ms. The tyre force the step actually applies, Fx + k dt domega, is the one
    passed to the body and reported, so wheel, body and the load outputs agree exactly.
  * body (Vx, Vy, r, then x, y, psi): semi-implicit (symplectic) Euler, velocities from
    the forces at the start of the step, then the pose from the new velocities. The
    body modes are not stiff: with the slip floor their fastest rates are about
    2 C_y (a^2 + b^2) / (I_z floor) ~ 80 1/s and 4 C_y / (m floor) ~ 60 1/s, so
    dt * rate < 0.2, well inside explicit Euler's stability bound 2. A second-order
    scheme (RK2) would double the tyre evaluations per step for an accuracy gain the
    1 ms step does not need; the steady states are those of the ODE either way.
"""
from __future__ import annotations

from typing import NamedTuple

from ..ops import FLOAT64
from .dugoff import dugoff_core
from .theoretical_load import resistance_force


class VehicleState(NamedTuple):
    x: float            # CG position, ground frame, m
    y: float            # m
    psi: float          # heading, rad
    vx: float           # body-frame longitudinal velocity, m/s
    vy: float           # body-frame lateral velocity, m/s
    r: float            # yaw rate, rad/s
    omega: tuple        # wheel speeds (fl, fr, rl, rr), rad/s
    ax: float           # a_x = dVx/dt - r Vy of the last step, m/s^2 (used by (3))
    ay: float           # a_y = dVy/dt + r Vx of the last step, m/s^2


class VehicleOutputs(NamedTuple):
    fz: tuple           # vertical loads (3), N
    fx: tuple           # longitudinal tyre forces applied over the step, N
    fy: tuple           # lateral tyre forces, N
    slip_ratio: tuple   # lambda (13)
    slip_angle: tuple   # alpha, rad
    hub_speed: tuple    # V_w (12), m/s
    dvx: float          # dVx/dt, m/s^2
    dvy: float          # dVy/dt, m/s^2
    dr: float           # dr/dt, rad/s^2
    domega: tuple       # wheel accelerations over the step, rad/s^2
    dm_speed_l: float   # G * omega_fl after the step, rad/s
    dm_speed_r: float   # G * omega_fr after the step, rad/s
    ddm_speed_l: float  # its time derivative, rad/s^2
    ddm_speed_r: float
    sincos_delta: tuple  # (sin, cos) of the front wheel angle of the step
    sincos_psi: tuple    # (sin, cos) of the heading after the step


def wheel_loads(ax, ay, p, ops=FLOAT64):
    """(3): vertical loads (fl, fr, rl, rr) for body accelerations a_x, a_y, N."""
    dfx = p.kx * ax
    dyf = p.ky_f * ay
    dyr = p.ky_r * ay
    return (p.fz_static_f - dfx - dyf, p.fz_static_f - dfx + dyf,     # (3) front
            p.fz_static_r + dfx - dyr, p.fz_static_r + dfx + dyr)     # (3) rear


def initial_state(p, vx0, ops=FLOAT64) -> VehicleState:
    """Free rolling at vx0 (m/s) along +x from the origin, load transfer of zero acceleration."""
    zero = ops.const(0.0)
    w = vx0 / p.r_w
    return VehicleState(zero, zero, zero, vx0, zero, zero, (w, w, w, w), zero, zero)


def wheel_positions(state: VehicleState, p, ops=FLOAT64, sincos_psi=None):
    """Ground-frame (x, y) of the four contact points (fl, fr, rl, rr), m; sincos_psi:
    (sin, cos) of the heading, if already known."""
    s, c = ops.sincos(state.psi) if sincos_psi is None else sincos_psi
    hf, hr = ops.const(0.5) * p.tw_f, ops.const(0.5) * p.tw_r
    out = []
    for px, py in ((p.a, hf), (p.a, -hf), (-p.b, hr), (-p.b, -hr)):
        out.append((state.x + px * c - py * s, state.y + px * s + py * c))
    return tuple(out)


def _wheel(omega, v_long, v_lat, fz, mu, torque, inertia, p, dt, ops):
    """(13), (14), (1) for one wheel: slip, forces, implicit speed update."""
    zero = ops.const(0.0)
    den = ops.where(v_long > p.slip_speed_floor, v_long, p.slip_speed_floor)  # standstill guard
    lam = (omega * p.r_w - v_long) / den                                  # (13)
    tan_a = -v_lat / den                                                  # slip angle
    fx, fy, dfx = dugoff_core(fz, lam, tan_a, mu, p.cx, p.cy, p.slip_ratio_limit, ops)  # (14)
    k = dfx * p.r_w / den                                                 # dFx/domega
    k = ops.where(k < zero, zero, k)
    domega = (torque - p.r_w * fx) / (inertia + dt * p.r_w * k)           # (1), implicit
    return omega + dt * domega, domega, fx + k * dt * domega, fy, lam, ops.atan(tan_a)


def step(state: VehicleState, delta, dm_torque_l, dm_torque_r, mu, p, dt, ops=FLOAT64):
    """Advance the vehicle by dt under the DM torques (N m) and steering delta (rad).

    mu: adhesion coefficients (fl, fr, rl, rr). Returns (new VehicleState, VehicleOutputs).
    """
    c = ops.const
    half = c(0.5)
    vx, vy, r, om = state.vx, state.vy, state.r, state.omega
    sd, cd = ops.sincos(delta)
    fz = wheel_loads(state.ax, state.ay, p, ops)                          # (3)
    hf, hr = half * p.tw_f * r, half * p.tw_r * r
    u_fl, u_fr, v_f = vx - hf, vx + hf, vy + p.a * r
    u_rl, u_rr, v_r = vx - hr, vx + hr, vy - p.b * r
    vw_fl = u_fl * cd + v_f * sd                                          # (12)
    vw_fr = u_fr * cd + v_f * sd                                          # (12)
    g_t = p.gear
    w_fl, dw_fl, fx_fl, fy_fl, l_fl, a_fl = _wheel(
        om[0], vw_fl, v_f * cd - u_fl * sd, fz[0], mu[0], g_t * dm_torque_l, p.j_wheel_f, p, dt, ops)
    w_fr, dw_fr, fx_fr, fy_fr, l_fr, a_fr = _wheel(
        om[1], vw_fr, v_f * cd - u_fr * sd, fz[1], mu[1], g_t * dm_torque_r, p.j_wheel_f, p, dt, ops)
    w_rl, dw_rl, fx_rl, fy_rl, l_rl, a_rl = _wheel(
        om[2], u_rl, v_r, fz[2], mu[2], c(0.0), p.j_wheel_r, p, dt, ops)   # (12) V_wrl = u_rl
    w_rr, dw_rr, fx_rr, fy_rr, l_rr, a_rr = _wheel(
        om[3], u_rr, v_r, fz[3], mu[3], c(0.0), p.j_wheel_r, p, dt, ops)   # (12) V_wrr = u_rr

    fxf, fyf = fx_fl + fx_fr, fy_fl + fy_fr                               # (4)
    fxr, fyr = fx_rl + fx_rr, fy_rl + fy_rr                               # (4)
    dfxf, dfyf, dfxr = fx_fl - fx_fr, fy_fl - fy_fr, fx_rl - fx_rr        # (4) left - right
    m_d = -(dfxf * cd * half * p.tw_f + dfxr * half * p.tw_r)             # (5), sign see doc
    ax = (fxf * cd - fyf * sd + fxr - resistance_force(vx, c(0.0), p, ops)) / p.m  # (2) longitudinal
    ay = (fxf * sd + fyf * cd + fyr) / p.m                                # (2) lateral
    dr = (p.a * (fxf * sd + fyf * cd) + half * p.tw_f * dfyf * sd
          - p.b * fyr + m_d) / p.iz                                       # (2) yaw
    dvx = ax + r * vy
    dvy = ay - r * vx

    vx1, vy1, r1 = vx + dt * dvx, vy + dt * dvy, r + dt * dr              # semi-implicit Euler
    psi1 = state.psi + dt * r1
    s1, c1 = ops.sincos(psi1)
    new = VehicleState(state.x + dt * (vx1 * c1 - vy1 * s1), state.y + dt * (vx1 * s1 + vy1 * c1),
                       psi1, vx1, vy1, r1, (w_fl, w_fr, w_rl, w_rr), ax, ay)
    out = VehicleOutputs(
        fz, (fx_fl, fx_fr, fx_rl, fx_rr), (fy_fl, fy_fr, fy_rl, fy_rr),
        (l_fl, l_fr, l_rl, l_rr), (a_fl, a_fr, a_rl, a_rr), (vw_fl, vw_fr, u_rl, u_rr),
        dvx, dvy, dr, (dw_fl, dw_fr, dw_rl, dw_rr),
        g_t * w_fl, g_t * w_fr, g_t * dw_fl, g_t * dw_fr, (sd, cd), (s1, c1))
    return new, out
