"""The driver-vehicle-road real-time (DVRRT) model: what the bench's real-time computer runs.

Section III-B of the paper: preview driver (6)-(11), 3-DOF vehicle (1)-(5) with hub
speeds (12), slip ratios (13), Dugoff tyres (14) and load transfer (3), on the road of
the scenario (desired path, reference speed and adhesion map as parameter tables,
`plant.tables`), and the theoretical distributed load (16)-(22).

Input: the torques of the two drive motors under test over the coming control sample
(on the bench they are measured; here they are the drive-motor models' outputs). A
torque that is NaN, infinite or beyond +-dm_torque_max is a measurement fault: the
model sets the status bit INPUT_FAULT and does not advance (its whole state is held,
so the outputs named like state elements repeat); the torques are clamped into the
range before any arithmetic (NaN to -dm_torque_max), so the other outputs are those of
the clamped torques, finite, and no division by zero can follow. The next valid sample
runs normally.

One control sample k (the state holds the driver's command for it, computed at the
end of sample k - 1, or by init/reset for k = 0):
  1. adhesion mu_i under each wheel from its ground position (adhesion table);
  2. vehicle step over ts with the DM torques and the held front wheel angle:
     loads (3), hub speeds (12), slip (13), tyres (14), wheels (1) linearly implicit,
     body (2)-(5) semi-implicit Euler;
  3. the references of the dyno speed controllers (Section IV-B): the predicted DM
     speeds omega_ref = G omega_fl/fr after the step and their derivatives domega_ref,
     F_x,max = mu F_z (30) of each driven wheel, the model's DM shaft loads
     (J1/G^2 + J2) domega + F_x R_w / G, and the theoretical load (20)-(22);
  4. the driver for sample k + 1 at t = (k + 1) ts: reference speed from the speed
     table, (6)-(8) pedal, preview point on the path table, (9)-(11) wheel angle.
Outputs named like a state element (pedal, delta, v_ref, vx, r, slip_fl, slip_fr) are
that element of the new state: the signals the VCU reads one sample later, which after
init/reset are the state's own (the driver's command for sample 0, slip ratios 0).
`time` is the end of the sample, k ts + ts.

Every value goes through `ops` (branches are selects, lookups bounded select chains,
sin/cos/atan the portable ones of `dynogen.elementary`, sqrt IEEE's), so the same
functions run on floats (`dynogen simulate`) and are traced into C.
"""
from __future__ import annotations

import sys

from .. import elementary
from ..model import Model, StatusBit
from ..signals import Signal
from . import driver, dugoff, dvrrt_exercise, tables, theoretical_load, vehicle
from .driver import DriverState
from .params import ParamView, plant_params, subset
from .tables import AdhesionTable, PathTable, SpeedTable
from .vehicle import VehicleState

WHEELS = ("fl", "fr", "rl", "rr")
WHEEL_SIDE = ("l", "r", "l", "r")

INPUTS = (
    Signal("t_dm_l", unit="N*m", range=("-dm_torque_max", "dm_torque_max"),
           doc="torque of the left drive motor over the sample"),
    Signal("t_dm_r", unit="N*m", range=("-dm_torque_max", "dm_torque_max"),
           doc="torque of the right drive motor over the sample"),
)

STATE = (
    Signal("sample", doc="index k of the coming sample (an integer)"),
    Signal("x", unit="m", doc="CG position x, ground frame"),
    Signal("y", unit="m", doc="CG position y, ground frame"),
    Signal("psi", unit="rad", doc="heading"),
    Signal("sin_psi", doc="sin of the heading"),
    Signal("cos_psi", doc="cos of the heading"),
    Signal("vx", unit="m/s", doc="longitudinal velocity V_x (body frame)"),
    Signal("vy", unit="m/s", doc="lateral velocity V_y (body frame)"),
    Signal("r", unit="rad/s", doc="yaw rate"),
    Signal("omega", (4,), "rad/s", "wheel speeds fl, fr, rl, rr"),
    Signal("ax", unit="m/s^2", doc="a_x = dVx/dt - r Vy of the last step (load transfer (3))"),
    Signal("ay", unit="m/s^2", doc="a_y = dVy/dt + r Vx of the last step (load transfer (3))"),
    Signal("integral", unit="N*m", doc="driver's integral torque of (7)"),
    Signal("error_prev", unit="m/s", doc="driver's speed error of the last sample"),
    Signal("pedal", doc="driver's pedal for the coming sample (8)"),
    Signal("delta", unit="rad", doc="front wheel angle for the coming sample (11)"),
    Signal("v_ref", unit="m/s", doc="reference speed of the coming sample"),
    Signal("slip_fl", doc="slip ratio (13) of the front left wheel, last step (0 after reset)"),
    Signal("slip_fr", doc="slip ratio (13) of the front right wheel, last step"),
)

