"""Safety supervisor of one dyno: between the real-time model, the speed controller and the dyno.

Every control sample it checks what it sees against what a healthy bench can do, latches
each fault it finds, and on any trip takes the dyno to a defined safe state. One control
sample k (thresholds and times from the [supervisor] section of the configuration, each
with its reason there; timers count samples, so they are exact in both precisions):

  1. encoder: the speed omega_meas must be finite (else ENCODER) and at most
     overspeed_limit (else OVERSPEED); between two samples it cannot step by more than
     encoder_step_max (no drivetrain accelerates so fast); and it cannot stay the same,
     bit for bit, while the shaft and dyno torques measured say the dyno speed changed by
     more than frozen_speed_change: the change is integrated, Jd domega = (T_shaft +
     T_dyno) dt, from the sample the reading last changed (a frozen reading);
  2. speed deviation: |omega_meas - omega_ref| above deviation_limit for more than
     deviation_time (SPEED_DEVIATION);
  3. reference freshness: the real-time model's timestamp ref_time must advance at least
     every reference_timeout; the reference must be finite and cannot jump by more than
     reference_step_max between two samples (REFERENCE);
  4. dyno-torque tracking: the inverter's torque estimate t_dyno against the response of
     the dyno torque loop (a first-order lag, time constant of the bench configuration)
     to the command sent in the last sample, starting from the estimate then: beyond
     tracking_limit for more than tracking_time, or not finite (TORQUE_TRACKING);
  5. shaft: |T_shaft| above shaft_torque_trip, or not finite (SHAFT_OVERLOAD);
  6. the speed controller: its INPUT_FAULT status bit for more than
     controller_fault_time, or a command that is not finite (CONTROLLER);
  7. the enable line: a leaky count of its changes (time constant enable_toggle_window)
     above enable_toggles_max (ENABLE_CHATTER);
  8. timing: the control periods since the last step (`periods`, 1 when no sample was
     lost) above lost_periods_max trip (TIMING); one lost period is a warning (LOST_SAMPLE);
  9. the device under test: its DM torque changing by more than dut_torque_step_max in
     one sample, or not finite, is a warning (DUT_TORQUE_STEP): the dyno keeps
     controlling the speed.
Each fault and warning latches into the fault word (the output `status`). On any trip the output torque is
ramped from the last command sent to zero by ramp_rate (the dyno limit in ramp_time),
whatever the controller asks, then the dyno free-wheels (zero torque, `safe` = 1). The
latches clear only on `reset` with no trip condition present; until a trip the
controller's command passes unchanged (the same bits). Non-finite inputs never reach
the state: every value kept is finite.
"""
from __future__ import annotations

import math
import sys

from ..model import Model, StatusBit
from ..signals import Signal
from . import input_guard
from .input_guard import STATUS_INPUT_FAULT, status_word

#: |x| below this is a finite number (a NaN or an infinity fails the comparison); far
#: above any physical value of the bench, and finite in binary32 too
FINITE_MAX = 1.0e30

#: (latch state element, bit name, value, trips the dyno?, what it means)
FAULTS = (
    ("f_overspeed", "OVERSPEED", 1, True, "|omega_meas| above overspeed_limit"),
    ("f_encoder", "ENCODER", 2, True,
     "encoder speed not finite, an implausible step, or frozen while the torques move the shaft"),
    ("f_deviation", "SPEED_DEVIATION", 4, True,
     "|omega_meas - omega_ref| above deviation_limit for longer than deviation_time"),
    ("f_reference", "REFERENCE", 8, True,
     "reference stale (timestamp not advancing), not finite, or jumping"),
    ("f_tracking", "TORQUE_TRACKING", 16, True,
     "dyno torque estimate off the torque loop's response to the commands sent"),
    ("f_shaft", "SHAFT_OVERLOAD", 32, True, "|T_shaft| above shaft_torque_trip, or not finite"),
    ("f_controller", "CONTROLLER", 64, True,
     "speed controller in INPUT_FAULT for longer than controller_fault_time, or its command not finite"),
    ("f_enable", "ENABLE_CHATTER", 128, True, "enable line changing too often"),
    ("f_timing", "TIMING", 256, True, "more than lost_periods_max control periods between two steps"),
    ("w_dut", "DUT_TORQUE_STEP", 512, False,
     "warning: the DM torque stepped by more than dut_torque_step_max in one sample"),
    ("w_lost", "LOST_SAMPLE", 1024, False, "warning: a control period passed without a step"),
)
TRIP_MASK = sum(v for _s, _n, v, trips, _d in FAULTS if trips)
STATUS_BITS = tuple(StatusBit(name, value, doc) for _s, name, value, _t, doc in FAULTS)

