"""One side of the test bench: DM and dynamometer coupled by a torsionally elastic shaft.

    Jm domega_m/dt = T_dm - T_shaft
    Jd domega_d/dt = T_shaft + T_dyno          (dyno torque positive = motoring)
    T_shaft        = K (theta_m - theta_d) + D (omega_m - omega_d)
    tau dT_dyno/dt = T_cmd - T_dyno            (dyno PMSM torque loop, first-order lag)

Table II gives Jm, Jd, K, D; the shaft mode has omega_n = sqrt(K (1/Jm + 1/Jd)),
about 132 Hz; Table II's D = 0.005 is printed without a unit and is read as the damping
ratio of that mode (D = 0.175 N*m*s/rad; as N*m*s/rad the mode would be damped 35 times
less, at zeta = 1.4e-4). The mode is integrated exactly:
the linear system is discretised once (params.bench_matrices: matrix exponential of
the augmented [A B; 0 0]) for T_dm and T_cmd held constant over the step (zero-order
hold), so any step size is stable and the result at the sample points is the exact
solution for held inputs. The rigid-body angle theta_d is advanced additively (see
params._rows) so it can grow without bound without disturbing the twist.

The dyno command is clipped to +-dyno_torque_max (the lag state then stays inside the
limits) and has no motoring part at or beyond dyno_speed_max.

Speed sensor: an incremental encoder with counts_per_rev counts per revolution; the
controller's speed is the count difference over one control sample.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .params import PlantParams


class BenchState(NamedTuple):
    theta_m: float      # DM shaft angle, rad
    theta_d: float      # dyno shaft angle, rad
    omega_m: float      # DM speed, rad/s
    omega_d: float      # dyno speed, rad/s
    t_dyno: float       # dyno air-gap torque (lag state), N m, positive = motoring


def initial_bench_state(omega0: float, t_dyno: float = 0.0) -> BenchState:
    """Both shafts at omega0 (rad/s), zero angles and twist, dyno torque t_dyno."""
    return BenchState(0.0, 0.0, omega0, omega0, t_dyno)


def _dyno_command(t_cmd: float, omega_d: float, p: PlantParams) -> float:
    t_max = p.dyno_torque_max
    cmd = t_max if t_cmd > t_max else (-t_max if t_cmd < -t_max else t_cmd)
    if abs(omega_d) >= p.dyno_speed_max and cmd * omega_d > 0.0:
        cmd = 0.0
    return cmd


def _advance(s: BenchState, t_dm: float, t_dyno_cmd: float, rows, theta_row,
             p: PlantParams) -> BenchState:
    u2 = _dyno_command(t_dyno_cmd, s.omega_d, p)
    tw = s.theta_m - s.theta_d
    wm, wd, td = s.omega_m, s.omega_d, s.t_dyno
    r0, r1, r2, r3 = rows
    h = theta_row
    tw1 = r0[0] * tw + r0[1] * wm + r0[2] * wd + r0[3] * td + r0[4] * t_dm + r0[5] * u2
    wm1 = r1[0] * tw + r1[1] * wm + r1[2] * wd + r1[3] * td + r1[4] * t_dm + r1[5] * u2
    wd1 = r2[0] * tw + r2[1] * wm + r2[2] * wd + r2[3] * td + r2[4] * t_dm + r2[5] * u2
    td1 = r3[0] * tw + r3[1] * wm + r3[2] * wd + r3[3] * td + r3[4] * t_dm + r3[5] * u2
    th_d = s.theta_d + (h[0] * tw + h[1] * wm + h[2] * wd + h[3] * td + h[4] * t_dm + h[5] * u2)
    return BenchState(th_d + tw1, th_d, wm1, wd1, td1)


def bench_step(state: BenchState, t_dm: float, t_dyno_cmd: float, p: PlantParams) -> BenchState:
    """Advance one bench side by bench.plant_step with T_dm and the dyno command held (N m)."""
    return _advance(state, t_dm, t_dyno_cmd, p.bench_rows, p.bench_theta_row, p)


def bench_sample_step(state: BenchState, t_dm: float, t_dyno_cmd: float,
                      p: PlantParams) -> BenchState:
    """Advance by one whole control sample (substeps plant steps) in one exact step.

    Equal to `substeps` calls of `bench_step` with the same held inputs (up to rounding,
    and except that the dyno top-speed check is made once per sample).
    """
    return _advance(state, t_dm, t_dyno_cmd, p.bench_rows_sample, p.bench_theta_row_sample, p)


def shaft_torque(state: BenchState, p: PlantParams) -> float:
    """T_shaft = K (theta_m - theta_d) + D (omega_m - omega_d), N m (DM -> dyno positive)."""
    return p.shaft_k * (state.theta_m - state.theta_d) + p.shaft_d * (state.omega_m - state.omega_d)


def encoder_count(theta: float, p: PlantParams) -> int:
    """Encoder count of a shaft angle: floor(theta / (2 pi / counts_per_rev))."""
    return math.floor(theta / p.rad_per_count)


def measured_speed(count: int, count_prev: int, p: PlantParams) -> float:
    """Speed from two counts one control sample apart, rad/s (resolution 2 pi / (cpr ts))."""
    return (count - count_prev) * p.rad_per_count / p.sample_time
