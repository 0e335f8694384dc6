"""Closed-loop model-in-the-loop run: the bench's models stepped on floats, in a fixed order.

The loop is the registered models, each stepped once per control sample through its
`step(state, inputs, params, FLOAT64)` (`ModelRunner`), in the order and with the
connections of `SCHEDULE` (the order a fixed-step scheduler in C runs the generated
steps, so a C loop of them computes the same bits):
  1. vcu       the DEP's VCU: pedal and wheel angle of the driver, and the vehicle's
               V_x, r and front slip ratios, all of the previous sample -> DM commands;
  2. dm_l/_r   the drive motors (torque lag), speed = the bench DM speed of the
               previous sample;
  3. dvrrt     the real-time model, driven by the DM torques: vehicle step, the dyno
               references omega_ref, domega_ref, F_x,max = mu Fz (30), the model's DM
               load, the theoretical load (22), and the driver for the next sample;
  4. ctrl_l/_r the dyno speed controllers (any object with `step(**signals) ->
               outputs`, one per side, from `make_controller(side)`: the Python
               reference or the generated C), with the encoder speed of the previous
               sample; they take the signals they declare of omega_ref, domega_ref,
               omega_meas, fx_max, load_model and enable;
  5. sup_l/_r  the safety supervisors (`controller.supervisor`): the controller's
               command passes to the dyno unchanged until a trip, then the safe state;
  6. bench_l/_r the bench sides over the sample in plant sub-steps, and the encoder.
`FAULT_SCHEDULE` is the same loop with fault injectors (`plant.fault_injection`) at the DM
commands, on the links to the dyno controllers and before the dynos; with no fault they
pass every value through, and `SCHEDULE` is that schedule without them.
A source "inst.signal" is the output of an instance earlier in the same sample,
"inst.signal@prev" its output of the previous sample: every such output is named like
a state element of its model and equal to it (`plant.dvrrt`, `plant.bench`), so after
reset it is that element of the reset state. One row of the trace per control sample,
each column a source too (`COLUMN_SOURCES`).
"""
from __future__ import annotations

import sys
import time
from operator import itemgetter
from typing import Callable

import numpy as np

from .. import registry
from ..config import BenchConfig
from ..model import params_in
from ..plant import fault_injection as injector
from ..ops import FLOAT64
from .definitions import Scenario

SIDES = ("l", "r")
WHEELS = ("fl", "fr", "rl", "rr")
SIDE_SIGNALS = ("omega_ref", "domega_ref", "omega_dm", "omega_dyno", "omega_meas", "T_dm",
                "T_shaft", "T_theory", "T_model", "T_cmd", "T_dyno", "kp", "ki", "dydu",
                "inertia_torque", "adhesion_torque", "status", "fault", "safe")
WHEEL_SIGNALS = ("Fz", "Fx", "Fy", "lambda", "alpha", "mu")
COLUMNS = (("t", "x", "y", "y_ref", "psi", "vx", "vy", "r", "delta", "pedal", "v_ref")
           + tuple(f"{s}_{side}" for s in SIDE_SIGNALS for side in SIDES)
           + tuple(f"{s}_{w}" for s in WHEEL_SIGNALS for w in WHEELS))

#: the model of a speed-controller instance (the controller the run is made with)
CONTROLLER = "speed-controller"

def _link_inputs(side: str) -> dict:
    """What reaches a side's dyno controller: the references of the real-time model, its
    timestamp, the encoder speed of the previous sample, the enable line and the control
    periods since the last step (the channels of `plant.fault_injection.LINK`)."""
    return {"omega_meas": f"bench_{side}.omega_meas@prev", "omega_ref": f"dvrrt.omega_ref_{side}",
            "domega_ref": f"dvrrt.domega_ref_{side}", "fx_max": f"dvrrt.fx_max_{side}",
            "load_model": f"dvrrt.load_model_{side}", "ref_time": "dvrrt.time",
            "enable": 1.0, "periods": 1.0}


