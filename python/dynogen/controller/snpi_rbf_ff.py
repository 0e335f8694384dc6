"""SNPI-RBF with a bench observer and a feedforward of the load the real-time model predicts.

The DVRRT model that predicts the reference speed omega_ref(k+1) also knows the load it
puts on the DM shaft over the same sample, T_model = (J1/G^2 + J2) domega + F_x R_w / G
(`plant.theoretical_load.dm_shaft_load`, positive = resisting the DM), and with it the
DM's own torque over the sample, T_dm = Jm domega_ref + T_model (the model's DM rotor
Jm; the model and the bench get the same DM torque). With the dyno command of the last
sample (the RBF's input x1 = u(k-1) / rbf_torque_scale) they drive a model of the bench
(DM and dyno rotors on the compliant shaft, the dyno's torque lag: the configuration's
[bench]), corrected by the encoder's count:

  1. bench observer: z = (twist, omega_m, omega_d, T_dyno) is predicted over the last
     sample (exact zero-order-hold discretisation, the DM torque and the command held)
     and corrected, with a steady-state Kalman gain, by the encoder: no angle is
     accumulated, the state keeps eps, the estimated dyno angle less the counted one
     (the count is floor(theta / q), so theta lies in [count q, count q + q) and the
     innovation is q/2 - eps). The quantisation is the only measurement noise (q^2/12);
     an unknown torque of bench_observer_torque_noise on either rotor is the process
     noise. An innovation beyond bench_observer_resync counts (the start, a held
     sample) restarts the speeds from the encoder's, keeping the predicted twist, twist
     rate and dyno torque.
  2. yield of the dyno: held on the reference, the dyno leaves the DM end of the shaft
     ringing at sqrt(K / Jm) (94 Hz) after every DM torque step, damped by D alone. The
     dyno follows the reference offset by
         delta(k) = clamp(beta (T_shaft - T_model), +-share max(floor, |omega_ref|)),
     an admittance on the estimated shaft torque's excess over the model's load: the
     dyno yields to the oscillation and absorbs it, within a share of the 1 % speed
     error allowed sample by sample.
  3. feedforward: the dyno torque for which the bench model's omega_d(k+1) moves by what
     the reference moves over the sample plus the change of delta, given the estimated
     state and the DM torque (it carries the estimated shaft torque through the dyno's
     torque lag and the dyno inertia along domega_ref):
         u_ff = k_ff (omega_d + ts domega_ref + delta(k) - delta(k-1)
                      - Phi_d z - Gamma_d,dm T_dm) / Gamma_d,cmd
     (Phi_d, Gamma_d the omega_d row of the discretisation; one row of coefficients).
  4. the SNPI-RBF works on the observer's speed, y(k) = omega_d(k) + ts domega_ref(k)
     - delta(k-1) (the dyno speed at t(k+1) under the feedforward alone, less the
     intended offset), so e = omega_ref(k-1) + delta(k-1) - omega_d(k); the encoder's
     quantum (0.096 rad/s per sample) no longer kicks the command at every count nor
     drives the tuning. estimate_share blends y with the encoder's speed (0: the
     paper's y).

u_ff is added to the PI output of (24) before the clamp to the dyno and adhesion band
of (32) and before the conditional-integration decision (`snpi_rbf.step(...,
feedforward=...)`), so
  * the SNPI-RBF's equations (23)-(29) are unchanged: the neuron tunes Kp, Ki on the
    speed error, the RBF identifies the bench from the command it actually gets;
  * the command never leaves the band of (32);
  * the integrator stops when the whole command saturates, not the PI part alone.
The PI then corrects only what the prediction misses instead of waiting for the DM to
run ahead of the reference: with Table III's initial Kp = 5, the SNPI-RBF alone reaches
2.7 % speed error at the drive cycle's first launch. With load_ff_gain = 0 and
estimate_share = 0 the commands, gains and SNPI-RBF state are the SNPI-RBF's.

The input `load_model` (N*m) is validated like the others: NaN, infinite or outside
[-load_model_limit, load_model_limit] sets STATUS_INPUT_FAULT (zero torque, the whole
state, the observer's included, held).
"""
from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from ..config import BenchConfig
from ..signals import Signal
from . import snpi_rbf

