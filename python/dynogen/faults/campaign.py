"""The fault campaign: every fault of the catalogue at every injection time of every
scenario, in the SIL loop of `scenarios.simulate.FAULT_SCHEDULE`, measured from the trace.

One SIL executable per scenario (the schedule's parameters are the scenario's; the
injectors' are the case's, in the parameter file), run once per case from reset to
OBSERVE after the injection, and once with no fault (the supervisor must not trip).
A case's figures, on the faulted side:
  detected      one of the fault's expected bits is in the fault word after k0;
  latency       from k0 to the first sample with that bit;
  bits          every bit of the fault word at the end;
  safe_after    from k0 to the first sample the dyno free-wheels (trips only);
  peaks         |T_dyno|, |omega_dyno - omega_ref| and |T_shaft| from k0 until safe,
                or to the end of the observation for a warning;
  passed        detected within latency_max, peak shaft torque <= its rating, peak dyno
                torque <= its limit, and after a trip the dyno safe within ramp_time of
                the first trip bit (plus one sample).
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .. import registry
from ..controller import supervisor
from ..scenarios import simulate as sim
from ..scenarios.definitions import build_scenario
from ..sil import build as sil_build
from ..sil import harness, loop
from ..sil import run as sil_run
from . import catalogue

BITS = {name: value for _l, name, value, _t, _d in supervisor.FAULTS}
TRIPS = {name for _l, name, _v, trips, _d in supervisor.FAULTS if trips}


@dataclass
class Prepared:
    """A scenario's executable, plan and parameters, built once for its cases."""
    scenario: object
    plan: object
    exe: object
    params: dict


def names_of(word: int) -> list[str]:
    return [name for name, value in BITS.items() if word & value]


def prepare(scenario_name: str, controller, precision: str, cfg, progress=None) -> Prepared:
    scenario = build_scenario(scenario_name, cfg)
    params = loop.instance_params(controller, cfg, scenario, sim.FAULT_SCHEDULE)
    plan = harness.plan(controller, precision, params, schedule=sim.FAULT_SCHEDULE)
    built = sil_build.build(plan, cfg, progress=progress)
    return Prepared(scenario, plan, built.exe, params)


def run_case(prep: Prepared, overrides: dict, t_inject: float, cfg):
    ts = cfg.controller.sample_time
    n_steps = int(round((t_inject + catalogue.OBSERVE) / ts))
    trace, _timing = sil_run.run(prep.exe, prep.plan, dict(prep.params, **overrides), n_steps, ts)
    return trace


def first_after(word: np.ndarray, bits, k0: int, ts: float) -> float | None:
    """Seconds from sample k0 to the first sample whose fault word holds one of `bits`
    (names), or None."""
    mask = sum(BITS[b] for b in bits)
    hit = np.nonzero((word[k0:].astype(np.int64) & mask) != 0)[0] if mask else ()
    return float(hit[0] * ts) if len(hit) else None


def measure(trace, fault: catalogue.Fault | None, k0: int, cfg) -> dict:
    """The case's figures (module docstring) from its trace; k0: the injection sample."""
    s, ts = catalogue.SIDE, cfg.controller.sample_time
    word = trace[f"fault_{s}"].astype(np.int64)
    before = int(np.bitwise_or.reduce(word[:k0])) if k0 > 0 else 0
    expected = () if fault is None else fault.expected
    latency = first_after(word, expected, k0, ts)
    trip_latency = first_after(word, TRIPS, k0, ts)
    safe = np.nonzero(trace[f"safe_{s}"][k0:] > 0.5)[0]
    end = k0 + int(safe[0]) + 1 if safe.size else len(word)
    window = slice(k0, end)
    speed_error = np.abs(trace[f"omega_dyno_{s}"][window] - trace[f"omega_ref_{s}"][window])
    out = {
        "detected": latency is not None if expected else None,
        "latency_s": latency,
        "bits": names_of(int(word[-1])),
        "bits_before_injection": names_of(before),
        "tripped": trip_latency is not None,
        "trip_latency_s": trip_latency,
        "safe_after_s": float(safe[0] * ts) if safe.size else None,
        "peak_dyno_torque": float(np.max(np.abs(trace[f"T_dyno_{s}"][window]))),
        "peak_speed_error": float(np.max(speed_error)),
        "peak_shaft_torque": float(np.max(np.abs(trace[f"T_shaft_{s}"][window]))),
    }
    return out


