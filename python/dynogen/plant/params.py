"""Plant parameters: every number the plant modules use, derived once from the config.

`plant_params(cfg)` turns a validated `BenchConfig` into one frozen `PlantParams`.
Nothing in `dynogen.plant` reads a literal physical value from anywhere else; what is
derived here (inertias reduced to a shaft, load-transfer coefficients, the aerodynamic
constant in SI, the exact discretisation of the bench shaft) is computed once, in Python
(math, numpy), so the per-step code, written on `ops`, is + - * / and selects on these
numbers; the plant models (`dynogen.model.Model`) take them as parameters (`subset`).

Choices made here that the other modules rely on (documented where they are used):
  * one wheel radius, the equivalent rolling radius R_w, in (1), (6), (13), (17), (19):
    the paper writes R (unloaded radius) in (6) and (13) and R_w elsewhere; with two
    radii the wheel and the body would not exchange power consistently (omega R = V in
    free rolling, but T = F R_w), and the DM speed of the plant would differ from the
    theoretical G v / R_w by R / R_w - 1 = 0.65 %.
  * aerodynamic drag 1/2 rho C_D A v^2 with v in m/s, taken from the paper's
    C_D A v^2 / 21.15 (v in km/h): rho / 2 = 3.6^2 / 21.15 = 0.6128 kg/m^3.
  * the plant's gear is lossless; eta (driveline_efficiency) enters only the
    theoretical load (19)-(22) and the driver's feed-forward (6), as in the paper
    (the default eta = 1 keeps them identical).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import BenchConfig, ConfigError

KMH = 1.0 / 3.6                 # m/s per km/h (unit conversion, not a parameter)
PAPER_AERO_CONSTANT = 21.15     # (6), (18): C_D A v^2 / 21.15 with v in km/h gives N


@dataclass(frozen=True)
class PlantParams:
    # --- vehicle body (Table I)
    m: float                    # mass, kg
    g: float                    # gravity, m/s^2
    a: float                    # CG to front axle, m
    b: float                    # CG to rear axle, m
    l: float                    # wheelbase, m
    tw_f: float                 # front track t_w1, m
    tw_r: float                 # rear track t_w2, m
    iz: float                   # yaw inertia, kg m^2
    hg: float                   # CG height, m
    r_w: float                  # equivalent rolling radius R_w, m (used for R too, see above)
    f_roll: float               # rolling resistance coefficient f
    c_aero: float               # C_D A 3.6^2 / 21.15 = rho/2 C_D A, N s^2/m^2
    mass_factor: float          # delta of (6), (18)
    eta: float                  # driveline efficiency of (6), (19), (22)
    sin_grade: float            # sin(theta)
    cos_grade: float            # cos(theta)
    # --- load transfer (3): F_z = fz_static +- ax * kx +- ay * ky
    fz_static_f: float          # m g cos(theta) b / (2 l), N
    fz_static_r: float          # m g cos(theta) a / (2 l), N
    kx: float                   # m h_g / (2 l), kg
    ky_f: float                 # m h_g / t_w1 * b / l, kg
    ky_r: float                 # m h_g / t_w2 * a / l, kg
    # --- tyre (Table I, Dugoff)
    mu_nominal: float
    cx: float                   # longitudinal stiffness, N per unit slip
    cy: float                   # cornering stiffness, N/rad
    slip_speed_floor: float     # m/s, denominator floor of (13) and of tan(alpha)
    slip_ratio_limit: float     # lambda >= -limit keeps 1 + lambda away from 0
    # --- driveline (Table I)
    gear: float                 # G
    j1: float                   # wheel, half-shaft, driven gear, kg m^2
    j2: float                   # input shaft, drive gear, kg m^2
    jm: float                   # DM rotor, kg m^2
    iw: float                   # free-rolling rear wheel, kg m^2
    j_wheel_f: float            # J1 + G^2 (J2 + Jm): driven front wheel seen at the wheel
    j_wheel_r: float            # I_w: rear wheel
    j_load: float               # J1 / G^2 + J2: driveline inertia seen at the DM shaft, less Jm
    dm_torque_max: float        # N m
    dm_speed_max: float         # rad/s
    dm_tau: float               # DM torque-loop time constant, s
    # --- bench, one side (Table II)
    bench_jm: float
    bench_jd: float
    shaft_k: float
    shaft_d: float
    dyno_torque_max: float
    dyno_speed_max: float
    dyno_tau: float
    counts_per_rev: int
    rad_per_count: float        # 2 pi / counts_per_rev
    plant_step: float           # s
    sample_time: float          # s (controller sample, speed measurement interval)
    substeps: int               # sample_time / plant_step
    # exact ZOH discretisation of the shaft, coordinates z = (twist, omega_m, omega_d, t_dyno),
    # inputs u = (t_dm, t_dyno_cmd); each row: 4 state coefficients then 2 input coefficients.
    bench_rows: tuple           # 4 rows for z(k+1)
    bench_theta_row: tuple      # 1 row for theta_d(k+1) - theta_d(k)
    bench_rows_sample: tuple    # the same over one whole control sample (substeps plant steps)
    bench_theta_row_sample: tuple
    # --- driver (assumed values)
    preview_time: float
    k_us: float                 # understeer parameter k of (10), s^2/m
    steering_ratio: float
    speed_kp: float             # N m s/m (torque at the DMs, total)
    speed_ti: float
    speed_td: float
    integral_limit: float       # N m
    steering_angle_max: float   # rad (front wheel)
    # --- VCU (assumed values)
    yaw_moment_gain: float      # N m s/rad
    slip_ratio_max: float
    anti_slip_gain: float       # N m per unit slip
    anti_slip_onset: float      # slip ratio where the anti-slip cut starts (see vcu)


def _expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small dense matrices)."""
    norm = float(np.max(np.sum(np.abs(a), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    x = a / (2.0 ** squarings)
    term = np.eye(a.shape[0])
    total = term.copy()
    for k in range(1, 30):
        term = term @ x / k
        total = total + term
        if float(np.max(np.abs(term))) < 1e-18 * float(np.max(np.abs(total))):
            break
    for _ in range(squarings):
        total = total @ total
    return total


def bench_matrices(jm: float, jd: float, k: float, d: float, tau: float, h: float):
    """Continuous (A, B) of one bench side and their exact ZOH discretisation over h.

    Coordinates (twist = theta_m - theta_d, theta_d, omega_m, omega_d, t_dyno); inputs
    (t_dm, t_dyno_cmd):
        twist'   = omega_m - omega_d
        theta_d' = omega_d
        Jm omega_m' = t_dm - T_shaft,   Jd omega_d' = T_shaft + t_dyno,
        T_shaft  = K twist + D (omega_m - omega_d),   tau t_dyno' = t_dyno_cmd - t_dyno.
    Returns (A, B, Phi, Gamma) with x(k+1) = Phi x(k) + Gamma u(k) for u held over h.
    """
    a = np.zeros((5, 5))
    bm = np.zeros((5, 2))
    a[0, 2], a[0, 3] = 1.0, -1.0
    a[1, 3] = 1.0
    a[2, 0], a[2, 2], a[2, 3] = -k / jm, -d / jm, d / jm
    a[3, 0], a[3, 2], a[3, 3], a[3, 4] = k / jd, d / jd, -d / jd, 1.0 / jd
    a[4, 4] = -1.0 / tau
    bm[2, 0] = 1.0 / jm
    bm[4, 1] = 1.0 / tau
    aug = np.zeros((7, 7))
    aug[:5, :5] = a * h
    aug[:5, 5:] = bm * h
    e = _expm(aug)
    return a, bm, e[:5, :5], e[:5, 5:]


def _rows(phi: np.ndarray, gam: np.ndarray):
    """Per-step rows in z = (twist, omega_m, omega_d, t_dyno) and the theta_d increment row.

    theta_d never feeds back (its column of Phi is the unit vector), so it is advanced
    additively: theta_d(k+1) = theta_d(k) + row . (z, u). This keeps the rigid-body mode
    exact in floating point (no multiplication of a growing angle by a coefficient that
    is 1 only up to rounding).
    """
    idx = (0, 2, 3, 4)
    rows = tuple(tuple(float(phi[i, j]) for j in idx) + (float(gam[i, 0]), float(gam[i, 1]))
                 for i in idx)
    theta_row = tuple(float(phi[1, j]) for j in idx) + (float(gam[1, 0]), float(gam[1, 1]))
    return rows, theta_row


def shaft_damping(ratio: float, k: float, jm: float, jd: float) -> float:
    """D (N*m*s/rad) of the shaft from its damping ratio: D = 2 zeta sqrt(K J_red)."""
    return 2.0 * ratio * math.sqrt(k * jm * jd / (jm + jd))


def plant_params(cfg: BenchConfig) -> PlantParams:
    """Derive every plant parameter from the validated bench configuration."""
    v, t, dl, bn, ctl, dr, vcu = (cfg.vehicle, cfg.tyre, cfg.driveline, cfg.bench,
                                  cfg.controller, cfg.driver, cfg.vcu)
    m, g, a, b, l = v.mass, v.gravity, v.cg_to_front_axle, v.cg_to_rear_axle, v.wheelbase
    gear = dl.gear_ratio
    cos_grade = math.cos(v.road_grade)
    weight_n = m * g * cos_grade
    substeps = int(round(ctl.sample_time / bn.plant_step))
    if vcu.anti_slip_gain == 0.0:
        onset = math.inf                                   # anti-slip off
    else:
        onset = vcu.slip_ratio_max - dl.dm_torque_max / vcu.anti_slip_gain
        if onset < 0.0:
            raise ConfigError(
                f"vcu.anti_slip_gain = {vcu.anti_slip_gain}: expected 0 (off) or at least "
                f"driveline.dm_torque_max / vcu.slip_ratio_max = "
                f"{dl.dm_torque_max / vcu.slip_ratio_max} N*m, so the anti-slip can cut any "
                "command before the slip ratio reaches slip_ratio_max")
    shaft_d = shaft_damping(bn.shaft_damping_ratio, bn.shaft_stiffness, bn.dm_inertia, bn.dyno_inertia)
    _, _, phi, gam = bench_matrices(bn.dm_inertia, bn.dyno_inertia, bn.shaft_stiffness,
                                    shaft_d, bn.dyno_torque_time_constant, bn.plant_step)
    _, _, phi_s, gam_s = bench_matrices(bn.dm_inertia, bn.dyno_inertia, bn.shaft_stiffness,
                                        shaft_d, bn.dyno_torque_time_constant,
                                        bn.plant_step * substeps)
    rows, theta_row = _rows(phi, gam)
    rows_s, theta_row_s = _rows(phi_s, gam_s)
    return PlantParams(
        m=m, g=g, a=a, b=b, l=l, tw_f=v.track_front, tw_r=v.track_rear, iz=v.yaw_inertia,
        hg=v.cg_height, r_w=v.rolling_radius, f_roll=v.rolling_resistance,
        c_aero=v.drag_coefficient * v.frontal_area / PAPER_AERO_CONSTANT / (KMH * KMH),
        mass_factor=v.mass_factor, eta=v.driveline_efficiency,
        sin_grade=math.sin(v.road_grade), cos_grade=cos_grade,
        fz_static_f=weight_n * b / (2.0 * l), fz_static_r=weight_n * a / (2.0 * l),
        kx=m * v.cg_height / (2.0 * l),
        ky_f=m * v.cg_height / v.track_front * b / l,
        ky_r=m * v.cg_height / v.track_rear * a / l,
        mu_nominal=t.mu_nominal, cx=t.longitudinal_stiffness, cy=t.cornering_stiffness,
        slip_speed_floor=t.slip_speed_floor, slip_ratio_limit=t.slip_ratio_limit,
        gear=gear, j1=dl.part1_inertia, j2=dl.part2_inertia, jm=dl.dm_inertia,
        iw=dl.wheel_inertia,
        j_wheel_f=dl.part1_inertia + gear ** 2 * (dl.part2_inertia + dl.dm_inertia),
        j_wheel_r=dl.wheel_inertia,
        j_load=dl.part1_inertia / gear ** 2 + dl.part2_inertia,
        dm_torque_max=dl.dm_torque_max, dm_speed_max=dl.dm_speed_max,
        dm_tau=dl.dm_torque_time_constant,
        bench_jm=bn.dm_inertia, bench_jd=bn.dyno_inertia, shaft_k=bn.shaft_stiffness,
        shaft_d=shaft_d, dyno_torque_max=bn.dyno_torque_max,
        dyno_speed_max=bn.dyno_speed_max, dyno_tau=bn.dyno_torque_time_constant,
        counts_per_rev=bn.encoder_counts_per_rev,
        rad_per_count=2.0 * math.pi / bn.encoder_counts_per_rev,
        plant_step=bn.plant_step, sample_time=ctl.sample_time, substeps=substeps,
        bench_rows=rows, bench_theta_row=theta_row,
        bench_rows_sample=rows_s, bench_theta_row_sample=theta_row_s,
        preview_time=dr.preview_time, k_us=dr.understeer_gradient,
        steering_ratio=dr.steering_ratio, speed_kp=dr.speed_kp, speed_ti=dr.speed_ti,
        speed_td=dr.speed_td, integral_limit=dr.integral_limit,
        steering_angle_max=dr.steering_angle_max,
        yaw_moment_gain=vcu.yaw_moment_gain, slip_ratio_max=vcu.slip_ratio_max,
        anti_slip_gain=vcu.anti_slip_gain, anti_slip_onset=onset,
    )


# --------------------------------------------------------------------------------------
# the parameters of the plant models (dynogen.model.Model): dicts of PlantParams fields
# --------------------------------------------------------------------------------------
class ParamView:
    """Attribute access to a model's parameter dict (floats, float32 or SX), so the plant
    functions read `p.m` from a PlantParams and from a model's parameters alike.

    `ParamView.of(p)` returns the view made for that same dict before (the float
    reference steps each model hundreds of thousands of times with one parameter dict):
    a parameter dict is never changed in place once stepped with (make a new one).
    """

    _views: dict = {}

    def __init__(self, params: dict) -> None:
        self.__dict__.update(params)

    @classmethod
    def of(cls, params: dict) -> "ParamView":
        hit = cls._views.get(id(params))
        if hit is None or hit[0] is not params:
            if len(cls._views) > 64:
                cls._views.clear()
            hit = cls._views[id(params)] = (params, cls(params))
        return hit[1]


def subset(pp: PlantParams, names) -> dict:
    """{name: value} of the PlantParams fields `names`."""
    return {name: getattr(pp, name) for name in names}