INPUTS = (
    Signal("omega_ref", unit="rad/s", range=("-overspeed_limit", "overspeed_limit"),
           doc="reference dyno speed from the real-time model"),
    Signal("ref_time", unit="s", range=(0.0, 600.0),
           doc="the real-time model's timestamp of the reference (must advance)"),
    Signal("omega_meas", unit="rad/s", range=("-overspeed_limit", "overspeed_limit"),
           doc="measured dyno speed (encoder)"),
    Signal("ctrl_torque", unit="N*m", range=("-torque_max", "torque_max"),
           doc="the speed controller's dyno torque command"),
    Signal("ctrl_status", unit="1", range=(0.0, 63.0),
           doc="the speed controller's status word DYNOGEN_STATUS_*"),
    Signal("t_dyno", unit="N*m", range=("-torque_max", "torque_max"),
           doc="dyno torque estimated by its inverter, at the start of the sample"),
    Signal("t_shaft", unit="N*m", range=("-shaft_torque_trip", "shaft_torque_trip"),
           doc="shaft torque (torque flange), at the start of the sample"),
    Signal("t_dm", unit="N*m", range=("-torque_max", "torque_max"),
           doc="DM torque of the device under test, as the real-time model receives it"),
    Signal("enable", unit="1", range=(0.0, 1.0), doc="the speed controller's enable line"),
    Signal("periods", unit="1", range=(1.0, 4.0),
           doc="control periods since the last step (1: no sample lost)"),
    Signal("reset", unit="1", range=(0.0, 1.0),
           doc="1: release the latched faults, if no trip condition is present"),
)
OUTPUTS = (
    Signal("torque_cmd", unit="N*m", doc="dyno torque command sent to the inverter"),
    Signal("status", unit="1", ctype="uint32",
           doc="the fault word: latched faults and warnings DYNOGEN_SUP_FAULT_*"),
    Signal("tripped", unit="1", doc="1: in the safe state (ramping down or free-wheeling)"),
    Signal("safe", unit="1", doc="1: the ramp is done, the dyno free-wheels"),
)
STATE = (
    Signal("primed", doc="1 once a sample has been seen (the previous values below are valid)"),
    Signal("omega_meas_prev", unit="rad/s", doc="last finite encoder speed"),
    Signal("omega_ref_prev", unit="rad/s", doc="last finite reference"),
    Signal("ref_time_prev", unit="s", doc="newest reference timestamp seen (finite)"),
    Signal("t_dm_prev", unit="N*m", doc="last finite DM torque"),
    Signal("enable_prev", doc="enable line of the last sample, 0 or 1"),
    Signal("frozen_change", unit="rad/s",
           doc="speed change the torques imply since the encoder reading last changed"),
    Signal("deviation_count", doc="samples the speed deviation has lasted"),
    Signal("stale_count", doc="samples since the reference timestamp last advanced"),
    Signal("tracking_count", doc="samples the torque-tracking error has lasted"),
    Signal("controller_count", doc="samples the controller's INPUT_FAULT has lasted"),
    Signal("toggles", doc="leaky count of the enable line's changes"),
    Signal("t_expected", unit="N*m", doc="dyno torque the commands sent lead to at the next sample"),
    Signal("torque_out", unit="N*m", doc="the command sent in the last sample"),
    Signal("tripped", doc="1: a trip is latched"),
) + tuple(Signal(latch, doc=f"1: {name} latched") for latch, name, _v, _t, _d in FAULTS)
PARAMS = (
    Signal("overspeed_limit", unit="rad/s"), Signal("encoder_step_max", unit="rad/s"),
    Signal("frozen_speed_change", unit="rad/s"),
    Signal("speed_per_torque", unit="rad/s/(N*m)", doc="ts / Jd: dyno speed change per N*m over a sample"),
    Signal("deviation_limit", unit="rad/s"),
    Signal("deviation_samples", doc="deviation_time in samples"),
    Signal("stale_samples", doc="reference_timeout in samples"),
    Signal("reference_step_max", unit="rad/s"),
    Signal("tracking_limit", unit="N*m"), Signal("tracking_samples", doc="tracking_time in samples"),
    Signal("dyno_lag", doc="exp(-ts / tau) of the dyno torque loop"),
    Signal("shaft_torque_trip", unit="N*m"),
    Signal("controller_samples", doc="controller_fault_time in samples"),
    Signal("dut_torque_step_max", unit="N*m"),
    Signal("enable_toggles_max"), Signal("toggle_decay", doc="exp(-ts / enable_toggle_window)"),
    Signal("lost_periods_max"),
    Signal("ramp_step", unit="N*m", doc="torque removed per sample in the safe state"),
    Signal("torque_max", unit="N*m", doc="dyno torque limit of the speed controller"),
)


