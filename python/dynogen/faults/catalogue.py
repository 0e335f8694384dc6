"""The faults of the campaign: where each is injected, how large, and what it must meet.

Each `Fault` sets the parameters of the injectors of `scenarios.simulate.FAULT_SCHEDULE`
for a window starting at the injection sample k0, on the left side of the bench. The
campaign runs it at each injection time of each scenario (`TIMES`). A fault must be
detected: the supervisor's fault word of that side gains one of the `expected` bits
within `latency_max` of k0; and until the dyno is safe (after a trip) or over the
observation window (a warning: the dyno keeps controlling), the peak shaft torque stays
within the shaft's rating and the peak dyno torque within the dyno's limit. Every limit
comes from the configuration (the [supervisor] section gives each its reason).

Tolerated disturbances (`TOLERATED`) are the other side of the same coin: a
single-count encoder glitch is within the encoder's resolution (0.096 rad/s at 2 kHz),
so it must not trip the bench (a false trip ends a test run), and its speed error stays
below the encoder step limit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from ..plant import fault_injection as injector

SIDE = "l"
#: injection times per scenario, s: cruise, the manoeuvre, and late in the run
#: (the drive cycle's: accelerating, braking, accelerating again; it idles with no torque
#: at 0-15 s and 62-82 s, where a frozen encoder or a lost dyno torque changes nothing)
TIMES = {"dlc": (3.0, 9.5, 14.0), "split-mu": (2.0, 6.0, 9.0), "drive-cycle": (17.0, 57.0, 96.0)}
OBSERVE = 0.5          # s of trace after the injection (every fault window ends by then)
WINDOW = 0.3           # s a lasting fault is applied


@dataclass(frozen=True)
class Fault:
    key: str
    what: str
    #: (cfg, k0, ts) -> {instance: {parameter: value}} over the injectors' no-fault ones
    inject: Callable[[object, int, float], dict[str, dict]]
    expected: tuple[str, ...]                 # supervisor bits any of which is a detection
    latency_max: Callable[[object], float]    # cfg -> s
    criterion: str                            # the latency criterion in words
    #: cfg -> rad/s: a bound on the peak speed error until safe, where the fault can
    #: only be seen once the shaft has moved (None: no bound)
    speed_error_max: Callable[[object], float] | None = None


def _window(model, instance: str, k0: int, n: int, **channels) -> dict[str, dict]:
    p = injector.no_fault(injector.channels(model))
    p.update(k_start=float(k0), k_end=float(k0 + n))
    p.update({key: float(v) for key, v in channels.items()})
    return {instance: p}


def link(k0: int, n: int, **channels) -> dict[str, dict]:
    return _window(injector.LINK, f"link_{SIDE}", k0, n, **channels)


def dut(k0: int, n: int, **channels) -> dict[str, dict]:
    return _window(injector.DUT, f"dut_{SIDE}", k0, n, **channels)


def dyno(k0: int, n: int, **channels) -> dict[str, dict]:
    return _window(injector.DYNO, f"dyno_{SIDE}", k0, n, **channels)


def _samples(seconds: float, ts: float) -> int:
    return max(1, int(round(seconds / ts)))


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:g} ms"


def _lasting(ts: float) -> int:
    return _samples(WINDOW, ts)


def _counts_speed(cfg, counts: float) -> float:
    """The speed error of `counts` extra encoder counts in one sample, rad/s."""
    return counts * 2.0 * math.pi / cfg.bench.encoder_counts_per_rev / cfg.controller.sample_time


def _within(samples: int) -> Callable[[object], float]:
    return lambda cfg: samples * cfg.controller.sample_time


NAN = math.nan
GLITCH_COUNTS = 200.0      # a burst of spurious counts in one sample: 19 rad/s
NOISE = 20.0               # rad/s, amplitude of the noise burst
REFERENCE_JUMP = 30.0      # rad/s
FX_OUT_OF_RANGE = -1000.0  # N: a negative adhesion limit
TOGGLE_PERIOD = 1.0        # samples between two changes of the enable line

FAULTS = (
    Fault("encoder-nan", "encoder dropout: the speed reads NaN",
          lambda cfg, k0, ts: link(k0, _lasting(ts), omega_meas_replace=1, omega_meas_value=NAN),
          ("ENCODER",), _within(2), "detected within 2 samples"),
    Fault("encoder-frozen", "encoder frozen: the speed keeps its last value",
          lambda cfg, k0, ts: link(k0, _lasting(ts), omega_meas_hold=1),
          ("ENCODER", "SPEED_DEVIATION"), lambda cfg: OBSERVE,
          "seen only once the torques move the shaft: detected within the observation, "
          "peak speed error until safe below 2 frozen_speed_change",
          lambda cfg: 2.0 * cfg.supervisor.frozen_speed_change),
    Fault("encoder-glitch", f"encoder glitch: {GLITCH_COUNTS:g} spurious counts in one sample",
          lambda cfg, k0, ts: link(k0, 1, omega_meas_offset=_counts_speed(cfg, GLITCH_COUNTS)),
          ("ENCODER",), _within(2), "detected within 2 samples"),
    Fault("encoder-noise", f"encoder noise burst: +-{NOISE:g} rad/s for {_ms(0.05)}",
          lambda cfg, k0, ts: link(k0, _samples(0.05, ts), omega_meas_noise=NOISE),
          ("ENCODER",), _within(10), "detected within 10 samples"),
    Fault("reference-stale", "reference stream stops: references and timestamp frozen",
          lambda cfg, k0, ts: link(k0, _lasting(ts), **{f"{ch}_hold": 1 for ch in (
              "omega_ref", "domega_ref", "fx_max", "load_model", "ref_time")}),
          ("REFERENCE",), lambda cfg: cfg.supervisor.reference_timeout + 2 * cfg.controller.sample_time,
          "detected within reference_timeout + 2 samples"),
    Fault("reference-nan", "reference reads NaN",
          lambda cfg, k0, ts: link(k0, _lasting(ts), omega_ref_replace=1, omega_ref_value=NAN),
          ("REFERENCE",), _within(2), "detected within 2 samples"),
    Fault("reference-jump", f"reference jumps by {REFERENCE_JUMP:g} rad/s",
          lambda cfg, k0, ts: link(k0, _lasting(ts), omega_ref_offset=REFERENCE_JUMP),
          ("REFERENCE",), _within(2), "detected within 2 samples"),
    Fault("fx-max-nan", "F_x,max reads NaN",
          lambda cfg, k0, ts: link(k0, _lasting(ts), fx_max_replace=1, fx_max_value=NAN),
          ("CONTROLLER", "REFERENCE"),
          lambda cfg: cfg.supervisor.controller_fault_time + 2 * cfg.controller.sample_time,
          "detected within controller_fault_time + 2 samples"),
    Fault("fx-max-negative", f"F_x,max out of range ({FX_OUT_OF_RANGE:g} N)",
          lambda cfg, k0, ts: link(k0, _lasting(ts), fx_max_replace=1, fx_max_value=FX_OUT_OF_RANGE),
          ("CONTROLLER",),
          lambda cfg: cfg.supervisor.controller_fault_time + 2 * cfg.controller.sample_time,
          "detected within controller_fault_time + 2 samples"),
    Fault("dm-step-up", "DM torque command steps to +limit",
          lambda cfg, k0, ts: dut(k0, _lasting(ts), torque_cmd_replace=1,
                                  torque_cmd_value=cfg.driveline.dm_torque_max),
          ("DUT_TORQUE_STEP",), _within(2), "reported within 2 samples (a warning)"),
    Fault("dm-step-down", "DM torque command steps to -limit",
          lambda cfg, k0, ts: dut(k0, _lasting(ts), torque_cmd_replace=1,
                                  torque_cmd_value=-cfg.driveline.dm_torque_max),
          ("DUT_TORQUE_STEP",), _within(2), "reported within 2 samples (a warning)"),
    Fault("dyno-torque-loss", "dyno torque loss: the inverter delivers none of its command",
          lambda cfg, k0, ts: dyno(k0, _lasting(ts), torque_cmd_gain=0.0),
          ("TORQUE_TRACKING",), lambda cfg: 0.005, "detected within 5 ms"),
    Fault("dyno-torque-half", "dyno torque loss: the inverter delivers half its command",
          lambda cfg, k0, ts: dyno(k0, _lasting(ts), torque_cmd_gain=0.5),
          ("TORQUE_TRACKING", "SPEED_DEVIATION"),
          lambda cfg: cfg.supervisor.tracking_time + 0.1,
          "detected within tracking_time + 100 ms"),
    Fault("enable-toggling", "enable line toggling every sample",
          lambda cfg, k0, ts: link(k0, _samples(0.05, ts), enable_square=1, enable_value=0.0,
                                   square_period=TOGGLE_PERIOD),
          ("ENABLE_CHATTER",), _within(12), "detected within 12 samples"),
    Fault("lost-sample", "one control period lost: the dyno holds its command, the next step sees 2 periods",
          lambda cfg, k0, ts: {**dyno(k0, 1, torque_cmd_hold=1),
                               **link(k0 + 1, 1, periods_replace=1, periods_value=2.0)},
          ("LOST_SAMPLE",), _within(2), "reported within 2 samples (a warning)"),
    Fault("lost-samples", "two control periods lost in a row",
          lambda cfg, k0, ts: {**dyno(k0, 2, torque_cmd_hold=1),
                               **link(k0 + 2, 1, periods_replace=1, periods_value=3.0)},
          ("TIMING",), _within(3), "detected within 3 samples"),
)

TOLERATED = (
    Fault("encoder-count", "a single-count encoder glitch (within the resolution)",
          lambda cfg, k0, ts: link(k0, 1, omega_meas_offset=_counts_speed(cfg, 1.0)),
          (), lambda cfg: 0.0, "no trip; peak speed error below encoder_step_max"),
)


def by_key(key: str) -> Fault:
    for f in FAULTS + TOLERATED:
        if f.key == key:
            return f
    raise KeyError(f"unknown fault {key!r}: expected one of "
                   f"{', '.join(f.key for f in FAULTS + TOLERATED)}")
