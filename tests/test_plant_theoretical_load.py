"""Theoretical load (16)-(22) against the vehicle model it must describe."""
import math
import random

import pytest

from dynogen.config import load_config
from dynogen.plant import theoretical_load as tl
from dynogen.plant import vehicle
from dynogen.plant.params import plant_params

CFG = load_config()
P = plant_params(CFG)
VEH, DL, TYRE = CFG.vehicle, CFG.driveline, CFG.tyre
M, G_ACC, RW, GEAR, ETA = VEH.mass, VEH.gravity, VEH.rolling_radius, DL.gear_ratio, VEH.driveline_efficiency
DT = CFG.controller.sample_time
MU4 = (TYRE.mu_nominal,) * 4


def resistance_torque_expected(v):
    """(18), (19) at constant speed on the level, with the paper's km/h constant."""
    f_r = M * G_ACC * VEH.rolling_resistance + VEH.drag_coefficient * VEH.frontal_area * (3.6 * v) ** 2 / 21.15
    return f_r * RW / (ETA * GEAR)


def test_equivalent_inertia_from_the_kinetic_energy():
    # (16): kinetic energy of body + rotating parts at v, all rolling without slip,
    # equated to 1/2 J_e omega_2^2 with omega_2 = G v / R_w (DM rotors excluded)
    v = 7.0
    w1 = v / RW
    w2 = GEAR * w1
    energy = 0.5 * M * v * v + 2 * 0.5 * DL.part1_inertia * w1 ** 2 + 2 * 0.5 * DL.part2_inertia * w2 ** 2 \
        + 2 * 0.5 * DL.wheel_inertia * w1 ** 2
    assert tl.equivalent_inertia(P) == pytest.approx(2 * energy / w2 ** 2, rel=1e-12)


@pytest.mark.parametrize("v", [3.0, 5.5, 15.0, 30.0])
def test_resistance_torque_at_constant_speed(v):
    assert tl.resistance_torque(v, 0.0, P) == pytest.approx(resistance_torque_expected(v), rel=1e-12)


@pytest.mark.parametrize("v", [5.5, 15.0, 30.0])
def test_theoretical_load_at_constant_speed_is_the_resistance_torque(v):
    """Drive the plant straight with T_R/2 on each DM: the speed holds, and (20)-(22)
    and the plant's own shaft load both give T_R/2 per DM."""
    t_half = resistance_torque_expected(v) / 2
    # start in the steady state: the front tyres at the drive slip that carries the
    # traction, F_x = Cx lambda / (1 + lambda) (unsaturated Dugoff)
    fx = t_half * GEAR / RW
    lam = fx / (TYRE.longitudinal_stiffness - fx)
    s = vehicle.initial_state(P, v)
    w_f = v * (1 + lam) / RW
    s = s._replace(omega=(w_f, w_f) + s.omega[2:])
    for _ in range(int(2.0 / DT)):
        s, out = vehicle.step(s, 0.0, t_half, t_half, MU4, P, DT)
    assert s.vx == pytest.approx(v, rel=1e-6)
    assert abs(out.dvx) < 1e-6
    t_dl, t_dr = tl.distributed_load(s, out, 0.0, P)
    assert t_dl == pytest.approx(t_half, rel=1e-5) and t_dr == pytest.approx(t_half, rel=1e-5)
    assert t_dl + t_dr == pytest.approx(resistance_torque_expected(v), rel=1e-5)
    for side in ("l", "r"):
        assert tl.dm_shaft_load(out, side, P) == pytest.approx(t_half, rel=1e-6)


def test_sum_of_the_distributed_load_is_exactly_20():
    rng = random.Random(7)
    s = vehicle.initial_state(P, 10.0)
    for _ in range(300):
        delta = rng.uniform(-0.3, 0.3)
        s, out = vehicle.step(s, delta, rng.uniform(-80, 80), rng.uniform(-80, 80), MU4, P, DT)
        t_dl, t_dr = tl.distributed_load(s, out, delta, P)
        j_e = tl.equivalent_inertia(P)
        t_d = j_e * GEAR * out.dvx / RW + resistance_torque_expected(s.vx)
        assert t_dl + t_dr == pytest.approx(t_d, rel=1e-12, abs=1e-9)