def _controller_inputs(side: str) -> dict:
    return {name: f"link_{side}.{name}"
            for name in ("omega_ref", "domega_ref", "omega_meas", "fx_max", "load_model", "enable")}


def _supervisor_inputs(side: str) -> dict:
    return {"omega_ref": f"link_{side}.omega_ref", "ref_time": f"link_{side}.ref_time",
            "omega_meas": f"link_{side}.omega_meas", "ctrl_torque": f"ctrl_{side}.torque_cmd",
            "ctrl_status": f"ctrl_{side}.status", "t_dyno": f"bench_{side}.t_dyno@prev",
            "t_shaft": f"bench_{side}.t_shaft@prev", "t_dm": f"dm_{side}.torque",
            "enable": f"link_{side}.enable", "periods": f"link_{side}.periods", "reset": 0.0}


def _side(side: str) -> tuple:
    return (
        (f"link_{side}", "fault-link", _link_inputs(side)),
        (f"ctrl_{side}", CONTROLLER, _controller_inputs(side)),
        (f"sup_{side}", "supervisor", _supervisor_inputs(side)),
        (f"dyno_{side}", "fault-dyno", {"torque_cmd": f"sup_{side}.torque_cmd"}),
        (f"bench_{side}", "bench", {"t_dm": f"dm_{side}.torque",
                                    "torque_cmd": f"dyno_{side}.torque_cmd"}),
    )


#: one control sample with the fault injectors in place (`plant.fault_injection`): at the DM
#: commands (dut_*), on the links to the dyno controllers (link_*) and between the
#: supervisors and the dynos (dyno_*); (instance, model, {input: source}) in step order
FAULT_SCHEDULE = (
    ("vcu", "vcu", {"pedal": "dvrrt.pedal@prev", "delta": "dvrrt.delta@prev",
                    "vx": "dvrrt.vx@prev", "yaw_rate": "dvrrt.r@prev",
                    "slip_fl": "dvrrt.slip_fl@prev", "slip_fr": "dvrrt.slip_fr@prev"}),
    ("dut_l", "fault-dut", {"torque_cmd": "vcu.torque_cmd_l"}),
    ("dut_r", "fault-dut", {"torque_cmd": "vcu.torque_cmd_r"}),
    ("dm_l", "drive-motor", {"torque_cmd": "dut_l.torque_cmd", "omega": "bench_l.omega_m@prev"}),
    ("dm_r", "drive-motor", {"torque_cmd": "dut_r.torque_cmd", "omega": "bench_r.omega_m@prev"}),
    ("dvrrt", "dvrrt", {"t_dm_l": "dm_l.torque", "t_dm_r": "dm_r.torque"}),
) + _side("l") + _side("r")


def without(schedule: tuple, models) -> tuple:
    """The schedule with the instances of `models` left out and their outputs wired
    through: a reader of "inst.signal" reads the source of inst's input of that name
    (the injectors pass their channels through, so the values are the same bits)."""
    through: dict[str, object] = {}
    out = []
    for inst, model, wiring in schedule:
        wiring = {name: through.get(src, src) if isinstance(src, str) else src
                  for name, src in wiring.items()}
        if model in models:
            through.update({f"{inst}.{name}": src for name, src in wiring.items()})
        else:
            out.append((inst, model, wiring))
    return tuple(out)


#: one control sample: (instance, model, {input: source}) in the order they are stepped
#: (the full schedule without its injectors)
SCHEDULE = without(FAULT_SCHEDULE, set(injector.MODELS))


def instance_models(schedule=SCHEDULE) -> dict[str, str]:
    """The model of every plant-side instance of a schedule (all but the speed controllers)."""
    return {inst: model for inst, model, _w in schedule if model != CONTROLLER}


#: the models of the plant-side instances of SCHEDULE
PLANT_MODELS = instance_models()


