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

Model "bench" (one per side, binary64 only: the angles grow without bound and the
encoder resolves 4.8e-5 rad, finer than binary32 beyond 800 rad, 8 s at 100 rad/s): inputs the DM
torque and the dyno command, held over the control sample; the sample's plant sub-steps
(one exact ZOH step each, the rows of each sub-step a parameter computed from the
configuration by params.bench_matrices, so the step is + - * and the limit selects
only), then the encoder count floor(theta_d / rad_per_count) and the speed from the
count difference. Outputs the shaft speeds, dyno torque, shaft torque and the encoder
speed at the end of the sample.
"""
from __future__ import annotations

import sys
from typing import NamedTuple

from .. import elementary
from ..model import Model
from ..ops import FLOAT64
from ..signals import Signal
from .params import ParamView, plant_params, subset


class BenchState(NamedTuple):
    theta_m: float      # DM shaft angle, rad
    theta_d: float      # dyno shaft angle, rad
    omega_m: float      # DM speed, rad/s
    omega_d: float      # dyno speed, rad/s
    t_dyno: float       # dyno air-gap torque (lag state), N m, positive = motoring


def initial_bench_state(omega0, t_dyno: float = 0.0, ops=FLOAT64) -> BenchState:
    """Both shafts at omega0 (rad/s), zero angles and twist, dyno torque t_dyno."""
    zero = ops.const(0.0)
    return BenchState(zero, zero, omega0, omega0, ops.const(t_dyno))


def dyno_command_limit(t_cmd, p, ops=FLOAT64):
    """The dyno command clipped to +-dyno_torque_max."""
    t_max = p.dyno_torque_max
    return ops.where(t_cmd > t_max, t_max, ops.where(t_cmd < -t_max, -t_max, t_cmd))


def advance(s: BenchState, t_dm, t_dyno_cmd, rows, theta_row, p, ops=FLOAT64,
            limited=None) -> BenchState:
    """One exact (zero-order hold) step with the rows of its discretisation (see
    params._rows): z(k+1) = rows . (z, u), theta_d(k+1) = theta_d(k) + theta_row . (z, u).
    limited: `dyno_command_limit(t_dyno_cmd)`, if already known."""
    zero = ops.const(0.0)
    cmd = dyno_command_limit(t_dyno_cmd, p, ops) if limited is None else limited
    wm, wd, td = s.omega_m, s.omega_d, s.t_dyno
    motoring_too_fast = ops.logic_and(ops.fabs(wd) >= p.dyno_speed_max, cmd * wd > zero)
    u2 = ops.where(motoring_too_fast, zero, cmd)           # no motoring beyond top speed
    tw = s.theta_m - s.theta_d
    r0, r1, r2, r3 = rows
    h = theta_row
    tw1 = r0[0] * tw + r0[1] * wm + r0[2] * wd + r0[3] * td + r0[4] * t_dm + r0[5] * u2
    wm1 = r1[0] * tw + r1[1] * wm + r1[2] * wd + r1[3] * td + r1[4] * t_dm + r1[5] * u2
    wd1 = r2[0] * tw + r2[1] * wm + r2[2] * wd + r2[3] * td + r2[4] * t_dm + r2[5] * u2
    td1 = r3[0] * tw + r3[1] * wm + r3[2] * wd + r3[3] * td + r3[4] * t_dm + r3[5] * u2
    th_d = s.theta_d + (h[0] * tw + h[1] * wm + h[2] * wd + h[3] * td + h[4] * t_dm + h[5] * u2)
    return BenchState(th_d + tw1, th_d, wm1, wd1, td1)


def bench_step(state: BenchState, t_dm, t_dyno_cmd, p, ops=FLOAT64) -> BenchState:
    """Advance one bench side by bench.plant_step with T_dm and the dyno command held (N m)."""
    return advance(state, t_dm, t_dyno_cmd, p.bench_rows, p.bench_theta_row, p, ops)


def bench_sample_step(state: BenchState, t_dm, t_dyno_cmd, p, ops=FLOAT64) -> BenchState:
    """Advance by one whole control sample (substeps plant steps) in one exact step.

    Equal to `substeps` calls of `bench_step` with the same held inputs (up to rounding,
    and except that the dyno top-speed check is made once per sample).
    """
    return advance(state, t_dm, t_dyno_cmd, p.bench_rows_sample, p.bench_theta_row_sample, p, ops)


def shaft_torque(state: BenchState, p, ops=FLOAT64):
    """T_shaft = K (theta_m - theta_d) + D (omega_m - omega_d), N m (DM -> dyno positive)."""
    return p.shaft_k * (state.theta_m - state.theta_d) + p.shaft_d * (state.omega_m - state.omega_d)


def encoder_count(theta, p, ops=FLOAT64):
    """Encoder count of a shaft angle: floor(theta / (2 pi / counts_per_rev)), an integer
    as a real (exact for |count| <= 2^51)."""
    return ops.floor(theta / p.rad_per_count)


def measured_speed(count, count_prev, p, ops=FLOAT64):
    """Speed from two counts one control sample apart, rad/s (resolution 2 pi / (cpr ts))."""
    return (count - count_prev) * p.rad_per_count / p.sample_time


# --------------------------------------------------------------------------------------
# the model (one bench side: two instances in the loop)
# --------------------------------------------------------------------------------------
INPUTS = (
    Signal("t_dm", unit="N*m", range=("-dyno_torque_max", "dyno_torque_max"),
           doc="air-gap torque of the DM under test over the sample (the bench is sized for it)"),
    Signal("torque_cmd", unit="N*m", range=("-dyno_torque_max", "dyno_torque_max"),
           doc="dyno torque command of the speed controller (positive = motoring)"),
)
OUTPUTS = (
    Signal("omega_m", unit="rad/s", doc="DM speed at the end of the sample"),
    Signal("omega_d", unit="rad/s", doc="dyno speed at the end of the sample"),
    Signal("t_dyno", unit="N*m", doc="dyno air-gap torque at the end of the sample"),
    Signal("t_shaft", unit="N*m", doc="shaft torque K twist + D twist rate (the torque sensor)"),
    Signal("omega_meas", unit="rad/s", doc="dyno speed from the encoder over the sample"),
)
STATE = (
    Signal("theta_m", unit="rad", doc="DM shaft angle"),
    Signal("theta_d", unit="rad", doc="dyno shaft angle"),
    Signal("omega_m", unit="rad/s", doc="DM speed"),
    Signal("omega_d", unit="rad/s", doc="dyno speed"),
    Signal("t_dyno", unit="N*m", doc="dyno air-gap torque (lag state)"),
    Signal("count", doc="encoder count at the end of the last sample (an integer)"),
    Signal("omega_meas", unit="rad/s", doc="encoder speed of the last sample"),
    Signal("t_shaft", unit="N*m", doc="shaft torque at the end of the last sample (the torque sensor)"),
)


def param_signals(p: dict) -> tuple[Signal, ...]:
    n = len(p["zoh_theta"])
    return (
        Signal("zoh_rows", (4 * n, 6), doc="exact ZOH discretisation of the plant sub-steps, "
               "rows 4j..4j+3 for sub-step j: z(j+1) = row . (twist, omega_m, omega_d, t_dyno, "
               "t_dm, t_dyno_cmd)"),
        Signal("zoh_theta", (n, 6), doc="row of the dyno angle increment of each sub-step"),
        Signal("dyno_torque_max", unit="N*m", doc="dyno torque limit"),
        Signal("dyno_speed_max", unit="rad/s", doc="dyno top speed: no motoring at or beyond it"),
        Signal("shaft_k", unit="N*m/rad", doc="shaft stiffness K"),
        Signal("shaft_d", unit="N*m*s/rad", doc="shaft damping D"),
        Signal("rad_per_count", unit="rad", doc="encoder resolution 2 pi / counts_per_rev"),
        Signal("sample_time", unit="s", doc="control sample (the speed measurement interval)"),
        Signal("omega_initial", unit="rad/s", doc="speed of both shafts after reset"),
    )


def scenario_params(cfg, scenario) -> dict:
    """The bench's parameters for a scenario (its initial speed) from the configuration."""
    pp = plant_params(cfg)
    return dict(subset(pp, ("dyno_torque_max", "dyno_speed_max", "shaft_k", "shaft_d",
                            "rad_per_count", "sample_time")),
                zoh_rows=tuple(pp.bench_rows) * pp.substeps,
                zoh_theta=(pp.bench_theta_row,) * pp.substeps,
                omega_initial=cfg.driveline.gear_ratio * scenario.vx0 / cfg.vehicle.rolling_radius)