INPUT_FAULT = StatusBit("INPUT_FAULT", 1, "a DM torque input is NaN, infinite or beyond "
                        "+-dm_torque_max: the state is held (the model does not advance)")

_SIDE = {"l": "left", "r": "right"}
_WHEEL = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}

OUTPUTS = (
    (Signal("time", unit="s", doc="end of the sample, k ts + ts"),
     Signal("status", doc="bit flags (DYNOGEN_DVRRT_STATUS_*)", ctype="uint32"))
    + tuple(Signal(f"omega_ref_{s}", unit="rad/s",
                   doc=f"predicted {_SIDE[s]} DM speed G omega after the step (dyno speed reference)")
            for s in "lr")
    + tuple(Signal(f"domega_ref_{s}", unit="rad/s^2", doc=f"its derivative over the step ({_SIDE[s]})")
            for s in "lr")
    + tuple(Signal(f"fx_max_{s}", unit="N", doc=f"maximum adhesion mu F_z (30), front {_SIDE[s]} wheel")
            for s in "lr")
    + tuple(Signal(f"load_model_{s}", unit="N*m",
                   doc=f"model's {_SIDE[s]} DM shaft load (J1/G^2 + J2) domega + F_x R_w / G")
            for s in "lr")
    + tuple(Signal(f"load_theory_{s}", unit="N*m", doc=f"theoretical {_SIDE[s]} DM load (22)")
            for s in "lr")
    + (Signal("pedal", doc="driver's pedal for the next sample (8), for the VCU"),
       Signal("delta", unit="rad", doc="front wheel angle for the next sample, for the VCU"),
       Signal("v_ref", unit="m/s", doc="reference speed of the next sample"),
       Signal("vx", unit="m/s", doc="longitudinal velocity after the step"),
       Signal("r", unit="rad/s", doc="yaw rate after the step"),
       Signal("slip_fl", doc="slip ratio (13), front left"),
       Signal("slip_fr", doc="slip ratio (13), front right"),
       Signal("slip_rl", doc="slip ratio (13), rear left"),
       Signal("slip_rr", doc="slip ratio (13), rear right"),
       Signal("x", unit="m", doc="CG position x after the step"),
       Signal("y", unit="m", doc="CG position y after the step"),
       Signal("psi", unit="rad", doc="heading after the step"),
       Signal("vy", unit="m/s", doc="lateral velocity after the step"),
       Signal("y_ref", unit="m", doc="desired path's y at the new x"))
    + tuple(Signal(f"{q}_{w}", unit=u, doc=f"{d}, {_WHEEL[w]}") for q, u, d in (
        ("fz", "N", "vertical load (3)"), ("fx", "N", "longitudinal tyre force (14)"),
        ("fy", "N", "lateral tyre force (14)"), ("alpha", "rad", "slip angle"),
        ("mu", "1", "adhesion coefficient under the wheel")) for w in WHEELS)
)

