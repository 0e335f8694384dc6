"""What takes each of the supervisor's checks both ways: short drives around one fault each.

The supervisor's decisions depend on what came before (a reading that stays the same, a
timestamp that stops, a line that keeps changing, a latch set long ago), which the
generic vector set's short random sequences rarely build. Each part here starts from
reset on a healthy bench (the dyno torque estimate follows the commands through the
torque loop's lag, the reference timestamp advances, the reading moves with the
reference), then one fault for a while, healthy inputs until the ramp is done, a reset
pulse that releases the latches, a reset pulse while a fault is present (no release),
and healthy inputs again. Rows are inputs in supervisor.INPUTS order.
"""
from __future__ import annotations

import math

import numpy as np

HEALTHY = 120       # samples before the fault
AFTER = 80          # healthy samples after it (the ramp from the limit takes 40)


def _healthy(n: int, p: dict, ts: float, rng, sign: float) -> dict[str, np.ndarray]:
    k = np.arange(n)
    omega_ref = 100.0 + 20.0 * np.sin(2.0 * math.pi * k / 400.0)
    torque = sign * (30.0 + 10.0 * np.sin(2.0 * math.pi * k / 97.0))
    t_dyno = np.empty(n)
    level = 0.0
    for i in range(n):                       # the torque loop's response to the commands
        t_dyno[i] = level
        level = torque[i] + (level - torque[i]) * p["dyno_lag"]
    return {"omega_ref": omega_ref, "ref_time": (k + 1) * ts,
            "omega_meas": omega_ref + rng.uniform(-0.5, 0.5, n), "ctrl_torque": torque,
            "ctrl_status": np.zeros(n), "t_dyno": t_dyno, "t_shaft": rng.uniform(-5.0, 5.0, n),
            "t_dm": 20.0 + 5.0 * np.sin(2.0 * math.pi * k / 300.0), "enable": np.ones(n),
            "periods": np.ones(n), "reset": np.zeros(n)}


def _faults(p: dict) -> list[tuple[str, int, object]]:
    """(label, samples, apply(columns, slice)) of each fault."""
    nan = math.nan

    def setter(name, value):
        def apply(cols, sl):
            cols[name][sl] = value
        return apply

    def frozen(cols, sl):
        cols["omega_meas"][sl] = cols["omega_meas"][sl.start - 1]
        cols["t_shaft"][sl] = 60.0

    def stale(cols, sl):
        cols["ref_time"][sl] = cols["ref_time"][sl.start - 1]

    def chatter(cols, sl):
        cols["enable"][sl] = np.arange(sl.stop - sl.start) % 2

    def jump(cols, sl):
        cols["omega_ref"][sl] += 50.0

    def step_meas(cols, sl):
        cols["omega_meas"][sl] += 40.0

    def deviate(cols, sl):          # drifting off slowly: no implausible step
        n = sl.stop - sl.start
        cols["omega_meas"][sl] += np.minimum(np.arange(1, n + 1) * 0.5, 1.5 * p["deviation_limit"])

    def dut(cols, sl):
        cols["t_dm"][sl] = 150.0

    def off_track(cols, sl):
        cols["t_dyno"][sl] = 0.0

    return [
        ("overspeed", 3, setter("omega_meas", p["overspeed_limit"] * 1.1)),
        ("encoder nan", 3, setter("omega_meas", nan)),
        ("encoder step", 1, step_meas),
        ("encoder frozen", 60, frozen),
        ("deviation", int(p["deviation_samples"]) + 80, deviate),
        ("reference stale", int(p["stale_samples"]) + 5, stale),
        ("reference nan", 2, setter("omega_ref", nan)),
        ("timestamp nan", 2, setter("ref_time", nan)),
        ("reference jump", 1, jump),
        ("tracking", int(p["tracking_samples"]) + 5, off_track),
        ("estimate nan", 2, setter("t_dyno", math.inf)),
        ("shaft", 2, setter("t_shaft", p["shaft_torque_trip"] * 1.2)),
        ("shaft nan", 2, setter("t_shaft", nan)),
        ("controller input fault", int(p["controller_samples"]) + 3, setter("ctrl_status", 8.0)),
        ("status nan", int(p["controller_samples"]) + 3, setter("ctrl_status", nan)),
        ("command nan", 2, setter("ctrl_torque", nan)),
        ("command above the limit", 3, setter("ctrl_torque", 1.5 * p["torque_max"])),
        ("command below the limit", 3, setter("ctrl_torque", -1.5 * p["torque_max"])),
        ("enable chatter", 20, chatter),
        ("lost sample", 1, setter("periods", 2.0)),
        ("timing", 1, setter("periods", p["lost_periods_max"] + 1.0)),
        ("periods nan", 1, setter("periods", nan)),
        ("dut step", 1, dut),
        ("dm torque nan", 2, setter("t_dm", nan)),
    ]


def drive_parts(cfg, seed: int, scale: float) -> list[tuple[str, np.ndarray]]:
    from .supervisor import INPUTS, params_from_config
    p = params_from_config(cfg)
    ts = cfg.controller.sample_time
    rng = np.random.default_rng(seed + 23)
    parts = []
    for index, (label, n_fault, apply) in enumerate(_faults(p)):
        sign = 1.0 if index % 2 == 0 else -1.0           # ramps from both signs
        n = HEALTHY + n_fault + AFTER + 1 + 20 + 1 + 40
        cols = _healthy(n, p, ts, rng, sign)
        fault = slice(HEALTHY, HEALTHY + n_fault)
        apply(cols, fault)
        release = fault.stop + AFTER
        cols["reset"][release] = 1.0                      # healthy: the latches clear
        refused = release + 21
        cols["reset"][refused] = 1.0                      # with a fault present: no release
        cols["omega_meas"][refused] = math.nan
        parts.append((f"supervisor {label}", np.column_stack([cols[s.name] for s in INPUTS])))
    return parts