def _samples(time_s: float, ts: float) -> float:
    """A time as a whole number of control samples (at least one)."""
    return float(max(1, int(round(time_s / ts))))


def params_from_config(cfg) -> dict:
    """The supervisor's parameters (SI, times as sample counts) from the configuration."""
    sv, ts, b = cfg.supervisor, cfg.controller.sample_time, cfg.bench
    return {
        "overspeed_limit": sv.overspeed_limit, "encoder_step_max": sv.encoder_step_max,
        "frozen_speed_change": sv.frozen_speed_change,
        "speed_per_torque": ts / b.dyno_inertia,
        "deviation_limit": sv.deviation_limit,
        "deviation_samples": _samples(sv.deviation_time, ts),
        "stale_samples": _samples(sv.reference_timeout, ts),
        "reference_step_max": sv.reference_step_max,
        "tracking_limit": sv.tracking_limit, "tracking_samples": _samples(sv.tracking_time, ts),
        "dyno_lag": math.exp(-ts / b.dyno_torque_time_constant),
        "shaft_torque_trip": sv.shaft_torque_trip,
        "controller_samples": _samples(sv.controller_fault_time, ts),
        "dut_torque_step_max": sv.dut_torque_step_max,
        "enable_toggles_max": sv.enable_toggles_max,
        "toggle_decay": math.exp(-ts / sv.enable_toggle_window),
        "lost_periods_max": sv.lost_periods_max,
        "ramp_step": cfg.controller.torque_max / sv.ramp_time * ts,
        "torque_max": cfg.controller.torque_max,
    }


def initial_state(p: dict, ops) -> dict:
    """Nothing seen yet, nothing latched, no command sent."""
    zero = ops.const(0.0)
    return {s.name: zero for s in STATE}


def _finite(x, ops):
    return ops.fabs(x) < ops.const(FINITE_MAX)


def _flag(cond, ops):
    return ops.where(cond, ops.const(1.0), ops.const(0.0))


def _count(cond, count, ops):
    """count + 1 while cond holds, else 0."""
    return ops.where(cond, count + ops.const(1.0), ops.const(0.0))


def _bit(word, value: int, ops):
    """Bit `value` (a power of two) of a status word held as a real."""
    c = ops.const
    return ops.floor(word / c(float(value))) - c(2.0) * ops.floor(word / c(2.0 * value)) > c(0.5)


