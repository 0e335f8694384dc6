"""3-DOF vehicle: load transfer (3), steady cornering vs the linear bicycle model,
yaw sign of differential traction, stability of the implicit wheel integration."""
import math
import random

import pytest

from dynogen.config import load_config
from dynogen.plant import vehicle
from dynogen.plant.params import plant_params

CFG = load_config()
P = plant_params(CFG)
VEH, TYRE, DL = CFG.vehicle, CFG.tyre, CFG.driveline
M, G = VEH.mass, VEH.gravity
DT = CFG.controller.sample_time
MU4 = (TYRE.mu_nominal,) * 4


def test_load_transfer_sums_to_the_weight():
    rng = random.Random(1)
    for _ in range(500):
        ax, ay = rng.uniform(-12, 12), rng.uniform(-12, 12)
        fz = vehicle.wheel_loads(ax, ay, P)
        assert sum(fz) == pytest.approx(M * G, rel=1e-12)


def test_load_transfer_direction_and_size():
    fl, fr, rl, rr = vehicle.wheel_loads(0.0, 0.0, P)
    assert fl + fr == pytest.approx(M * G * VEH.cg_to_rear_axle / VEH.wheelbase, rel=1e-12)
    assert fl == fr and rl == rr
    fl, fr, rl, rr = vehicle.wheel_loads(2.0, 0.0, P)        # accelerating: rear heavier
    assert (rl + rr) - (fl + fr) == pytest.approx(
        M * G * (VEH.cg_to_front_axle - VEH.cg_to_rear_axle) / VEH.wheelbase
        + 2 * M * 2.0 * VEH.cg_height / VEH.wheelbase, rel=1e-12)
    fl, fr, rl, rr = vehicle.wheel_loads(0.0, 3.0, P)        # left turn: right wheels heavier
    moment = (fr - fl) * VEH.track_front / 2 + (rr - rl) * VEH.track_rear / 2
    assert moment == pytest.approx(M * 3.0 * VEH.cg_height, rel=1e-12)   # roll moment m a_y h_g


def test_steady_cornering_load_transfer_is_lateral():
    # in a steady turn dVy/dt = 0 but a_y = r Vx: the outer wheels must carry more load
    s, out = _steady_turn(15.0, 0.02)
    assert s.ay == pytest.approx(s.r * s.vx, rel=2e-3)
    ky_front = M * VEH.cg_height / VEH.track_front * VEH.cg_to_rear_axle / VEH.wheelbase
    assert out.fz[1] - out.fz[0] == pytest.approx(2 * ky_front * s.ay, rel=1e-9)
    assert out.fz[1] > out.fz[0] + 100.0


def _resistance(v):
    return (VEH.rolling_resistance * M * G
            + VEH.drag_coefficient * VEH.frontal_area * (3.6 * v) ** 2 / 21.15)


def _steady_turn(v0, delta, t_end=5.0, dtorque=0.0):
    """Constant steering at constant speed (speed held by a P torque controller).

    The linear bicycle model neglects what the 3-DOF model keeps: the drive slip of the
    front tyres (cornering stiffness Cy / (1 + lambda), lambda ~ 0.005), the track
    width in the slip angles and F_xf sin(delta) in the yaw balance. Together they
    move the yaw rate by under 1 % up to 25 m/s at this small steering angle.
    """
    s = vehicle.initial_state(P, v0)
    t_ff = _resistance(v0) * VEH.rolling_radius / DL.gear_ratio / 2
    out = None
    for _ in range(int(t_end / DT)):
        t = t_ff + 300.0 * (v0 - s.vx)
        s, out = vehicle.step(s, delta, t - dtorque, t + dtorque, MU4, P, DT)
    return s, out


@pytest.mark.parametrize("v0", [10.0, 20.0, 25.0])
def test_steady_cornering_matches_the_linear_bicycle_model(v0):
    delta = 0.004
    s, out = _steady_turn(v0, delta)
    assert abs(out.dr) < 1e-4 and abs(out.dvy) < 1e-3           # settled
    a, b, l = VEH.cg_to_front_axle, VEH.cg_to_rear_axle, VEH.wheelbase
    c_axle = 2 * TYRE.cornering_stiffness                       # per axle, N/rad
    k_us = M / l * (b / c_axle - a / c_axle)                    # rad per m/s^2 (axle loads W_f = m g b / l)
    v = s.vx
    r_expected = v * delta / (l + k_us * v * v)
    assert s.r == pytest.approx(r_expected, rel=0.015)
    # at speed the understeering response is far from the neutral-steer V delta / l
    if v0 >= 15.0:
        assert abs(s.r - v * delta / l) > 0.1 * r_expected


def test_differential_traction_yaws_towards_the_weaker_side():
    s = vehicle.initial_state(P, 10.0)
    for _ in range(50):                                          # more torque on the right
        s, out = vehicle.step(s, 0.0, 5.0, 60.0, MU4, P, DT)
    assert out.dr > 0.0 and s.r > 0.0                           # yaws left
    expected_moment = (out.fx[1] - out.fx[0]) * VEH.track_front / 2 \
        + (out.fx[3] - out.fx[2]) * VEH.track_rear / 2
    lateral_moment = VEH.cg_to_front_axle * (out.fy[0] + out.fy[1]) \
        - VEH.cg_to_rear_axle * (out.fy[2] + out.fy[3])
    assert out.dr * VEH.yaw_inertia == pytest.approx(expected_moment + lateral_moment, rel=1e-9)


