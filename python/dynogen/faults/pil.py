"""A subset of the fault campaign with the supervisor on the targets (processor in the loop).

For each fault of `PIL_FAULTS`, injected at `PIL_TIME` in the DLC, the Python loop of
`scenarios.simulate.FAULT_SCHEDULE` records what the left supervisor receives every
sample from reset (the loop computes the bits of the SIL executable, tests/test_faults.py).
Those input sequences, one per fault, are played through the generated supervisor on
each target by `dynogen pil`'s harness (`verify.pil.run_pil`: the firmware's control
interrupt steps it, every output and state element compared with the Python reference
of the same precision), and the fault word it returns gives the detection latency,
held against the SIL campaign's for the same case: f64 on the Cortex-M7, f32 (the M4F's
single-precision FPU) on the Cortex-M4F.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import registry
from ..controller import ControllerRunner, supervisor
from ..scenarios import simulate as sim
from ..scenarios.definitions import build_scenario
from ..verify.vectors import VectorSet
from . import campaign, catalogue

PIL_SCENARIO = "dlc"
PIL_TIME = 1.0            # s: early, so the recorded sequences stay short (3000 samples)
PIL_FAULTS = ("encoder-nan", "encoder-glitch", "reference-stale", "reference-jump",
              "fx-max-nan", "dyno-torque-loss", "enable-toggling", "lost-sample",
              "lost-samples", "dm-step-up")
TARGETS = (("cortex-m7", "f64"), ("cortex-m4f", "f32"))
INSTANCE = f"sup_{catalogue.SIDE}"


def supervisor_inputs(cfg, fault: catalogue.Fault, controller: str = "snpi-rbf"):
    """(rows of the supervisor's inputs from reset, the trace, k0) of one case."""
    ts = cfg.controller.sample_time
    k0 = int(round(PIL_TIME / ts))
    rows: list[list[float]] = []
    names = [s.name for s in supervisor.INPUTS]

    def make_plant(inst, model, params):
        runner = sim.ModelRunner(model, params)
        if inst == INSTANCE:
            step = runner.step

            def recording(**signals):
                rows.append([float(signals[n]) for n in names])
                return step(**signals)
            runner.step = recording
        return runner

    trace = sim.simulate(build_scenario(PIL_SCENARIO, cfg), cfg,
                         lambda side: ControllerRunner(controller, cfg),
                         duration=PIL_TIME + catalogue.OBSERVE, make_plant=make_plant,
                         schedule=sim.FAULT_SCHEDULE, params=fault.inject(cfg, k0, ts))
    return np.array(rows), trace, k0


def run_subset(cfg, out_dir: Path, controller: str = "snpi-rbf", progress=None,
               faults: tuple[str, ...] = PIL_FAULTS, targets=TARGETS) -> dict:
    """The PIL section of faults.json: per target, equivalence and per case the latency
    on the target against the loop's."""
    from ..verify.pil import read_firmware_results, run_pil
    ts = cfg.controller.sample_time
    model = registry.get("supervisor")
    faults = [catalogue.by_key(k) for k in faults]
    sequences, data, loop_latency, k0 = [], [], {}, 0
    for fault in faults:
        rows, trace, k0 = supervisor_inputs(cfg, fault, controller)
        sequences.append((fault.key, len(rows)))
        data.append(rows)
        loop_latency[fault.key] = campaign.first_after(trace[f"fault_{catalogue.SIDE}"],
                                                       fault.expected, k0, ts)
        if progress:
            progress(f"recorded the supervisor's inputs of {fault.key} ({len(rows)} samples)")
    vectors = VectorSet(tuple(s.name for s in supervisor.INPUTS), np.vstack(data), sequences)
    params = model.params_from_config(cfg)
    out = {"scenario": PIL_SCENARIO, "t_inject_s": PIL_TIME, "side": catalogue.SIDE,
           "targets": {}}
    for target, precision in targets:
        folder = Path(out_dir) / f"pil-{target}"
        report = run_pil(target, precision, vectors, folder, cfg, model=model)
        got = read_firmware_results(folder / "results.dgr", model, params)
        word = got.outputs["status"]
        starts = vectors.starts()
        cases = []
        for fault, start, (_label, n) in zip(faults, starts, sequences):
            lat = campaign.first_after(word[start:start + n], fault.expected, k0, ts)
            cases.append({"fault": fault.key, "latency_s": lat,
                          "loop_latency_s": loop_latency[fault.key],
                          "same_as_loop": lat == loop_latency[fault.key]})
        out["targets"][target] = {
            "precision": precision, "equivalent": bool(report.get("equivalent")),
            "steps": vectors.n_steps,
            "instructions_per_step": report.get("instructions_per_step"), "cases": cases,
            "same_results": bool(report.get("equivalent")) and all(c["same_as_loop"] for c in cases),
        }
        if progress:
            progress(f"PIL {target} ({precision}): equivalent {report.get('equivalent')}, "
                     f"{sum(c['same_as_loop'] for c in cases)} of {len(cases)} latencies as in the loop")
    return out


def markdown(pil: dict) -> str:
    lines = ["", f"PIL subset ({pil['scenario']}, injected at {pil['t_inject_s']:g} s, side "
             f"{pil['side']}): the supervisor's inputs of the loop played through its generated "
             "step on each target.", "",
             "| fault | " + " | ".join(f"{t} ({v['precision']})" for t, v in pil["targets"].items())
             + " | loop |", "|---|" + "---|" * (len(pil["targets"]) + 1)]
    keys = [c["fault"] for c in next(iter(pil["targets"].values()))["cases"]]
    for i, key in enumerate(keys):
        cells = []
        for v in pil["targets"].values():
            lat = v["cases"][i]["latency_s"]
            cells.append("–" if lat is None else f"{1e3 * lat:.3g} ms")
        loop = next(iter(pil["targets"].values()))["cases"][i]["loop_latency_s"]
        lines.append(f"| {key} | " + " | ".join(cells) + f" | {'–' if loop is None else f'{1e3 * loop:.3g} ms'} |")
    for t, v in pil["targets"].items():
        lines.append(f"\n{t}: every output and state element "
                     f"{'bit-identical to' if v['equivalent'] else 'DIFFERENT from'} the Python "
                     f"reference over {v['steps']} steps; same latencies as the loop: "
                     f"{'yes' if v['same_results'] else 'NO'}.")
    return "\n".join(lines) + "\n"