def test_straight_acceleration_the_sum_matches_the_plant():
    """With the corrected J_e the total theoretical load equals the plant's shaft loads
    in straight-line acceleration (the paper's single-driveline J_e would not)."""
    s = vehicle.initial_state(P, 5.0)
    for _ in range(int(2.0 / DT)):
        s, out = vehicle.step(s, 0.0, 60.0, 60.0, MU4, P, DT)
    plant_total = tl.dm_shaft_load(out, "l", P) + tl.dm_shaft_load(out, "r", P)
    t_dl, t_dr = tl.distributed_load(s, out, 0.0, P)
    assert t_dl + t_dr == pytest.approx(plant_total, rel=2e-3)
    j_paper = M * RW ** 2 / GEAR ** 2 + DL.part1_inertia / GEAR ** 2 + DL.part2_inertia
    paper_total = j_paper * GEAR * out.dvx / RW + resistance_torque_expected(s.vx)
    assert abs(paper_total - plant_total) > 0.02 * plant_total
    assert t_dl == pytest.approx(t_dr, rel=1e-12)


def test_dm_shaft_load_is_the_dm_torque_less_its_rotor_inertia():
    s = vehicle.initial_state(P, 8.0)
    for k in range(50):
        tq_l, tq_r = 40.0 + k, 10.0 - k
        s, out = vehicle.step(s, 0.05, tq_l, tq_r, MU4, P, DT)
        assert tl.dm_shaft_load(out, "l", P) + DL.dm_inertia * out.ddm_speed_l == pytest.approx(tq_l, rel=1e-9)
        assert tl.dm_shaft_load(out, "r", P) + DL.dm_inertia * out.ddm_speed_r == pytest.approx(tq_r, abs=1e-9)
    with pytest.raises(ValueError):
        tl.dm_shaft_load(out, "x", P)


@pytest.mark.parametrize("extra", [8.0, -8.0])
def test_left_right_split_follows_the_vehicle_in_a_steady_turn(extra):
    """Steady left turn with a torque difference on the DMs: (21)-(22) must put the
    larger load on the same DM as the plant, with a similar size."""
    v0, delta = 10.0, 0.03
    base = resistance_torque_expected(v0) / 2
    s = vehicle.initial_state(P, v0)
    for _ in range(int(6.0 / DT)):
        t = base + 200.0 * (v0 - s.vx)
        s, out = vehicle.step(s, delta, t - extra, t + extra, MU4, P, DT)
    assert abs(out.dr) < 1e-3 and s.r > 0.05
    plant_l, plant_r = tl.dm_shaft_load(out, "l", P), tl.dm_shaft_load(out, "r", P)
    t_dl, t_dr = tl.distributed_load(s, out, delta, P)
    assert (plant_r - plant_l) * extra > 0                     # the plant: right carries +extra
    assert (t_dr - t_dl) * (plant_r - plant_l) > 0             # same DM carries more load
    assert t_dr - t_dl == pytest.approx(plant_r - plant_l, rel=0.05)


def test_yaw_acceleration_loads_the_right_dm():
    # a positive dr/dt needs more right traction: (22) must raise T_dr
    s = vehicle.initial_state(P, 10.0)
    s, out = vehicle.step(s, 0.0, 10.0, 10.0, MU4, P, DT)
    out_yaw = out._replace(dr=1.0)
    t_dl, t_dr = tl.distributed_load(s, out, 0.0, P)
    y_dl, y_dr = tl.distributed_load(s, out_yaw, 0.0, P)
    assert y_dr > t_dr and y_dl < t_dl
    assert (y_dr - y_dl) - (t_dr - t_dl) == pytest.approx(
        2 * RW * VEH.yaw_inertia * 1.0 / (VEH.track_front * ETA * GEAR), rel=1e-9)
