"""The bench loop co-simulated on FMUs: a fixed-step master over fmpy's FMU3Slave.

Takes a scenario, the speed controller (and its precision), the configuration and the
FMI 3 FMUs of the loop's models (`build.build_fmu`); gives the trace of
`scenarios.simulate` (the same columns, one row per control sample), so it can be held
against `dynogen sil` or `dynogen simulate` bit for bit.

The master steps the instances of `scenarios.simulate.SCHEDULE` in its order, one
communication step of ts each per sample, and passes the signals with its connections: an
input from "inst.signal" is that instance's output of this sample (read after its step,
so the FMU later in the order sees it at once: Gauss-Seidel, as the C scheduler of
`dynogen sil` does), from "inst.signal@prev" its output of the previous sample. Before the
first sample the previous outputs are the producers' reset-state elements of the same
names (the convention of `scenarios.simulate`), computed from the model's
`initial_state`: an FMU shows no state. Every instance gets its parameters as the
simulation's (`simulate.plant_params`, the controller's `params_from_config`) through
the FMU's fixed parameters, set in initialisation mode. An f32 controller is given its
inputs as binary32 (the FMI setter rounds to nearest, as the SIL's conversion does) and
its outputs are widened exactly.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from .. import registry
from ..model import params_in
from ..ops import FLOAT64
from ..scenarios import simulate as sim
from ..signals import element_names, flatten
from .variables import RENAMED


class _Instance:
    """One FMU3Slave of the schedule, with its value references by name."""

    def __init__(self, name: str, model, precision: str, folder: Path, params: dict):
        from fmpy import read_model_description
        from fmpy.fmi3 import FMU3Slave
        md = read_model_description(str(folder))
        self.name, self.model = name, model
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.kind = {v.name: v.type for v in md.modelVariables}
        self.slave = FMU3Slave(guid=md.guid, unzipDirectory=str(folder),
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate()
        self.slave.enterInitializationMode(startTime=0.0)
        iface = model.interface(params)
        names = list(element_names(iface.params))
        values = [float(v) for v in flatten(iface.params, params)]
        setter = self.slave.setFloat32 if precision == "f32" else self.slave.setFloat64
        setter([self.vr[n] for n in names], values)
        self.slave.exitInitializationMode()
        self.inputs = [s.name for s in model.inputs]
        self._set = setter
        self._in_vrs = [self.vr[n] for n in self.inputs]
        outs = [(s.name, RENAMED.get(s.name, s.name)) for s in model.outputs]
        self._reals = [(n, self.vr[f]) for n, f in outs if self.kind[f] != "UInt32"]
        self._uints = [(n, self.vr[f]) for n, f in outs if self.kind[f] == "UInt32"]
        self._get = self.slave.getFloat32 if precision == "f32" else self.slave.getFloat64

    def step(self, t: float, ts: float, signals: dict) -> dict:
        self._set(self._in_vrs, [signals[n] for n in self.inputs])
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=ts)
        out = dict(zip((n for n, _ in self._reals), self._get([vr for _, vr in self._reals])))
        if self._uints:
            out.update(zip((n for n, _ in self._uints),
                           self.slave.getUInt32([vr for _, vr in self._uints])))
        return out

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def cosimulate(scenario, controller, cfg, fmus: dict[str, Path], duration: float,
               precision: str = "f64") -> sim.Trace:
    """The trace of `scenario` with the FMUs of `fmus` (model name -> FMI 3 .fmu: the
    plant models' f64 ones and the controller's of `precision`)."""
    import fmpy
    ctrl = registry.get(controller) if isinstance(controller, str) else controller
    ts = cfg.controller.sample_time
    n_steps = int(round(duration / ts))
    work = Path(tempfile.mkdtemp(prefix="dynogen-cosim-"))
    instances: dict[str, _Instance] = {}
    try:
        folders = {}
        for name, path in fmus.items():
            folders[name] = Path(fmpy.extract(str(path), unzipdir=str(work / name)))
        prev: dict[str, dict] = {}
        for inst, model_name, _wiring in sim.SCHEDULE:
            if model_name == sim.CONTROLLER:
                model, params, p = ctrl, ctrl.params_from_config(cfg), precision
            else:
                model, params, p = registry.get(model_name), sim.plant_params(inst, cfg, scenario), "f64"
                prev[inst] = dict(model.initial_state(params_in(params, FLOAT64), FLOAT64))
            instances[inst] = _Instance(inst, model, p, folders[model.name], params)
        plan = [(inst, [(name, sim._source(src)) for name, src in wiring.items()])
                for inst, _model, wiring in sim.SCHEDULE]
        columns = [(c, *sim._source(sim.COLUMN_SOURCES[c])) for c in sim.COLUMNS]
        rows = np.empty((n_steps, len(columns)))
        cur: dict[str, dict] = {}
        for k in range(n_steps):
            t = k * ts
            for inst, wiring in plan:
                signals = {}
                for name, (src, signal, previous) in wiring:
                    signals[name] = signal if src is None else \
                        float((prev if previous else cur)[src][signal])
                cur[inst] = instances[inst].step(t, ts, signals)
            rows[k] = [float((prev if previous else cur)[src][signal])
                       for _c, src, signal, previous in columns]
            prev, cur = cur, prev
        return sim.Trace({c: rows[:, i] for i, c in enumerate(sim.COLUMNS)})
    finally:
        for instance in instances.values():
            instance.close()
        shutil.rmtree(work, ignore_errors=True)