def model_named(name: str):
    """A model of a schedule: a registered one, or a fault injector."""
    return injector.MODELS.get(name) or registry.get(name)


_SIDE_SOURCES = {
    "omega_ref": "dvrrt.omega_ref_{s}", "domega_ref": "dvrrt.domega_ref_{s}",
    "omega_dm": "bench_{s}.omega_m", "omega_dyno": "bench_{s}.omega_d",
    "omega_meas": "bench_{s}.omega_meas@prev", "T_dm": "dm_{s}.torque",
    "T_shaft": "bench_{s}.t_shaft", "T_theory": "dvrrt.load_theory_{s}",
    "T_model": "dvrrt.load_model_{s}", "T_cmd": "ctrl_{s}.torque_cmd", "T_dyno": "bench_{s}.t_dyno",
    "kp": "ctrl_{s}.kp", "ki": "ctrl_{s}.ki", "dydu": "ctrl_{s}.dydu",
    "inertia_torque": "ctrl_{s}.inertia_torque", "adhesion_torque": "ctrl_{s}.adhesion_torque",
    "status": "ctrl_{s}.status", "fault": "sup_{s}.status", "safe": "sup_{s}.safe",
}
_WHEEL_SOURCES = {"Fz": "fz", "Fx": "fx", "Fy": "fy", "lambda": "slip", "alpha": "alpha", "mu": "mu"}

#: the source of every trace column: the driver's pedal, wheel angle and reference speed
#: applied over sample k are the ones the DVRRT model computed at the end of sample k - 1
COLUMN_SOURCES = dict(
    {"t": "dvrrt.time", "x": "dvrrt.x", "y": "dvrrt.y", "y_ref": "dvrrt.y_ref",
     "psi": "dvrrt.psi", "vx": "dvrrt.vx", "vy": "dvrrt.vy", "r": "dvrrt.r",
     "delta": "dvrrt.delta@prev", "pedal": "dvrrt.pedal@prev", "v_ref": "dvrrt.v_ref@prev"},
    **{f"{sig}_{s}": _SIDE_SOURCES[sig].format(s=s) for sig in SIDE_SIGNALS for s in SIDES},
    **{f"{sig}_{w}": f"dvrrt.{_WHEEL_SOURCES[sig]}_{w}" for sig in WHEEL_SIGNALS for w in WHEELS})
assert tuple(COLUMN_SOURCES) == COLUMNS


class Trace(dict):
    """Column name -> numpy array, one entry per control sample (SI units)."""

    @property
    def n(self) -> int:
        return len(self["t"])


class ModelRunner:
    """A registered model stepped on floats (`step(**signals) -> outputs`): its parameters,
    its state from `initial_state`, and the inputs it declares taken from the signals."""

    def __init__(self, model, params: dict, ops=FLOAT64):
        self.model = registry.get(model) if isinstance(model, str) else model
        self.ops = ops
        self.params = params_in(params, ops)
        self.state = self.model.initial_state(self.params, ops)
        self._names = tuple(s.name for s in self.model.inputs)

    def step(self, **signals) -> dict:
        c = self.ops.const
        inputs = {name: c(signals[name]) for name in self._names}
        self.state, outputs = self.model.step(self.state, inputs, self.params, self.ops)
        return outputs


def plant_params(instance: str, cfg: BenchConfig, scenario: Scenario) -> dict:
    """The parameters of a plant-side instance of `FAULT_SCHEDULE` in a scenario: the
    model's `scenario_params(cfg, scenario)` where it has scenario data (dvrrt, bench),
    else its `params_from_config(cfg)` (the injectors': no fault)."""
    model = model_named(instance_models(FAULT_SCHEDULE)[instance])
    module = sys.modules[model.step.__module__]
    scenario_params = getattr(module, "scenario_params", None)
    return scenario_params(cfg, scenario) if scenario_params else model.params_from_config(cfg)