def judge(fig: dict, fault: catalogue.Fault, cfg) -> tuple[bool, list[str]]:
    """(passed, the criteria missed) of a case."""
    sv, ts = cfg.supervisor, cfg.controller.sample_time
    missed = []
    if fig["bits_before_injection"]:
        missed.append(f"tripped before the injection: {fig['bits_before_injection']}")
    if fault.expected:
        limit = fault.latency_max(cfg)
        if not fig["detected"]:
            missed.append(f"not detected (expected {'/'.join(fault.expected)})")
        elif fig["latency_s"] > limit + 1e-12:
            missed.append(f"latency {_ms(fig['latency_s'])} above {_ms(limit)}")
        bound = fault.speed_error_max(cfg) if fault.speed_error_max else None
        if bound is not None and fig["peak_speed_error"] > bound:
            missed.append(f"speed error {fig['peak_speed_error']:.3g} rad/s above {bound:g}")
        if fig["tripped"]:
            if fig["safe_after_s"] is None:
                missed.append("never safe after the trip")
            elif fig["safe_after_s"] - fig["trip_latency_s"] > sv.ramp_time + ts + 1e-12:
                missed.append(f"safe {_ms(fig['safe_after_s'] - fig['trip_latency_s'])} after "
                              f"the trip, above ramp_time {_ms(sv.ramp_time)}")
    else:
        if fig["tripped"] or fig["bits"]:
            missed.append(f"false trip: {fig['bits']}")
        if fig["peak_speed_error"] > sv.encoder_step_max:
            missed.append(f"speed error {fig['peak_speed_error']:.3g} rad/s")
    if fig["peak_shaft_torque"] > sv.shaft_torque_rating:
        missed.append(f"shaft torque {fig['peak_shaft_torque']:.4g} N*m above its rating "
                      f"{sv.shaft_torque_rating:g}")
    if fig["peak_dyno_torque"] > cfg.bench.dyno_torque_max:
        missed.append(f"dyno torque {fig['peak_dyno_torque']:.4g} N*m above its limit")
    return not missed, missed


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:.3g} ms"


def cases(scenarios, faults=catalogue.FAULTS + catalogue.TOLERATED):
    """(scenario, fault, t_inject) of the campaign, in a fixed order."""
    return [(sc, f, t) for sc in scenarios for f in faults for t in catalogue.TIMES[sc]]


def run_campaign(cfg, controller="snpi-rbf", precision="f64", scenarios=tuple(catalogue.TIMES),
                 workers: int = 2, progress=None) -> dict:
    """Every case; the dict faults.json holds."""
    model = registry.get(controller) if isinstance(controller, str) else controller
    ts = cfg.controller.sample_time
    prepared = {sc: prepare(sc, model, precision, cfg, progress) for sc in scenarios}
    todo = cases(scenarios)

    def one(item):
        sc, fault, t = item
        k0 = int(round(t / ts))
        trace = run_case(prepared[sc], fault.inject(cfg, k0, ts), t, cfg)
        return sc, fault, t, measure(trace, fault, k0, cfg)

    nominal = {}
    for sc in scenarios:
        prep = prepared[sc]
        trace = run_case(prep, {}, prep.scenario.duration - catalogue.OBSERVE, cfg)
        fig = measure(trace, None, 0, cfg)
        nominal[sc] = {"duration_s": trace.n * ts, "bits": fig["bits"], "tripped": fig["tripped"],
                       "passed": not fig["bits"]}
    results, done = [], 0
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for sc, fault, t, fig in pool.map(one, todo):
            passed, missed = judge(fig, fault, cfg)
            results.append({"fault": fault.key, "what": fault.what, "scenario": sc,
                            "side": catalogue.SIDE, "t_inject_s": t,
                            "expected": list(fault.expected),
                            "latency_max_s": fault.latency_max(cfg) if fault.expected else None,
                            "criterion": fault.criterion, **fig, "passed": passed,
                            "missed": missed, "required": bool(fault.expected)})
            done += 1
            if progress and (done % 20 == 0 or done == len(todo)):
                progress(f"{done} of {len(todo)} cases")
    required = [r for r in results if r["required"]]
    tolerated = [r for r in results if not r["required"]]
    return {
        "controller": model.name, "precision": precision, "side": catalogue.SIDE,
        "observe_s": catalogue.OBSERVE,
        "criteria": {"shaft_torque_rating": cfg.supervisor.shaft_torque_rating,
                     "dyno_torque_max": cfg.bench.dyno_torque_max,
                     "ramp_time": cfg.supervisor.ramp_time},
        "nominal": nominal,
        "cases": required, "tolerated": tolerated,
        "summary": {"cases": len(required), "detected": sum(bool(r["detected"]) for r in required),
                    "passed": sum(r["passed"] for r in required),
                    "tolerated_passed": sum(r["passed"] for r in tolerated),
                    "tolerated": len(tolerated),
                    "nominal_passed": all(v["passed"] for v in nominal.values())},
    }