def _toward_zero(x, step, ops):
    """x moved towards 0 by step, never past it."""
    zero = ops.const(0.0)
    return ops.where(x > zero, ops.fmax(x - step, zero), ops.fmin(x + step, zero))


def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
    """One control sample (module docstring)."""
    s, u, c = state, inputs, ops.const
    zero, one = c(0.0), c(1.0)
    primed = s["primed"] > c(0.5)
    clean = {name: ops.where(_finite(u[name], ops), u[name], zero)
             for name in ("omega_ref", "ref_time", "omega_meas", "ctrl_torque", "ctrl_status",
                          "t_dyno", "t_shaft", "t_dm")}
    ok = {name: _finite(u[name], ops) for name in clean}

    # 1. encoder: finite, below overspeed, plausible steps, not frozen
    om = clean["omega_meas"]
    overspeed = ops.fabs(om) > p["overspeed_limit"]
    implausible = ops.logic_and(primed, ops.fabs(om - s["omega_meas_prev"]) > p["encoder_step_max"])
    same = ops.logic_and(ops.logic_and(primed, ok["omega_meas"]), om == s["omega_meas_prev"])
    frozen_change = ops.where(same, s["frozen_change"] + p["speed_per_torque"] * (
        clean["t_shaft"] + clean["t_dyno"]), zero)
    frozen = ops.fabs(frozen_change) > p["frozen_speed_change"]
    encoder = ops.logic_or(ops.logic_not(ok["omega_meas"]), ops.logic_or(implausible, frozen))

    # 2. speed deviation, held for deviation_samples
    deviating = ops.logic_and(ops.logic_and(ok["omega_meas"], ok["omega_ref"]),
                              ops.fabs(om - clean["omega_ref"]) > p["deviation_limit"])
    deviation_count = _count(deviating, s["deviation_count"], ops)
    deviation = deviation_count > p["deviation_samples"]

    # 3. reference: timestamp advancing, finite, no jump
    fresh = ops.logic_or(ops.logic_not(primed), clean["ref_time"] > s["ref_time_prev"])
    stale_count = ops.where(fresh, zero, s["stale_count"] + one)
    jump = ops.logic_and(primed, ops.fabs(clean["omega_ref"] - s["omega_ref_prev"])
                         > p["reference_step_max"])
    reference = ops.logic_or(ops.logic_or(ops.logic_not(ok["omega_ref"]), ops.logic_not(ok["ref_time"])),
                             ops.logic_or(stale_count > p["stale_samples"], jump))

    # 4. dyno-torque tracking against the lag's response to the command sent
    off_track = ops.logic_and(primed, ops.fabs(clean["t_dyno"] - s["t_expected"]) > p["tracking_limit"])
    tracking_count = _count(off_track, s["tracking_count"], ops)
    tracking = ops.logic_or(ops.logic_not(ok["t_dyno"]), tracking_count > p["tracking_samples"])

    # 5. shaft torque
    shaft = ops.logic_or(ops.logic_not(ok["t_shaft"]), ops.fabs(clean["t_shaft"]) > p["shaft_torque_trip"])

    # 6. the speed controller
    input_fault = ops.logic_or(ops.logic_not(ok["ctrl_status"]),
                               _bit(clean["ctrl_status"], STATUS_INPUT_FAULT, ops))
    controller_count = _count(input_fault, s["controller_count"], ops)
    controller = ops.logic_or(ops.logic_not(ok["ctrl_torque"]),
                              controller_count > p["controller_samples"])

    # 7. enable chatter: a leaky count of the line's changes
    enable_now = _flag(u["enable"] > c(0.5), ops)
    toggled = ops.logic_and(primed, ops.fabs(enable_now - s["enable_prev"]) > c(0.5))
    toggles = s["toggles"] * p["toggle_decay"] + _flag(toggled, ops)
    chatter = toggles > p["enable_toggles_max"]

    # 8. timing (a NaN count of periods is a timing fault too)
    periods_ok = _finite(u["periods"], ops)
    timing = ops.logic_or(ops.logic_not(periods_ok), u["periods"] > p["lost_periods_max"] + c(0.5))
    lost = ops.logic_and(periods_ok, u["periods"] > c(1.5))

    # 9. the device under test's torque
    dut_step = ops.logic_or(ops.logic_not(ok["t_dm"]), ops.logic_and(
        primed, ops.fabs(clean["t_dm"] - s["t_dm_prev"]) > p["dut_torque_step_max"]))

    now = {"f_overspeed": overspeed, "f_encoder": encoder, "f_deviation": deviation,
           "f_reference": reference, "f_tracking": tracking, "f_shaft": shaft,
           "f_controller": controller, "f_enable": chatter, "f_timing": timing,
           "w_dut": dut_step, "w_lost": lost}
    trip_now = now["f_overspeed"]
    for latch, _n, _v, trips, _d in FAULTS[1:]:
        if trips:
            trip_now = ops.logic_or(trip_now, now[latch])
    release = ops.logic_and(u["reset"] > c(0.5), ops.logic_not(trip_now))
    latches = {latch: ops.where(release, _flag(now[latch], ops),
                                ops.where(now[latch], one, s[latch]))
               for latch, _n, _v, _t, _d in FAULTS}
    tripped = ops.logic_or(trip_now, ops.logic_and(s["tripped"] > c(0.5), ops.logic_not(release)))

    # the safe state: ramp the last command sent to zero, then free-wheel
    ramped = _toward_zero(s["torque_out"], p["ramp_step"], ops)
    torque_out = ops.where(tripped, ramped, clean["ctrl_torque"])
    safe = ops.logic_and(tripped, torque_out == zero)
    t_max = p["torque_max"]
    sent = ops.fmin(ops.fmax(torque_out, -t_max), t_max)      # what the dyno loop follows
    fault = status_word([(latches[latch] > c(0.5), value) for latch, _n, value, _t, _d in FAULTS],
                        ops)

    new_state = {
        "primed": one,
        "omega_meas_prev": ops.where(ok["omega_meas"], om, s["omega_meas_prev"]),
        "omega_ref_prev": ops.where(ok["omega_ref"], clean["omega_ref"], s["omega_ref_prev"]),
        "ref_time_prev": ops.where(fresh, clean["ref_time"], s["ref_time_prev"]),
        "t_dm_prev": ops.where(ok["t_dm"], clean["t_dm"], s["t_dm_prev"]), "enable_prev": enable_now,
        "frozen_change": frozen_change, "deviation_count": deviation_count,
        "stale_count": stale_count, "tracking_count": tracking_count,
        "controller_count": controller_count, "toggles": toggles,
        "t_expected": sent + (clean["t_dyno"] - sent) * p["dyno_lag"],
        "torque_out": torque_out, "tripped": _flag(tripped, ops), **latches,
    }
    outputs = {"torque_cmd": torque_out, "status": fault, "tripped": _flag(tripped, ops),
               "safe": _flag(safe, ops)}
    return new_state, outputs


def drive_parts(cfg, seed: int, scale: float):
    """Input sequences that take each check both ways (a frozen reading, a stale stream,
    a chattering enable, lost periods, a reset), for the decision-coverage campaign."""
    from .supervisor_exercise import drive_parts as parts
    return parts(cfg, seed, scale)


MODEL = Model(
    name="supervisor", c_prefix="dynogen_sup",
    doc="safety supervisor of a dyno: trips, latched faults, torque ramp to the free-wheeling safe state",
    algorithm=__doc__[__doc__.index("Every control"):], inputs=INPUTS, outputs=OUTPUTS,
    state_signals=lambda p: STATE, param_signals=lambda p: PARAMS,
    params_from_config=params_from_config, initial_state=initial_state, step=step,
    traced_modules=(input_guard, sys.modules[__name__]), status_bits=STATUS_BITS,
    status_prefix="DYNOGEN_SUP_FAULT", drive_parts=drive_parts,
    title="Safety supervisor of the dynamometer")
