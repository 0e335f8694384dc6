"""Bench side (DM - shaft - dyno), dyno torque loop, encoder, and the DM torque lag."""
import dataclasses
import math
import random

import numpy as np
import pytest

from dynogen.config import load_config
from dynogen.plant import bench, drive_motor
from dynogen.plant.params import bench_matrices, plant_params

CFG = load_config()
P = plant_params(CFG)
BN = CFG.bench
JM, JD, K, D = BN.dm_inertia, BN.dyno_inertia, BN.shaft_stiffness, P.shaft_d
H = BN.plant_step
TAU = BN.dyno_torque_time_constant


def twist(s):
    return s.theta_m - s.theta_d


def deriv(x, t_dm, t_cmd, d=D):
    """Right-hand side of the bench ODE, state (theta_m, theta_d, omega_m, omega_d, t_dyno)."""
    th_m, th_d, w_m, w_d, t_dy = x
    t_sh = K * (th_m - th_d) + d * (w_m - w_d)
    return (w_m, w_d, (t_dm - t_sh) / JM, (t_sh + t_dy) / JD, (t_cmd - t_dy) / TAU)


def rk4(x, t_dm, t_cmd, h):
    k1 = deriv(x, t_dm, t_cmd)
    k2 = deriv(tuple(a + 0.5 * h * b for a, b in zip(x, k1)), t_dm, t_cmd)
    k3 = deriv(tuple(a + 0.5 * h * b for a, b in zip(x, k2)), t_dm, t_cmd)
    k4 = deriv(tuple(a + h * b for a, b in zip(x, k3)), t_dm, t_cmd)
    return tuple(a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4))


def test_shaft_mode_frequency_and_decay_match_the_analytic_values():
    omega_n = math.sqrt(K * (1 / JM + 1 / JD))
    zeta = D * (1 / JM + 1 / JD) / (2 * omega_n)
    assert 125 < omega_n / (2 * math.pi) < 140                  # the ~132 Hz of Table II
    phi0 = 1e-3
    s = bench.BenchState(phi0, 0.0, 0.0, 0.0, 0.0)
    t_end = 1.0
    crossings, prev, t = [], twist(s), 0.0
    peaks = []
    prev2 = None
    for k in range(int(round(t_end / H))):
        s = bench.bench_step(s, 0.0, 0.0, P)
        t = (k + 1) * H
        cur = twist(s)
        if prev > 0 >= cur or prev < 0 <= cur:
            crossings.append(t - H * cur / (cur - prev))
        if prev2 is not None and prev > prev2 and prev >= cur and t > t_end - 0.02:
            peaks.append((prev, t - H))
        prev2, prev = prev, cur
    period = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    omega_d = omega_n * math.sqrt(1 - zeta * zeta)
    assert 2 * math.pi / period == pytest.approx(omega_d, rel=1e-6)
    # envelope exp(-zeta omega_n t): peaks sampled at 10 kHz sit within (omega_n H)^2/2 of the top
    assert peaks
    for peak, t_peak in peaks:
        assert peak == pytest.approx(phi0 * math.exp(-zeta * omega_n * t_peak), rel=4e-3)
        assert peak < phi0 * math.exp(-zeta * omega_n * (t_peak - H))


def test_exact_discretisation_matches_a_fine_step_reference():
    rng = random.Random(3)
    s = bench.initial_bench_state(50.0)
    x = tuple(s)
    worst = 0.0
    sub = 50                        # RK4 at plant_step / 50: its own error is ~1e-12 here
    for k in range(600):
        t_dm = 30.0 * math.sin(k * 0.013) + rng.uniform(-5, 5)
        t_cmd = -20.0 + rng.uniform(-5, 5)
        s = bench.bench_step(s, t_dm, t_cmd, P)
        for _ in range(sub):
            x = rk4(x, t_dm, t_cmd, H / sub)
        shaft_ref = K * (x[0] - x[1]) + D * (x[2] - x[3])
        worst = max(worst, abs(bench.shaft_torque(s, P) - shaft_ref))
        assert s.omega_m == pytest.approx(x[2], rel=1e-9, abs=1e-9)
        assert s.omega_d == pytest.approx(x[3], rel=1e-9, abs=1e-9)
        assert s.t_dyno == pytest.approx(x[4], rel=1e-9, abs=1e-9)
    assert worst < 1e-6                                           # N m, against ~30 N m