INPUTS = snpi_rbf.INPUTS + (
    Signal("load_model", unit="N*m", range=("-load_model_limit", "load_model_limit"),
           doc="load the real-time model puts on the DM shaft over the sample, "
               "(J1/G^2 + J2) domega + F_x R_w / G (positive = resisting the DM)"),
)

FF_STATE = (
    Signal("obs_z", (4,), doc="bench observer z(k-1) = (twist rad, omega_m rad/s, "
                              "omega_d rad/s, T_dyno N*m)"),
    Signal("obs_eps", unit="rad", doc="estimated dyno angle less the counted angle, eps(k-1)"),
    Signal("obs_t_dm", unit="N*m", doc="DM torque over the last sample, T_dm(k-1)"),
    Signal("yield_offset", unit="rad/s", doc="the dyno's intended speed offset delta(k-1)"),
)

FF_PARAMS = (
    Signal("dm_inertia", unit="kg*m^2", doc="the model's DM rotor Jm: T_dm = Jm domega_ref "
                                           "+ load_model"),
    Signal("bench_rows", (3, 6), doc="twist, omega_m, omega_d at k+1 = row . (twist, omega_m, "
                                     "omega_d, T_dyno, T_dm, T_cmd) at k: the bench over ts, "
                                     "inputs held"),
    Signal("dyno_torque_row", (2,), doc="T_dyno(k+1) = row . (T_dyno, T_cmd): the dyno's "
                                        "torque lag over ts"),
    Signal("bench_theta_row", (6,), doc="theta_d(k+1) - theta_d(k) = row . (twist, omega_m, "
                                        "omega_d, T_dyno, T_dm, T_cmd)"),
    Signal("obs_gain", (5,), doc="steady-state Kalman gain of (twist, omega_m, omega_d, "
                                 "T_dyno, eps) on the innovation (per rad)"),
    Signal("ff_row", (6,), doc="u_ff = row . (twist, omega_m, omega_d, T_dyno, T_dm, "
                               "speed step): k_ff times the command that moves the predicted "
                               "omega_d(k+1) by the speed step"),
    Signal("shaft_stiffness", unit="N*m/rad"), Signal("shaft_damping", unit="N*m*s/rad"),
    Signal("half_count", unit="rad", doc="half the encoder quantum, q/2"),
    Signal("obs_resync", unit="rad", doc="innovation beyond which the observer restarts"),
    Signal("estimate_share", doc="share of the observer's speed in the SNPI-RBF's y"),
    Signal("yield_admittance", unit="rad/(N*m*s)", doc="beta: dyno speed offset per N*m of "
                                                       "shaft torque over the model's load"),
    Signal("yield_share", doc="bound of the offset: share of max(floor, |omega_ref|)"),
    Signal("yield_speed_floor", unit="rad/s"),
    Signal("load_model_limit", unit="N*m", doc="valid range of load_model: +-limit"),
)


