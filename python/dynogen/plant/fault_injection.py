"""Fault-injection models: signals of the bench loop corrupted over a window of samples.

An injector passes each of its channels (a signal of the loop, input and output of the
same name) through unchanged, except over its window k_start <= k < k_end (k: the
samples since reset), where a channel x becomes, in this order:
    held     the last value before the window, if {ch}_hold is 1 (a frozen signal),
    y =      held-or-x * {ch}_gain + {ch}_offset + {ch}_noise * n(k),
    y =      {ch}_value if {ch}_replace is 1 (a dropout to NaN, a step to a limit),
    y =      {ch}_value every other square_period samples if {ch}_square is 1 (toggling),
with n(k) uniform in [-1, 1) from the Park-Miller generator s <- 16807 s mod (2^31 - 1),
exact in binary64 (every product is below 2^53), seeded by `seed`. Outside the window
the output is the input itself, the same bits; the default parameters have an empty
window. Parameters hold NaN when a case injects it (the parameter file carries raw
binary64 values).

Three placements per side, one model each (`MODELS`): at the device under test's
command (`fault-dut`), on the link from the real-time model and the encoder to the dyno
controller (`fault-link`), and between the supervisor and the dyno inverter
(`fault-dyno`). They stand in for the bench's faulty hardware, not for a part of the bench: they are
not registered, and only the full schedule holds them (`faults` runs it).
"""
from __future__ import annotations

import sys

from ..model import Model
from ..signals import Signal

MODULUS = 2147483647.0      # 2^31 - 1
MULTIPLIER = 16807.0
CHANNEL_PARAMS = (("hold", 0.0), ("gain", 1.0), ("offset", 0.0), ("noise", 0.0),
                  ("replace", 0.0), ("value", 0.0), ("square", 0.0))
INSTANCE_PARAMS = (("k_start", 0.0), ("k_end", 0.0), ("square_period", 1.0), ("seed", 1.0))


def _channel(x, held, active, level, noise, p, ch, ops):
    c = ops.const
    half = c(0.5)
    base = ops.where(p[f"{ch}_hold"] > half, held, x)
    y = base * p[f"{ch}_gain"] + p[f"{ch}_offset"] + p[f"{ch}_noise"] * noise
    y = ops.where(p[f"{ch}_replace"] > half, p[f"{ch}_value"], y)
    y = ops.where(ops.logic_and(p[f"{ch}_square"] > half, level > half), p[f"{ch}_value"], y)
    return ops.where(active, y, x)


def make_step(channels: tuple[str, ...]):
    def step(state: dict, inputs: dict, p: dict, ops) -> tuple[dict, dict]:
        c = ops.const
        zero, one = c(0.0), c(1.0)
        k = state["k"]
        active = ops.logic_and(k >= p["k_start"], k < p["k_end"])
        # Park-Miller: q may round up to the next integer, then the remainder is negative
        product = state["lcg"] * c(MULTIPLIER)
        rest = product - ops.floor(product / c(MODULUS)) * c(MODULUS)
        lcg = ops.where(rest < zero, rest + c(MODULUS), rest)
        noise = lcg / c(MODULUS) * c(2.0) - one
        count = ops.where(active, state["square_count"] + one, zero)
        flip = count >= p["square_period"]
        level = ops.where(flip, one - state["square_level"], state["square_level"])
        count = ops.where(flip, zero, count)
        out = {ch: _channel(inputs[ch], state[f"{ch}_held"], active, level, noise, p, ch, ops)
               for ch in channels}
        new_state = {"k": k + one, "lcg": lcg, "square_count": count, "square_level": level,
                     **{f"{ch}_held": ops.where(active, state[f"{ch}_held"], inputs[ch])
                        for ch in channels}}
        return new_state, out
    return step


def injector(name: str, c_prefix: str, doc: str, channels: tuple[tuple[str, str], ...]) -> Model:
    """The injector model of `channels`: (signal name, unit) each."""
    names = tuple(ch for ch, _unit in channels)
    params = tuple(Signal(n) for n, _d in INSTANCE_PARAMS) + tuple(
        Signal(f"{ch}_{n}") for ch in names for n, _d in CHANNEL_PARAMS)
    state = (Signal("k", doc="samples since reset"), Signal("lcg", doc="noise generator state"),
             Signal("square_count"), Signal("square_level")) + tuple(
        Signal(f"{ch}_held", unit=unit, doc="value before the window") for ch, unit in channels)

    def params_from_config(cfg) -> dict:
        return no_fault(names)

    def initial_state(p: dict, ops) -> dict:
        zero = ops.const(0.0)
        return {"k": zero, "lcg": p["seed"], "square_count": zero, "square_level": zero,
                **{f"{ch}_held": zero for ch in names}}

    return Model(
        name=name, c_prefix=c_prefix, doc=doc, algorithm=__doc__,
        inputs=tuple(Signal(ch, unit=unit) for ch, unit in channels),
        outputs=tuple(Signal(ch, unit=unit) for ch, unit in channels),
        state_signals=lambda p: state, param_signals=lambda p: params,
        params_from_config=params_from_config, initial_state=initial_state,
        step=make_step(names), traced_modules=(sys.modules[__name__],), precisions=("f64",))


def no_fault(channels) -> dict:
    """The parameters of an injector that passes everything through (an empty window)."""
    return {**dict(INSTANCE_PARAMS), **{f"{ch}_{n}": d for ch in channels for n, d in CHANNEL_PARAMS}}


DUT = injector("fault-dut", "dynogen_fi_dut", "fault injection at the DM torque command",
               (("torque_cmd", "N*m"),))
LINK = injector("fault-link", "dynogen_fi_link",
                "fault injection on the dyno controller's inputs (encoder, references, enable, timing)",
                (("omega_meas", "rad/s"), ("omega_ref", "rad/s"), ("domega_ref", "rad/s^2"),
                 ("fx_max", "N"), ("load_model", "N*m"), ("ref_time", "s"), ("enable", "1"),
                 ("periods", "1")))
DYNO = injector("fault-dyno", "dynogen_fi_dyno", "fault injection between the supervisor and the dyno",
                (("torque_cmd", "N*m"),))
MODELS = {m.name: m for m in (DUT, LINK, DYNO)}


def channels(model: Model) -> tuple[str, ...]:
    return tuple(s.name for s in model.inputs)