def test_discretisation_is_stable():
    _, _, phi, _ = bench_matrices(JM, JD, K, D, TAU, H)
    radius = max(abs(np.linalg.eigvals(phi)))
    assert radius <= 1.0 + 1e-12
    # explicit Euler at the same step is not: its shaft-mode eigenvalue lies outside the unit circle
    a, _, _, _ = bench_matrices(JM, JD, K, D, TAU, H)
    assert max(abs(np.linalg.eigvals(np.eye(5) + H * a))) > 1.0


def test_energy_balance():
    """Kinetic + spring energy change = input work - damping loss, over 10 000 steps.

    T_dm is held over each step (zero-order hold), so its work over a step is exactly
    T_dm (theta_m(k+1) - theta_m(k)); the dyno torque is held constant (lag state at its
    command), so its work is t_dyno * delta theta_d. The damping loss, the integral of
    D (omega_m - omega_d)^2, is taken per step with the end-corrected trapezoid rule
    (Euler-Maclaurin: remainder h^4 / 720 times the 4th derivative of the integrand,
    about (2 omega_n h)^4 / 720 ~ 1e-6 of the loss); the loss is at most of the order of
    the work, so quadrature contributes at most ~1e-6 of the work, rounding ~1e-13.
    Tolerance: 1e-5 of the work. For scale: a first-order integration error of the
    shaft mode would be of order omega_n h ~ 0.1.
    """
    for d in (D, 0.01 * D):
        jm, jd = JM, JD
        p = P if d == D else _params_with_damping(d)
        t_dy = -15.0
        s = bench.initial_bench_state(100.0, t_dyno=t_dy)
        rng = random.Random(5)

        def energy(st):
            return 0.5 * jm * st.omega_m ** 2 + 0.5 * jd * st.omega_d ** 2 + 0.5 * K * twist(st) ** 2

        def loss_rate(st, t_dm):
            dw = st.omega_m - st.omega_d
            t_sh = K * twist(st) + d * dw
            ddw = (t_dm - t_sh) / jm - (t_sh + st.t_dyno) / jd
            return d * dw * dw, 2 * d * dw * ddw

        e0 = energy(s)
        work = loss = 0.0
        for k in range(10000):
            # square wave near the shaft resonance plus noise: excites the damped mode
            t_dm = 20.0 + (30.0 if math.sin(2 * math.pi * 130.0 * k * H) > 0 else -30.0) \
                + rng.uniform(-10, 10)
            s1 = bench.bench_step(s, t_dm, t_dy, p)
            f0, g0 = loss_rate(s, t_dm)
            f1, g1 = loss_rate(s1, t_dm)
            loss += H / 2 * (f0 + f1) - H * H / 12 * (g1 - g0)
            work += t_dm * (s1.theta_m - s.theta_m) + t_dy * (s1.theta_d - s.theta_d)
            s = s1
        assert energy(s) - e0 == pytest.approx(work - loss, abs=1e-5 * abs(work))
        assert s.t_dyno == pytest.approx(t_dy, rel=1e-12)
        assert loss > 1e-3 * abs(work)       # the damping term is far above the tolerance


def _params_with_damping(d):
    ratio = CFG.bench.shaft_damping_ratio * d / D
    return plant_params(dataclasses.replace(CFG, bench=dataclasses.replace(CFG.bench, shaft_damping_ratio=ratio)))


def test_sample_step_equals_the_plant_steps():
    s1 = s2 = bench.initial_bench_state(80.0)
    for k in range(200):
        t_dm, t_cmd = 10.0 + 0.1 * k, -12.0
        for _ in range(P.substeps):
            s1 = bench.bench_step(s1, t_dm, t_cmd, P)
        s2 = bench.bench_sample_step(s2, t_dm, t_cmd, P)
    for a, b in zip(s1, s2):
        assert a == pytest.approx(b, rel=1e-10, abs=1e-9)