#: (name, unit, doc) of the scalar vehicle, tyre, driveline and driver parameters
#: (the PlantParams fields of the same names)
PLANT_PARAMS = (
    ("m", "kg", "vehicle mass"), ("g", "m/s^2", "gravity"),
    ("a", "m", "CG to front axle"), ("b", "m", "CG to rear axle"), ("l", "m", "wheelbase"),
    ("tw_f", "m", "front track t_w1"), ("tw_r", "m", "rear track t_w2"),
    ("iz", "kg*m^2", "yaw inertia I_z"), ("r_w", "m", "rolling radius R_w"),
    ("f_roll", "1", "rolling resistance coefficient f"),
    ("c_aero", "N*s^2/m^2", "aerodynamic drag C_D A 3.6^2 / 21.15"),
    ("mass_factor", "1", "mass factor delta of (6), (18)"),
    ("eta", "1", "driveline efficiency of (6), (19)-(22)"),
    ("sin_grade", "1", "sin of the road grade"), ("cos_grade", "1", "cos of the road grade"),
    ("fz_static_f", "N", "static load of a front wheel"),
    ("fz_static_r", "N", "static load of a rear wheel"),
    ("kx", "kg", "longitudinal load transfer m h_g / (2 l)"),
    ("ky_f", "kg", "front lateral load transfer m h_g / t_w1 b / l"),
    ("ky_r", "kg", "rear lateral load transfer m h_g / t_w2 a / l"),
    ("cx", "N", "tyre longitudinal stiffness C_x"), ("cy", "N/rad", "cornering stiffness C_y"),
    ("slip_speed_floor", "m/s", "floor of the hub speed in (13) (standstill guard)"),
    ("slip_ratio_limit", "1", "slip ratio kept >= -limit (pole of (14))"),
    ("gear", "1", "gear ratio G"), ("j1", "kg*m^2", "inertia J1 (wheel, half-shaft, driven gear)"),
    ("j2", "kg*m^2", "inertia J2 (input shaft, drive gear)"),
    ("iw", "kg*m^2", "rear wheel inertia I_w"),
    ("j_wheel_f", "kg*m^2", "driven wheel inertia J1 + G^2 (J2 + Jm)"),
    ("j_wheel_r", "kg*m^2", "rear wheel inertia"),
    ("j_load", "kg*m^2", "driveline inertia at the DM shaft J1/G^2 + J2"),
    ("dm_torque_max", "N*m", "DM torque limit (the driver's T_max is twice this)"),
    ("preview_time", "s", "preview time T of (9)"), ("k_us", "s^2/m", "understeer parameter k of (10)"),
    ("steering_ratio", "1", "steering ratio of (11)"),
    ("speed_kp", "N*m*s/m", "K_p of (7)"), ("speed_ti", "s", "T_i of (7)"), ("speed_td", "s", "T_d of (7)"),
    ("integral_limit", "N*m", "sat() of (7)"),
    ("steering_angle_max", "rad", "front wheel angle limit"),
)

PARAMS = (
    tuple(Signal(name, unit=unit, doc=doc) for name, unit, doc in PLANT_PARAMS)
    + (Signal("ts", unit="s", doc="control sample time"),
       Signal("vx0", unit="m/s", doc="speed after reset (free rolling along +x)"))
    + tables.signals()
)


def scenario_params(cfg, scenario) -> dict:
    """The DVRRT model's parameters for a scenario (`scenarios.definitions.Scenario`):
    the configuration's vehicle, tyre, driveline and driver, and the scenario's tables."""
    pp = plant_params(cfg)
    out = subset(pp, [name for name, _, _ in PLANT_PARAMS])
    out.update(ts=cfg.controller.sample_time, vx0=float(scenario.vx0))
    out.update(scenario.path.table(tables.PATH_SEGMENTS).params())
    out.update(scenario.speed.table(tables.SPEED_POINTS).params())
    out.update(scenario.adhesion.table(tables.ADHESION_STRIPS).params())
    return out


def params_from_config(cfg) -> dict:
    """The DVRRT model's parameters for the default scenario (the DLC)."""
    from ..scenarios.definitions import build_scenario
    return scenario_params(cfg, build_scenario("dlc", cfg))


def _driver(ds: DriverState, vs: VehicleState, sample, p: dict, ops, sincos_psi=None):
    """The driver's command for sample `sample` at t = sample ts."""
    pv = ParamView.of(p)
    v_ref, dv_ref = tables.speed_at(sample * pv.ts, SpeedTable.of(p), ops)
    ds, pedal, delta = driver.driver_step(ds, vs, v_ref, dv_ref, PathTable.of(p),
                                          pv, pv.ts, ops, sincos_psi)
    return ds, pedal, delta, v_ref


def initial_state(p: dict, ops) -> dict:
    """Free rolling at vx0 from the origin, and the driver's command for sample 0."""
    zero = ops.const(0.0)
    vs = vehicle.initial_state(ParamView.of(p), p["vx0"], ops)
    sincos_psi = ops.sincos(vs.psi)
    ds, pedal, delta, v_ref = _driver(driver.initial_driver_state(0.0, ops), vs, zero, p, ops,
                                      sincos_psi)
    return dict(sample=zero, **_vehicle_state(vs, sincos_psi), integral=ds.integral,
                error_prev=ds.error_prev, pedal=pedal, delta=delta, v_ref=v_ref,
                slip_fl=zero, slip_fr=zero)


def _vehicle_state(vs: VehicleState, sincos_psi) -> dict:
    out = vs._asdict()
    out["omega"] = tuple(out["omega"])
    out["sin_psi"], out["cos_psi"] = sincos_psi
    return {name: out[name] for name in _STATE_ORDER if name in out}