def summary_rows(result: dict) -> list[dict]:
    """One row per fault over its scenarios and times (the README table)."""
    rows = []
    for kind in ("cases", "tolerated"):
        by_fault: dict[str, list[dict]] = {}
        for r in result[kind]:
            by_fault.setdefault(r["fault"], []).append(r)
        for key, rs in by_fault.items():
            lat = [r["latency_s"] for r in rs if r["latency_s"] is not None]
            rows.append({
                "fault": key, "what": rs[0]["what"], "runs": len(rs),
                "detected": sum(bool(r["detected"]) for r in rs) if rs[0]["required"] else None,
                "latency_min_s": min(lat) if lat else None, "latency_max_s": max(lat) if lat else None,
                "peak_dyno_torque": max(r["peak_dyno_torque"] for r in rs),
                "peak_speed_error": max(r["peak_speed_error"] for r in rs),
                "peak_shaft_torque": max(r["peak_shaft_torque"] for r in rs),
                "bits": sorted({b for r in rs for b in r["bits"]}),
                "criterion": rs[0]["criterion"], "passed": all(r["passed"] for r in rs),
            })
    return rows


def markdown(result: dict) -> str:
    """faults.md: the per-fault table, then every missed criterion."""
    lines = [f"Fault campaign: {result['controller']} ({result['precision']}), side "
             f"{result['side']}, {result['summary']['cases']} cases "
             f"({result['summary']['detected']} detected, {result['summary']['passed']} passed); "
             f"tolerated {result['summary']['tolerated_passed']} of {result['summary']['tolerated']}; "
             f"no fault: {'no trip' if result['summary']['nominal_passed'] else 'TRIPPED'}.", "",
             "| fault | runs | detected | latency | peak dyno torque | peak speed error | "
             "peak shaft torque | criterion | pass |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in summary_rows(result):
        lat = "–" if r["latency_min_s"] is None else (
            f"{1e3 * r['latency_min_s']:.3g}–{1e3 * r['latency_max_s']:.3g} ms")
        det = "n/a" if r["detected"] is None else f"{r['detected']}/{r['runs']}"
        lines.append(f"| {r['what']} | {r['runs']} | {det} | {lat} | {r['peak_dyno_torque']:.1f} N·m"
                     f" | {r['peak_speed_error']:.2f} rad/s | {r['peak_shaft_torque']:.1f} N·m | "
                     f"{r['criterion']} | {'yes' if r['passed'] else 'NO'} |")
    missed = [r for kind in ("cases", "tolerated") for r in result[kind] if not r["passed"]]
    if missed:
        lines += ["", "Missed criteria:", ""]
        lines += [f"- {r['fault']} {r['scenario']} t={r['t_inject_s']:g} s: {'; '.join(r['missed'])}"
                  for r in missed]
    return "\n".join(lines) + "\n"