def test_dyno_torque_lag_and_limits():
    s = bench.initial_bench_state(10.0)
    n = int(round(TAU / H * 10))
    for k in range(n):
        s = bench.bench_step(s, 0.0, 40.0, P)
        t = (k + 1) * H
        assert s.t_dyno == pytest.approx(40.0 * (1 - math.exp(-t / TAU)), rel=1e-9)
    s = bench.initial_bench_state(10.0)
    for _ in range(n):
        s = bench.bench_step(s, 0.0, 1e4, P)
    assert BN.dyno_torque_max * 0.99 < s.t_dyno <= BN.dyno_torque_max
    # beyond top speed: no motoring torque, braking torque still available
    fast = bench.BenchState(0.0, 0.0, BN.dyno_speed_max, BN.dyno_speed_max, 50.0)
    s = bench.bench_step(fast, 0.0, 100.0, P)
    assert s.t_dyno < 50.0
    s = bench.bench_step(fast._replace(t_dyno=0.0), 0.0, -100.0, P)
    assert s.t_dyno < 0.0


def test_encoder_counts_and_speed_resolution():
    cpr = BN.encoder_counts_per_rev
    q = 2 * math.pi / cpr
    assert bench.encoder_count(0.0, P) == 0
    assert bench.encoder_count(5.5 * q, P) == 5
    assert bench.encoder_count(-0.5 * q, P) == -1
    assert bench.encoder_count(2 * math.pi * 3 + 0.5 * q, P) == 3 * cpr
    ts = CFG.controller.sample_time
    for omega in (0.3, 57.0, 600.0):
        theta0 = 1.234
        c0 = bench.encoder_count(theta0, P)
        c1 = bench.encoder_count(theta0 + omega * ts, P)
        w = bench.measured_speed(c1, c0, P)
        assert abs(w - omega) <= q / ts
        assert (w / (q / ts)) == pytest.approx(round(w / (q / ts)), abs=1e-9)   # quantised
    assert bench.measured_speed(10, 10, P) == 0.0


def test_shaft_torque_definition():
    s = bench.BenchState(0.002, 0.001, 10.0, 9.0, 0.0)
    assert bench.shaft_torque(s, P) == pytest.approx(K * 0.001 + D * 1.0, rel=1e-9)


def test_drive_motor_lag_reaches_the_command_with_its_time_constant():
    tau = CFG.driveline.dm_torque_time_constant
    dt = tau / 20
    t = 0.0
    for k in range(20):
        t = drive_motor.dm_torque_step(t, 80.0, 100.0, P, dt)
    assert t == pytest.approx(80.0 * (1 - math.exp(-1.0)), rel=1e-9)     # 63.2 % after tau
    for k in range(80):
        t = drive_motor.dm_torque_step(t, 80.0, 100.0, P, dt)
    assert t == pytest.approx(80.0, rel=0.01)                             # 99.3 % after 5 tau
    # one big step equals the many small ones (exact discretisation)
    assert drive_motor.dm_torque_step(0.0, 80.0, 100.0, P, tau) == pytest.approx(
        80.0 * (1 - math.exp(-1.0)), rel=1e-12)


def test_drive_motor_limits():
    t_max = CFG.driveline.dm_torque_max
    w_max = CFG.driveline.dm_speed_max
    t = 0.0
    for _ in range(1000):
        t = drive_motor.dm_torque_step(t, 10 * t_max, 100.0, P, 1e-3)
    assert t == pytest.approx(t_max, rel=1e-9) and t <= t_max
    assert drive_motor.dm_torque_step(0.0, 50.0, w_max * 1.01, P, 1.0) == pytest.approx(0.0, abs=1e-9)
    assert drive_motor.dm_torque_step(0.0, -50.0, w_max * 1.01, P, 1.0) < -49.0   # braking allowed
    assert drive_motor.dm_torque_step(0.0, 50.0, -w_max * 1.01, P, 1.0) > 49.0    # braking in reverse
