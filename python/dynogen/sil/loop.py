"""One SIL run of a scenario: plan, build, run, in that order (the command's core).

Takes the scenario, the controller model, its precision and the configuration; gives
the trace (bit for bit that of `dynogen simulate` in f64) and the run's facts for
sil.json (the executable's timing, the build key, reuse).
"""
from __future__ import annotations

from .. import registry
from ..model import Model
from ..scenarios import simulate as sim
from . import build as sil_build
from . import harness
from . import run as sil_run


def instance_params(controller: Model, cfg, scenario, schedule=sim.SCHEDULE) -> dict[str, dict]:
    """The SI parameters of every instance of the schedule: the plant's from
    `simulate.plant_params`, each controller's from its `params_from_config`."""
    params = {inst: sim.plant_params(inst, cfg, scenario) for inst in sim.instance_models(schedule)}
    for name, model, _wiring in schedule:
        if model == sim.CONTROLLER:
            params[name] = controller.params_from_config(cfg)
    return params


def run_sil(scenario, controller: str | Model, cfg, precision: str = "f64",
            duration: float | None = None, mode: str = "run", progress=None,
            pairs: bool = True, csv_path=None, passes: int = 1, schedule=sim.SCHEDULE,
            params: dict[str, dict] | None = None):
    """(trace, facts) of the scenario with the controller's generated C in the loop;
    `pairs`: the sides stepped as pairs (`harness.pair_units`; the same bits);
    `csv_path`: the executable writes trace.csv there too (`run.run`); `passes`: runs of
    the scenario, the fastest one's loop time reported (`run.run`); `schedule`:
    `simulate.SCHEDULE` or `FAULT_SCHEDULE`; `params`: instance -> parameters in place
    of the configuration's (a fault case's injectors)."""
    model = registry.get(controller) if isinstance(controller, str) else controller
    ts = cfg.controller.sample_time
    n_steps = int(round((duration if duration is not None else scenario.duration) / ts))
    params = dict(instance_params(model, cfg, scenario, schedule), **(params or {}))
    plan = harness.plan(model, precision, params, pairs=pairs, schedule=schedule)
    built = sil_build.build(plan, cfg, progress=progress)
    if progress:
        progress(f"{'reusing' if built.reused else 'built'} {built.exe} "
                 f"({n_steps} samples of {ts:g} s, mode {mode})")
    trace, timing = sil_run.run(built.exe, plan, params, n_steps, ts, mode, csv_path, passes)
    facts = dict(timing, scenario=scenario.name, controller=model.name, precision=precision,
                 pairs=[u.label for u in plan.units if u.pair], executable=str(built.exe),
                 build_key=built.key[:16], build_reused=built.reused, compiler=built.compiler,
                 flags=list(built.flags))
    return trace, facts