def _source(src):
    """(instance, signal, previous sample?) of a source, or the number itself."""
    if not isinstance(src, str):
        return None, float(src), False
    ref, _, when = src.partition("@")
    inst, _, signal = ref.partition(".")
    return inst, signal, when == "prev"


def simulate(scenario: Scenario, cfg: BenchConfig, make_controller: Callable[[str], object],
             duration: float | None = None, progress: bool = False,
             make_plant: Callable[[str, object, dict], object] | None = None,
             schedule: tuple = SCHEDULE, params: dict[str, dict] | None = None) -> Trace:
    """Run `scenario` with one controller per side from `make_controller(side)`.

    make_plant(instance, model, params): the runner of a plant instance (default
    `ModelRunner`, the Python reference); any object with `step(**signals) -> outputs`
    and, after construction, `state` (a dict of the reset state) will do, e.g. the
    generated C of the model. schedule: SCHEDULE, or FAULT_SCHEDULE with its injectors;
    params: instance -> parameters in place of `plant_params` (a fault case's injectors)."""
    ts = cfg.controller.sample_time
    n_steps = int(round((duration if duration is not None else scenario.duration) / ts))
    make_plant = make_plant or (lambda inst, model, params: ModelRunner(model, params))
    given = params or {}
    plant = instance_models(schedule)
    runners = {inst: make_plant(inst, model_named(plant[inst]),
                                given[inst] if inst in given else plant_params(inst, cfg, scenario))
               for inst in plant}
    runners.update({f"ctrl_{side}": make_controller(side) for side in SIDES})
    # previous sample's outputs: after reset, the producers' state (module docstring)
    prev = {inst: dict(runners[inst].state) for inst in plant}
    cur: dict[str, dict] = {}
    plan = [(inst, runners[inst], [(name, _source(src)) for name, src in wiring.items()])
            for inst, _model, wiring in schedule]
    # the columns read per (instance, sample) group in one itemgetter call, then put in order
    groups: dict[tuple[str, bool], list[str]] = {}
    where_in_row = []
    for c in COLUMNS:
        inst, signal, previous = _source(COLUMN_SOURCES[c])
        names = groups.setdefault((inst, previous), [])
        where_in_row.append((list(groups).index((inst, previous)), len(names)))
        names.append(signal)
    getters = [(inst, previous, itemgetter(*names) if len(names) > 1 else
                (lambda d, n=names[0]: (d[n],)))
               for (inst, previous), names in groups.items()]
    order = np.array([sum(len(n) for n in list(groups.values())[:g]) + i for g, i in where_in_row])

    rows = np.empty((n_steps, len(COLUMNS)))
    started = time.monotonic()
    next_report = started + 2.0
    for k in range(n_steps):
        for inst, runner, wiring in plan:
            signals = {}
            for name, (src, signal, previous) in wiring:
                if src is None:
                    signals[name] = signal
                else:
                    signals[name] = (prev if previous else cur)[src][signal]
            cur[inst] = runner.step(**signals)
        values = []
        for inst, previous, get in getters:
            values.extend(get((prev if previous else cur)[inst]))
        rows[k] = np.array(values, dtype=float)[order]
        prev, cur = cur, prev

        if progress and time.monotonic() >= next_report:
            next_report = time.monotonic() + 2.0
            print(f"  {scenario.name}: {100.0 * (k + 1) / n_steps:5.1f} %  "
                  f"(t = {k * ts:6.1f} s of {n_steps * ts:.1f} s)", file=sys.stderr, flush=True)
    if progress:
        print(f"  {scenario.name}: done, {n_steps * ts:.1f} s simulated in "
              f"{time.monotonic() - started:.1f} s", file=sys.stderr, flush=True)
    return Trace({name: rows[:, i] for i, name in enumerate(COLUMNS)})


def write_trace_csv(trace: Trace, path) -> None:
    header = ",".join(COLUMNS)
    data = np.column_stack([trace[c] for c in COLUMNS])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")