def test_steering_left_turns_left():
    s = vehicle.initial_state(P, 8.0)
    for _ in range(1000):
        s, out = vehicle.step(s, 0.05, 8.0, 8.0, MU4, P, DT)
    assert s.r > 0 and s.y > 0 and s.psi > 0
    assert all(a > 0 for a in out.slip_angle[:2]) and all(f > 0 for f in out.fy)


def test_initial_state_is_free_rolling():
    s = vehicle.initial_state(P, 12.0)
    assert all(w * VEH.rolling_radius == pytest.approx(12.0) for w in s.omega)
    s1, out = vehicle.step(s, 0.0, 0.0, 0.0, MU4, P, DT)
    assert out.slip_ratio == (0.0, 0.0, 0.0, 0.0)
    assert out.fz == vehicle.wheel_loads(0.0, 0.0, P)
    assert out.dvx * M == pytest.approx(-_resistance(12.0), rel=1e-12)   # coasting


def test_wheel_positions():
    s = vehicle.initial_state(P, 0.0)._replace(x=10.0, y=2.0, psi=math.pi / 2)
    (xfl, yfl), (xfr, yfr), (xrl, yrl), (xrr, yrr) = vehicle.wheel_positions(s, P)
    hf = VEH.track_front / 2
    assert (xfl, yfl) == pytest.approx((10.0 - hf, 2.0 + VEH.cg_to_front_axle))
    assert (xfr, yfr) == pytest.approx((10.0 + hf, 2.0 + VEH.cg_to_front_axle))
    assert (xrl, yrl) == pytest.approx((10.0 - VEH.track_rear / 2, 2.0 - VEH.cg_to_rear_axle))
    assert (xrr, yrr) == pytest.approx((10.0 + VEH.track_rear / 2, 2.0 - VEH.cg_to_rear_axle))


def _slip_mode_tau(v, inertia):
    """Time constant of the linear tyre slip mode of a wheel, J V / (Cx R^2)."""
    return inertia * max(v, TYRE.slip_speed_floor) / (
        TYRE.longitudinal_stiffness * VEH.rolling_radius ** 2)


J_FRONT = DL.part1_inertia + DL.gear_ratio ** 2 * (DL.part2_inertia + DL.dm_inertia)
J_REAR = DL.wheel_inertia
STEPS = sorted({DT, 1e-3})          # the configured control sample and the 1 ms of the brief


@pytest.mark.parametrize("dt", STEPS)
@pytest.mark.parametrize("v0", [0.0, 0.3, 1.0, 3.0, 10.0, 30.0])
def test_wheel_slip_mode_decays_without_overshoot(v0, dt):
    """Kick the left wheels; the left-right slip-speed difference (the perturbation of
    the slip mode) must decay monotonically, without changing sign."""
    s = vehicle.initial_state(P, v0)
    kick = 0.02 * max(v0, 1.0) / VEH.rolling_radius
    om = list(s.omega)
    om[0] += kick                                                # front left (driven)
    om[2] += kick                                                # rear left (free)
    s = s._replace(omega=tuple(om))
    prev = [kick * VEH.rolling_radius] * 2
    for _ in range(int(round(0.4 / dt))):
        s, out = vehicle.step(s, 0.0, 0.0, 0.0, MU4, P, dt)
        slip = [s.omega[i] * VEH.rolling_radius - out.hub_speed[i] for i in range(4)]
        for j, (left, right) in enumerate(((0, 1), (2, 3))):
            diff = slip[left] - slip[right]
            assert diff <= prev[j] + 1e-9 * kick                 # monotonic decay
            assert diff >= -1e-6 * kick                          # no overshoot
            prev[j] = diff
    assert max(prev) < 1e-3 * kick * VEH.rolling_radius


def test_the_wheel_mode_is_stiff_at_low_speed():
    # explicit Euler would diverge at 1 ms near standstill (dt > 2 tau), so the test
    # above exercises the stiff regime; at speed the mode is slow
    assert 1e-3 > 2 * _slip_mode_tau(0.0, J_REAR)
    assert 1e-3 > _slip_mode_tau(0.0, J_FRONT)
    assert 1e-3 < _slip_mode_tau(30.0, J_REAR) / 10


def test_acceleration_from_standstill_to_30_m_s_is_smooth():
    s = vehicle.initial_state(P, 0.0)
    lam_prev = None
    t = 0.0
    while s.vx < 30.0:
        s, out = vehicle.step(s, 0.0, 60.0, 60.0, MU4, P, DT)
        t += DT
        lam = out.slip_ratio[0]
        assert math.isfinite(lam) and 0.0 <= lam < 0.1
        if lam_prev is not None and s.vx > 0.5:
            assert abs(lam - lam_prev) < 2e-3
        lam_prev = lam
        assert t < 60.0
    # steady traction: the tyre force equals what the torque gives less the wheel inertia
    fx_expected = (DL.gear_ratio * 60.0 - J_FRONT * out.domega[0]) / VEH.rolling_radius
    assert out.fx[0] == pytest.approx(fx_expected, rel=1e-9)
    assert s.omega[2] * VEH.rolling_radius == pytest.approx(s.vx, rel=1e-3)


def test_dm_speed_outputs():
    s = vehicle.initial_state(P, 5.0)
    s1, out = vehicle.step(s, 0.0, 30.0, 10.0, MU4, P, DT)
    assert out.dm_speed_l == DL.gear_ratio * s1.omega[0]
    assert out.dm_speed_r == DL.gear_ratio * s1.omega[1]
    assert out.ddm_speed_l == pytest.approx((out.dm_speed_l - DL.gear_ratio * s.omega[0]) / DT, rel=1e-9)
    assert out.ddm_speed_r == pytest.approx((out.dm_speed_r - DL.gear_ratio * s.omega[1]) / DT, rel=1e-9)
