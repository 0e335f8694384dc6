"""Modelled VCU: torque split, yaw-moment term, anti-slip; split-mu in the loop."""
import dataclasses

import pytest

from dynogen.config import ConfigError, load_config
from dynogen.plant import road, vcu, vehicle
from dynogen.plant.params import plant_params

from test_plant_driver import closed_loop

CFG = load_config()
P = plant_params(CFG)
T_MAX = CFG.driveline.dm_torque_max
LAM_MAX = CFG.vcu.slip_ratio_max
GAIN = CFG.vcu.anti_slip_gain
ONSET = LAM_MAX - T_MAX / GAIN


def test_equal_split_and_limits():
    assert vcu.torque_split(0.3, 0.0, 0.0, 0.0, 0.0, P) == pytest.approx((0.3 * T_MAX, 0.3 * T_MAX))
    assert vcu.torque_split(-1.0, 0.0, 0.0, 0.0, 0.0, P) == pytest.approx((-T_MAX, -T_MAX))


def test_yaw_moment_term():
    p = dataclasses.replace(P, yaw_moment_gain=100.0)
    t_l, t_r = vcu.torque_split(0.2, 0.0, 0.0, 0.1, 0.3, p)     # yaw rate below the reference
    assert t_r - t_l == pytest.approx(100.0 * 0.2) and t_l + t_r == pytest.approx(0.4 * T_MAX)
    t_l, t_r = vcu.torque_split(1.0, 0.0, 0.0, 0.0, 1.0, p)     # clipped per side
    assert t_r == T_MAX and t_l == pytest.approx(T_MAX - 50.0)


def test_yaw_rate_reference():
    v, d = 10.0, 0.02
    k = CFG.driver.understeer_gradient
    assert vcu.yaw_rate_reference(v, d, P) == pytest.approx(v * d / (CFG.vehicle.wheelbase + k * v * v))
    assert vcu.yaw_rate_reference(-1.0, d, P) == 0.0


def test_anti_slip_cut():
    assert 0.0 < ONSET < LAM_MAX
    t = 0.5 * T_MAX
    assert vcu.torque_split(0.5, ONSET, -ONSET, 0.0, 0.0, P) == pytest.approx((t, t))
    lam = 0.5 * (ONSET + LAM_MAX)
    t_l, t_r = vcu.torque_split(0.5, lam, 0.0, 0.0, 0.0, P)
    assert t_l == pytest.approx(t - GAIN * (lam - ONSET)) and t_r == pytest.approx(t)
    # at the bound any command is gone, and the cut never reverses the torque
    for pedal in (1.0, 0.3, -1.0):
        for lam in (LAM_MAX, -LAM_MAX, 0.5, -0.9, 5.0):
            t_l, t_r = vcu.torque_split(pedal, lam, lam, 0.0, 0.0, P)
            assert t_l == 0.0 and t_r == 0.0
    t_l, _ = vcu.torque_split(-0.5, -lam, 0.0, 0.0, 0.0, P)     # braking slip
    assert t_l == 0.0


def test_anti_slip_gain_must_reach_the_bound():
    bad = dataclasses.replace(CFG, vcu=dataclasses.replace(CFG.vcu, anti_slip_gain=T_MAX / LAM_MAX / 2))
    with pytest.raises(ConfigError, match="anti_slip_gain"):
        plant_params(bad)
    off = dataclasses.replace(CFG, vcu=dataclasses.replace(CFG.vcu, anti_slip_gain=0.0))
    p_off = plant_params(off)
    assert vcu.torque_split(0.5, 3.0, 3.0, 0.0, 0.0, p_off) == pytest.approx((0.5 * T_MAX, 0.5 * T_MAX))


def _split_mu_run(p):
    """Lane change on a bisectional road, accelerating over the low-mu strip."""
    sc = CFG.scenarios
    v0 = sc.split_mu_speed / 3.6
    path = road.lane_change_path([(sc.split_mu_turn_start, sc.split_mu_turn_start + 30.0,
                                   CFG.scenarios.cycle_lane_offset)])
    amap = road.AdhesionMap(CFG.tyre.mu_nominal,
                            [(sc.split_mu_start, sc.split_mu_end, "l", sc.split_mu_low)])

    def v_ref(t):                 # 1 m/s^2 from t = 7.5 s (x ~ 42 m) for 3 s
        if t < 7.5:
            return v0, 0.0
        if t < 10.5:
            return v0 + (t - 7.5), 1.0
        return v0 + 3.0, 0.0

    rec = []
    closed_loop(vehicle.initial_state(p, v0), path, v_ref, 14.0, amap=amap, record=rec, p=p)
    return rec


def test_anti_slip_holds_the_slip_ratio_on_split_mu():
    rec = _split_mu_run(P)
    sc = CFG.scenarios
    on_strip = [r for r in rec if sc.split_mu_start <= r[1].x <= sc.split_mu_end]
    assert on_strip
    lam_fl = max(abs(r[2].slip_ratio[0]) for r in rec)
    lam_fr = max(abs(r[2].slip_ratio[1]) for r in rec)
    assert lam_fl <= LAM_MAX and lam_fr <= LAM_MAX
    assert max(abs(r[2].slip_ratio[0]) for r in on_strip) > ONSET      # it was needed
    # without it the left wheel spins up on the strip
    p_off = dataclasses.replace(P, anti_slip_onset=float("inf"))
    rec_off = _split_mu_run(p_off)
    assert max(abs(r[2].slip_ratio[0]) for r in rec_off) > 1.0