def params_from_config(cfg) -> dict:
    """The bench's parameters (SI) for the default scenario (the DLC's initial speed)."""
    from ..scenarios.definitions import build_scenario
    return scenario_params(cfg, build_scenario("dlc", cfg))


def initial_state(p: dict, ops) -> dict:
    """Both shafts at omega_initial, no twist, no dyno torque, the encoder at its zero."""
    s = initial_bench_state(p["omega_initial"], 0.0, ops)
    return dict(s._asdict(), count=ops.const(0.0), omega_meas=s.omega_m,  # floor(0 / q) = 0
                t_shaft=shaft_torque(s, ParamView.of(p), ops))


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One control sample: the sub-steps of the exact shaft, then the encoder."""
    pv = ParamView.of(p)
    s = BenchState(*(state[name] for name in BenchState._fields))
    t_dm, cmd = inputs["t_dm"], inputs["torque_cmd"]
    limited = dyno_command_limit(cmd, pv, ops)             # the same over the sub-steps
    rows = p["zoh_rows"]
    for j, theta_row in enumerate(p["zoh_theta"]):          # the plant sub-steps
        s = advance(s, t_dm, cmd, rows[4 * j:4 * j + 4], theta_row, pv, ops, limited)
    count = encoder_count(s.theta_d, pv, ops)
    omega_meas = measured_speed(count, state["count"], pv, ops)
    t_shaft = shaft_torque(s, pv, ops)
    new = dict(s._asdict(), count=count, omega_meas=omega_meas, t_shaft=t_shaft)
    out = {"omega_m": s.omega_m, "omega_d": s.omega_d, "t_dyno": s.t_dyno,
           "t_shaft": t_shaft, "omega_meas": omega_meas}
    return new, out


MODEL = Model(
    name="bench", c_prefix="dynogen_bench",
    doc="one side of the test bench: DM and dyno on the elastic shaft, dyno torque loop, encoder",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=param_signals,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(elementary, sys.modules[__name__]), precisions=("f64",),
    title="Test bench side (hardware stand-in)")
