"""Closed-loop model-in-the-loop run: DVRRT model + bench + dyno speed controllers.

One row of the trace per control sample k (t = k * ts):
  1. driver (6)-(11) -> pedal, front wheel angle; VCU -> DM torque commands;
  2. DM torque lag (the DEP under test; the DVRRT model receives the same torque);
  3. DVRRT vehicle step to t(k+1): its DM shaft speeds are the predicted reference
     omega_ref and domega_ref of the dyno speed controllers (Section IV-B);
  4. per side, the controller gets the encoder speed of the dyno measured over the
     last sample and F_x,max = mu * Fz (30) of the driven wheel, and commands the dyno;
  5. the bench is integrated over the sample in plant sub-steps;
  6. theoretical load (22) and the model's own DM load are recorded with the bench's.
The controller is any object with `step(**signals) -> outputs dict` (see
`dynogen.controller.ControllerRunner`), one per side, so the same loop runs the Python
reference or the generated C. The signals offered: omega_ref, domega_ref, omega_meas,
fx_max, load_model (the model's DM shaft load, `T_model`, for a load feedforward) and
enable; a controller takes the ones it declares.
"""
from __future__ import annotations

import sys
import time
from typing import Callable

import numpy as np

from ..config import BenchConfig
from ..plant import bench, driver, drive_motor, theoretical_load, vcu, vehicle
from ..plant.params import plant_params
from .definitions import Scenario

SIDES = ("l", "r")
WHEELS = ("fl", "fr", "rl", "rr")
SIDE_SIGNALS = ("omega_ref", "domega_ref", "omega_dm", "omega_dyno", "omega_meas", "T_dm",
                "T_shaft", "T_theory", "T_model", "T_cmd", "T_dyno", "kp", "ki", "dydu",
                "inertia_torque", "adhesion_torque", "status")
WHEEL_SIGNALS = ("Fz", "Fx", "Fy", "lambda", "alpha", "mu")
COLUMNS = (("t", "x", "y", "y_ref", "psi", "vx", "vy", "r", "delta", "pedal", "v_ref")
           + tuple(f"{s}_{side}" for s in SIDE_SIGNALS for side in SIDES)
           + tuple(f"{s}_{w}" for s in WHEEL_SIGNALS for w in WHEELS))


class Trace(dict):
    """Column name -> numpy array, one entry per control sample (SI units)."""

    @property
    def n(self) -> int:
        return len(self["t"])


def simulate(scenario: Scenario, cfg: BenchConfig, make_controller: Callable[[str], object],
             duration: float | None = None, progress: bool = False) -> Trace:
    """Run `scenario` with one controller per side from `make_controller(side)`."""
    p = plant_params(cfg)
    ts = cfg.controller.sample_time
    substeps = int(round(ts / cfg.bench.plant_step))
    n_steps = int(round((duration if duration is not None else scenario.duration) / ts))
    ctrl = {side: make_controller(side) for side in SIDES}

    vs = vehicle.initial_state(p, scenario.vx0)
    ds = driver.initial_driver_state()
    slip = (0.0, 0.0, 0.0, 0.0)
    g = cfg.driveline.gear_ratio
    omega0 = g * scenario.vx0 / cfg.vehicle.rolling_radius
    bs = {side: bench.initial_bench_state(omega0) for side in SIDES}
    count = {side: bench.encoder_count(bs[side].theta_d, p) for side in SIDES}
    t_dm = {side: 0.0 for side in SIDES}
    omega_model = {side: omega0 for side in SIDES}
    meas = {side: omega0 for side in SIDES}

    rows = np.empty((n_steps, len(COLUMNS)))
    started = time.monotonic()
    next_report = started + 2.0
    for k in range(n_steps):
        t = k * ts
        v_ref, dv_ref = scenario.speed.at(t)
        ds, pedal, delta = driver.driver_step(ds, vs, v_ref, dv_ref, scenario.path, p, ts)
        r_ref = vcu.yaw_rate_reference(vs.vx, delta, p)
        cmd_l, cmd_r = vcu.torque_split(pedal, slip[0], slip[1], vs.r, r_ref, p)
        t_dm["l"] = drive_motor.dm_torque_step(t_dm["l"], cmd_l, omega_model["l"], p, ts)
        t_dm["r"] = drive_motor.dm_torque_step(t_dm["r"], cmd_r, omega_model["r"], p, ts)
        positions = vehicle.wheel_positions(vs, p)
        mu = tuple(scenario.adhesion.mu(xw, "l" if i % 2 == 0 else "r")
                   for i, (xw, _) in enumerate(positions))
        vs, vo = vehicle.step(vs, delta, t_dm["l"], t_dm["r"], mu, p, ts)
        slip = vo.slip_ratio
        omega_model = {"l": vo.dm_speed_l, "r": vo.dm_speed_r}
        domega_model = {"l": vo.ddm_speed_l, "r": vo.ddm_speed_r}
        fx_max = {"l": mu[0] * vo.fz[0], "r": mu[1] * vo.fz[1]}             # (30)
        t_theory = dict(zip(SIDES, theoretical_load.distributed_load(vs, vo, delta, p)))

        side_values = {}
        for side in SIDES:
            t_model = theoretical_load.dm_shaft_load(vo, side, p)
            out = ctrl[side].step(omega_ref=omega_model[side], domega_ref=domega_model[side],
                                  omega_meas=meas[side], fx_max=fx_max[side],
                                  load_model=t_model, enable=1.0)
            torque_cmd = float(out["torque_cmd"])
            b = bs[side]
            for _ in range(substeps):
                b = bench.bench_step(b, t_dm[side], torque_cmd, p)
            bs[side] = b
            new_count = bench.encoder_count(b.theta_d, p)
            omega_meas_used = meas[side]
            meas[side] = bench.measured_speed(new_count, count[side], p)
            count[side] = new_count
            side_values[side] = (
                omega_model[side], domega_model[side], b.omega_m, b.omega_d, omega_meas_used,
                t_dm[side], bench.shaft_torque(b, p), t_theory[side],
                t_model, torque_cmd, b.t_dyno,
                float(out["kp"]), float(out["ki"]), float(out["dydu"]),
                float(out["inertia_torque"]), float(out["adhesion_torque"]), float(out["status"]))

        row = [t + ts, vs.x, vs.y, scenario.path.lateral(vs.x), vs.psi, vs.vx, vs.vy, vs.r,
               delta, pedal, v_ref]
        for i in range(len(SIDE_SIGNALS)):
            row.append(side_values["l"][i])
            row.append(side_values["r"][i])
        for quantity in (vo.fz, vo.fx, vo.fy, vo.slip_ratio, vo.slip_angle, mu):
            row.extend(quantity)
        rows[k] = row

        if progress and time.monotonic() >= next_report:
            next_report = time.monotonic() + 2.0
            print(f"  {scenario.name}: {100.0 * (k + 1) / n_steps:5.1f} %  "
                  f"(t = {t:6.1f} s of {n_steps * ts:.1f} s)", file=sys.stderr, flush=True)
    if progress:
        print(f"  {scenario.name}: done, {n_steps * ts:.1f} s simulated in "
              f"{time.monotonic() - started:.1f} s", file=sys.stderr, flush=True)
    return Trace({name: rows[:, i] for i, name in enumerate(COLUMNS)})


def write_trace_csv(trace: Trace, path) -> None:
    header = ",".join(COLUMNS)
    data = np.column_stack([trace[c] for c in COLUMNS])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")