_STATE_ORDER = tuple(sig.name for sig in STATE)


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One control sample (module docstring)."""
    c = ops.const
    pv = ParamView.of(p)
    s = state
    t_max = pv.dm_torque_max
    valid_l = ops.logic_and(-t_max <= inputs["t_dm_l"], inputs["t_dm_l"] <= t_max)  # NaN: false
    valid_r = ops.logic_and(-t_max <= inputs["t_dm_r"], inputs["t_dm_r"] <= t_max)
    run = ops.logic_and(valid_l, valid_r)
    # never computes with a bad value: clamped into the range (NaN to -dm_torque_max), the
    # valid values unchanged
    t_dm_l = ops.fmin(ops.fmax(inputs["t_dm_l"], -t_max), t_max)
    t_dm_r = ops.fmin(ops.fmax(inputs["t_dm_r"], -t_max), t_max)
    vs = VehicleState(*(s[name] for name in VehicleState._fields))
    adhesion = AdhesionTable.of(p)
    positions = vehicle.wheel_positions(vs, pv, ops, (s["sin_psi"], s["cos_psi"]))
    mu = tuple(tables.mu_at(xw, side, adhesion, ops)                       # adhesion map
               for (xw, _), side in zip(positions, WHEEL_SIDE))
    vs1, vo = vehicle.step(vs, s["delta"], t_dm_l, t_dm_r, mu, pv, pv.ts, ops)
    t_theory = theoretical_load.distributed_load(vs1, vo, s["delta"], pv, ops, vo.sincos_delta)
    y_ref, _ = PathTable.of(p).lookup(vs1.x, ops, slope=False)
    ds, pedal, delta, v_ref = _driver(DriverState(s["integral"], s["error_prev"]), vs1,
                                      s["sample"] + c(1.0), p, ops, vo.sincos_psi)  # sample k + 1
    new = ops.where_tree(run, dict(
        sample=s["sample"] + c(1.0), **_vehicle_state(vs1, vo.sincos_psi), integral=ds.integral,
        error_prev=ds.error_prev, pedal=pedal, delta=delta, v_ref=v_ref,
        slip_fl=vo.slip_ratio[0], slip_fr=vo.slip_ratio[1]), s)        # held on a fault
    out = {
        "time": s["sample"] * pv.ts + pv.ts,
        "status": ops.where(run, c(0.0), c(float(INPUT_FAULT.value))),
        "omega_ref_l": vo.dm_speed_l, "omega_ref_r": vo.dm_speed_r,
        "domega_ref_l": vo.ddm_speed_l, "domega_ref_r": vo.ddm_speed_r,
        "fx_max_l": mu[0] * vo.fz[0], "fx_max_r": mu[1] * vo.fz[1],              # (30)
        "load_model_l": theoretical_load.dm_shaft_load(vo, "l", pv, ops),
        "load_model_r": theoretical_load.dm_shaft_load(vo, "r", pv, ops),
        "load_theory_l": t_theory[0], "load_theory_r": t_theory[1],
        "pedal": new["pedal"], "delta": new["delta"], "v_ref": new["v_ref"],
        "vx": new["vx"], "r": new["r"], "slip_fl": new["slip_fl"], "slip_fr": new["slip_fr"],
        "slip_rl": vo.slip_ratio[2], "slip_rr": vo.slip_ratio[3],
        "x": new["x"], "y": new["y"], "psi": new["psi"], "vy": new["vy"], "y_ref": y_ref,
    }
    for i, (k_fz, k_fx, k_fy, k_alpha, k_mu) in enumerate(_WHEEL_KEYS):
        out[k_fz], out[k_fx], out[k_fy] = vo.fz[i], vo.fx[i], vo.fy[i]
        out[k_alpha], out[k_mu] = vo.slip_angle[i], mu[i]
    return new, out


_WHEEL_KEYS = tuple(tuple(f"{q}_{w}" for q in ("fz", "fx", "fy", "alpha", "mu")) for w in WHEELS)


MODEL = Model(
    name="dvrrt", c_prefix="dynogen_dvrrt",
    doc="driver-vehicle-road real-time model: preview driver, 3-DOF vehicle, Dugoff tyres, "
        "theoretical load (1)-(22)",
    algorithm=__doc__, inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(elementary, tables, dugoff, theoretical_load, vehicle, driver,
                    sys.modules[__name__]),
    status_bits=(INPUT_FAULT,), precisions=("f64",), title="DVRRT real-time model",
    drive_parts=dvrrt_exercise.drive_parts, coverage_params=dvrrt_exercise.coverage_params)
