"""Preview driver (6)-(11) in the loop with the VCU, the DM lag and the vehicle."""
import math

import pytest

from dynogen.config import load_config
from dynogen.plant import drive_motor, driver, road, vcu, vehicle
from dynogen.plant.params import plant_params

CFG = load_config()
P = plant_params(CFG)
DT = CFG.controller.sample_time
VEH, DL, DRV = CFG.vehicle, CFG.driveline, CFG.driver
MU = CFG.tyre.mu_nominal
STRAIGHT = road.lane_change_path([])


def closed_loop(s, path, v_ref_of_t, t_end, amap=None, record=None, p=P):
    """driver -> VCU -> DM lag -> vehicle, at the control sample."""
    ds = driver.initial_driver_state()
    t_l = t_r = 0.0
    slip = (0.0, 0.0)
    amap = amap or road.AdhesionMap(MU)
    for k in range(int(round(t_end / DT))):
        v_ref, dv_ref = v_ref_of_t(k * DT)
        ds, pedal, delta = driver.driver_step(ds, s, v_ref, dv_ref, path, p, DT)
        assert -1.0 <= pedal <= 1.0 and abs(delta) <= DRV.steering_angle_max
        assert abs(ds.integral) <= DRV.integral_limit
        c_l, c_r = vcu.torque_split(pedal, slip[0], slip[1], s.r, 0.0, p)
        t_l = drive_motor.dm_torque_step(t_l, c_l, DL.gear_ratio * s.omega[0], p, DT)
        t_r = drive_motor.dm_torque_step(t_r, c_r, DL.gear_ratio * s.omega[1], p, DT)
        pos = vehicle.wheel_positions(s, p)
        mu = tuple(amap.mu(pos[i][0], "l" if i % 2 == 0 else "r") for i in range(4))
        s, out = vehicle.step(s, delta, t_l, t_r, mu, p, DT)
        slip = out.slip_ratio[:2]
        if record is not None:
            record.append((k * DT, s, out, pedal, delta))
    return s


@pytest.mark.parametrize("v0,v1", [(5.0, 10.0), (12.0, 6.0)])
def test_speed_step_converges(v0, v1):
    rec = []
    s = closed_loop(vehicle.initial_state(P, v0), STRAIGHT, lambda t: (v1, 0.0), 12.0, record=rec)
    assert s.vx == pytest.approx(v1, abs=0.005)
    speeds = [r[1].vx for r in rec]
    overshoot = max(speeds) - v1 if v1 > v0 else v1 - min(speeds)
    assert overshoot < 0.05 * abs(v1 - v0)                    # no integral wind-up
    assert abs(s.y) < 1e-6                                    # stays on the straight
    assert any(abs(r[3]) == 1.0 for r in rec)                 # the pedal did saturate


def test_feed_forward_holds_a_constant_speed():
    """At the reference speed on a straight, the pedal is the resistance torque (6)
    over the total DM capacity (8), and nothing else."""
    v = 8.0
    s = vehicle.initial_state(P, v)
    _, pedal, delta = driver.driver_step(driver.initial_driver_state(), s, v, 0.0, STRAIGHT, P, DT)
    f_r = VEH.mass * VEH.gravity * VEH.rolling_resistance \
        + VEH.drag_coefficient * VEH.frontal_area * (3.6 * v) ** 2 / 21.15
    t_r = f_r * VEH.rolling_radius / (VEH.driveline_efficiency * DL.gear_ratio)
    assert pedal == pytest.approx(t_r / (2 * DL.dm_torque_max), rel=1e-12)
    assert delta == 0.0


def test_integral_is_saturated():
    # a small persistent error: the pedal stays unsaturated, the integral hits sat()
    v = 5.0
    s = vehicle.initial_state(P, v - 0.05)
    ds = driver.initial_driver_state()
    for _ in range(int(round(25.0 / DT))):
        ds, pedal, _ = driver.driver_step(ds, s, v, 0.0, STRAIGHT, P, DT)
        assert pedal < 1.0
    assert ds.integral == DRV.integral_limit


def test_integral_is_frozen_while_the_pedal_saturates():
    s = vehicle.initial_state(P, 0.0)
    ds = driver.initial_driver_state()
    for _ in range(1000):
        ds, pedal, _ = driver.driver_step(ds, s, 30.0, 0.0, STRAIGHT, P, DT)
    assert pedal == 1.0 and ds.integral == 0.0


def test_no_electric_braking_at_rest():
    s = vehicle.initial_state(P, 0.0)
    ds = driver.DriverState(-DRV.integral_limit, -1.0)
    _, pedal, _ = driver.driver_step(ds, s, 0.0, 0.0, STRAIGHT, P, DT)
    assert pedal == 0.0


def test_steers_back_onto_the_path():
    s = vehicle.initial_state(P, 10.0)._replace(y=-1.0)       # 1 m right of the path
    ds, _, delta = driver.driver_step(driver.initial_driver_state(), s, 10.0, 0.0, STRAIGHT, P, DT)
    assert delta > 0.0                                         # steer left
    # (9)-(11) by hand: preview distance v T straight ahead, Delta y = +1 m
    t_pre = DRV.preview_time
    ay = 2.0 / t_pre ** 2 * 1.0
    assert delta == pytest.approx(ay * (VEH.wheelbase + DRV.understeer_gradient * 100.0) / 100.0, rel=1e-12)
    s = closed_loop(s, STRAIGHT, lambda t: (10.0, 0.0), 12.0)
    assert abs(s.y) < 0.02 and abs(s.psi) < 0.01


def test_low_speed_steering_is_finite():
    s = vehicle.initial_state(P, 0.0)._replace(y=-2.0)
    _, _, delta = driver.driver_step(driver.initial_driver_state(), s, 0.0, 0.0, STRAIGHT, P, DT)
    assert math.isfinite(delta) and 0.0 < delta <= DRV.steering_angle_max


def test_dlc_is_tracked():
    v = CFG.scenarios.dlc_speed / 3.6
    path = road.dlc_path(CFG.scenarios.dlc_start)
    rec = []
    s0 = vehicle.initial_state(P, v)._replace(x=CFG.scenarios.dlc_start - 10.0)
    closed_loop(s0, path, lambda t: (v, 0.0), 25.0, record=rec)
    deviation = max(abs(r[1].y - path.lateral(r[1].x)) for r in rec)
    assert deviation < 0.25                                    # the paper's figure
    assert rec[-1][1].x > CFG.scenarios.dlc_start + 125.0      # course and exit driven
    assert abs(rec[-1][1].y) < 0.05
    assert max(r[1].y for r in rec) > 3.3