# ---------------------------------------------------------------- parameters (config time)
def _expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential: Taylor series after scaling, then squaring."""
    norm = float(np.max(np.sum(np.abs(a), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    x = a / 2.0 ** squarings
    total, term = np.eye(len(a)), np.eye(len(a))
    for k in range(1, 30):
        term = term @ x / k
        total = total + term
    for _ in range(squarings):
        total = total @ total
    return total


def bench_discrete(jm, jd, k, d, tau, h):
    """(Phi, Gamma) of one bench side over h, state (twist, omega_m, omega_d, T_dyno,
    theta_d), inputs (T_dm, T_cmd, a torque on the dyno rotor), inputs held."""
    a = np.zeros((5, 5))
    b = np.zeros((5, 3))
    a[0, 1], a[0, 2] = 1.0, -1.0
    a[1, 0], a[1, 1], a[1, 2] = -k / jm, -d / jm, d / jm
    a[2, 0], a[2, 1], a[2, 2], a[2, 3] = k / jd, d / jd, -d / jd, 1.0 / jd
    a[3, 3] = -1.0 / tau
    a[4, 2] = 1.0
    b[1, 0], b[3, 1], b[2, 2] = 1.0 / jm, 1.0 / tau, 1.0 / jd
    aug = np.zeros((8, 8))
    aug[:5, :5], aug[:5, 5:] = a * h, b * h
    e = _expm(aug)
    return e[:5, :5], e[:5, 5:]


def kalman_gain(phi, gam, noise_torque, q):
    """Steady-state Kalman gain (predicted -> corrected) of the bench observer: the
    angle theta_d measured with the quantisation's variance q^2/12, an unknown torque of
    standard deviation noise_torque held over each sample on the DM and on the dyno."""
    g = gam[:, (0, 2)]
    qn = noise_torque ** 2 * (g @ g.T)
    r = q * q / 12.0
    hm = np.zeros((1, 5))
    hm[0, 4] = 1.0
    p = np.eye(5) * 1e-6
    gain = np.zeros(5)
    for _ in range(100000):
        pm = phi @ p @ phi.T + qn
        s = float((hm @ pm @ hm.T)[0, 0]) + r
        new = (pm @ hm.T).ravel() / s
        p = pm - np.outer(new, hm @ pm)
        p = 0.5 * (p + p.T)
        if np.max(np.abs(new - gain)) <= 1e-15 * max(1.0, float(np.max(np.abs(new)))):
            gain = new
            break
        gain = new
    return gain


def params_from_config(cfg: BenchConfig) -> dict:
    """The SNPI-RBF's parameters and the feedforward's (SI)."""
    ctl, bn = cfg.controller, cfg.bench
    p = snpi_rbf.params_from_config(cfg)
    ts = ctl.sample_time
    jm, jd, k = bn.dm_inertia, bn.dyno_inertia, bn.shaft_stiffness
    d = 2.0 * bn.shaft_damping_ratio * math.sqrt(k * jm * jd / (jm + jd))
    phi, gam = bench_discrete(jm, jd, k, d, bn.dyno_torque_time_constant, ts)
    q = 2.0 * math.pi / bn.encoder_counts_per_rev
    gain = kalman_gain(phi, gam, ctl.bench_observer_torque_noise, q)
    row = lambda i: tuple(float(phi[i, j]) for j in range(4)) + (float(gam[i, 0]),
                                                                   float(gam[i, 1]))
    g_cmd = float(gam[2, 1])
    ff = (-phi[2, 0], -phi[2, 1], 1.0 - phi[2, 2], -phi[2, 3], -gam[2, 0], 1.0)
    p.update({"dm_inertia": cfg.driveline.dm_inertia,
              "bench_rows": (row(0), row(1), row(2)),
              "dyno_torque_row": (float(phi[3, 3]), float(gam[3, 1])),
              "bench_theta_row": row(4),
              "obs_gain": tuple(float(x) if abs(x) > 1e-30 else 0.0 for x in gain),
              "ff_row": tuple(float(ctl.load_ff_gain * x / g_cmd) for x in ff),
              "shaft_stiffness": k, "shaft_damping": d, "half_count": 0.5 * q,
              "obs_resync": ctl.bench_observer_resync * q,
              "estimate_share": ctl.estimate_share,
              "yield_admittance": ctl.yield_admittance, "yield_share": ctl.yield_share,
              "yield_speed_floor": ctl.yield_speed_floor,
              "load_model_limit": ctl.load_model_limit})
    return p


def initial_state(p: dict, ops) -> dict:
    """The SNPI-RBF's initial state; the observer at rest (the first sample restarts it
    from the encoder)."""
    zero = ops.const(0.0)
    return {**snpi_rbf.initial_state(p, ops), "obs_z": (zero,) * 4, "obs_eps": zero,
            "obs_t_dm": zero, "yield_offset": zero}


# ---------------------------------------------------------------- the step
def _dot(row, values):
    acc = row[0] * values[0]
    for j in range(1, len(values)):
        acc = acc + row[j] * values[j]
    return acc


def load_feedforward(u_in: dict, state: dict, p: dict, ops):
    """(y(k), u_ff(k), state entries): the bench observer, the dyno's yield, the
    feedforward torque (N*m, torque_cmd's sign) and the speed the SNPI-RBF works on."""
    c = ops.const
    gain = p["obs_gain"]
    z0 = state["obs_z"]
    u_prev = state["rbf_x"][0] * p["rbf_torque_scale"]          # u(k-1), as the RBF keeps it
    # 1. observer: predict over the last sample, correct with the counted angle
    last = (*z0, state["obs_t_dm"], u_prev)
    z_pred = tuple(_dot(p["bench_rows"][i], last) for i in range(3)) + (
        p["dyno_torque_row"][0] * z0[3] + p["dyno_torque_row"][1] * u_prev,)
    eps_pred = (state["obs_eps"] + _dot(p["bench_theta_row"], last)
                - p["ts"] * u_in["omega_meas"])
    innov = p["half_count"] - eps_pred
    resync = ops.fabs(innov) > p["obs_resync"]
    # a restart takes the speed from the encoder and keeps the predicted twist, twist rate
    # and dyno torque (the rigid-body motion is what the start or a held sample loses)
    z_fresh = (z_pred[0], u_in["omega_meas"] + (z_pred[1] - z_pred[2]), u_in["omega_meas"],
               z_pred[3])
    z = tuple(ops.where(resync, z_fresh[i], z_pred[i] + gain[i] * innov) for i in range(4))
    eps = ops.where(resync, p["half_count"], eps_pred + gain[4] * innov)
    # 2. the dyno's yield to the shaft torque's excess over the model's load
    t_model = u_in["load_model"]
    t_shaft = p["shaft_stiffness"] * z[0] + p["shaft_damping"] * (z[1] - z[2])
    bound = p["yield_share"] * ops.fmax(ops.fabs(u_in["omega_ref"]), p["yield_speed_floor"])
    offset = ops.fmin(ops.fmax(p["yield_admittance"] * (t_shaft - t_model), -bound), bound)
    # 3. feedforward: omega_d(k+1) - omega_d(k) = ts domega_ref + the offset's change
    t_dm = p["dm_inertia"] * u_in["domega_ref"] + t_model
    step_ref = p["ts"] * u_in["domega_ref"]
    u_ff = _dot(p["ff_row"], (*z, t_dm, step_ref + (offset - state["yield_offset"])))
    # 4. the speed the SNPI-RBF works on
    y_obs = z[2] + step_ref - state["yield_offset"]
    y = u_in["omega_meas"] + p["estimate_share"] * (y_obs - u_in["omega_meas"])
    return y, u_ff, {"obs_z": z, "obs_eps": eps, "obs_t_dm": t_dm, "yield_offset": offset}


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """SNPI-RBF step (23)-(32) on the observer's speed, the feedforward added to the PI
    output of (24)."""
    return snpi_rbf.step(state, inputs, p, ops, signals=INPUTS, feedforward=load_feedforward)


def _model():
    base = snpi_rbf.model_of(
        "snpi-rbf-ff", "dynogen_snpi_ff",
        "SNPI-RBF speed controller (23)-(32) plus a bench observer and a feedforward of the "
        "real-time model's DM load", step, inputs=INPUTS, modules=(sys.modules[__name__],))
    note = __doc__[__doc__.index("The DVRRT model"):__doc__.index("The input")]
    return dataclasses.replace(
        base,
        algorithm=base.algorithm.rstrip() + "\n\nLoad feedforward (snpi-rbf-ff):\n" + note.rstrip(),
        state_signals=lambda p: base.state_signals(p) + FF_STATE,
        param_signals=lambda p: base.param_signals(p) + FF_PARAMS,
        params_from_config=params_from_config, initial_state=initial_state,
        coverage_params=lambda cfg: snpi_rbf.health_coverage_params(params_from_config(cfg)))


MODEL = _model()
