"""Figures of merit from a trace (Section V; the targets of the paper's results).

- max lateral deviation |y - y_ref(x)| of the vehicle from the path;
- dyno speed-tracking error: bench DM speed against the DVRRT model's DM speed (the
  reference), max and RMS, in % of the largest reference speed;
- load error: the shaft torque on the bench (what the torque sensor reads, i.e. the
  load on the DM) against the theoretical load (22) and against the DVRRT model's own
  DM load (J1/G^2 + J2) domega + Fx R_w / G: RMS and max (N*m), and the ripple:
  peak-to-peak of the shaft torque about its 20 ms moving mean (0.5 to 99.5 % range);
- mechanical work of each DM: integral of shaft torque x DM speed on the bench against
  the integral of the theoretical load x model DM speed (kWh, difference in %).

The paper's targets (`TARGETS`) are checked per scenario by `targets_met`, the one
target policy of the project (metrics.json, `dynogen verify`, README): on split-mu the
load target applies to the load against the model's own DM load, on the drive cycle the
speed target to the error after the first launch, and the 0.25 m lateral deviation is
reported but not gated on split-mu.
"""
from __future__ import annotations

import math

import numpy as np

from .simulate import SIDES, Trace

J_PER_KWH = 3.6e6
RIPPLE_WINDOW = 0.020  # s

TARGETS = {
    "max_lateral_deviation_m": 0.25,
    "speed_error_max_pct": 1.0,
    "load_error_rms_nm": 1.5,
    "work_error_pct": 2.5,
}


#: metric figure checked against each target key, per scenario (the scenario tests,
#: tests/test_scenario_*.py, check the same figures): on split-mu the load target applies to the
#: load against the model's own DM load (a sliding wheel); on the drive cycle the speed
#: target applies after the first launch (README: the first launch runs with Table III's
#: initial Kp = 5 and misses 1 %, with the Python reference too)
TARGET_FIGURES = {
    "dlc": {},
    "split-mu": {"load_error_rms_nm": "load_error_vs_model_rms_nm"},
    "drive-cycle": {"speed_error_max_pct": "speed_error_max_pct_after_first_launch"},
}
#: why a target is checked on another figure than its own
FIGURE_REASONS = {
    "load_error_vs_model_rms_nm": "a sliding wheel: (22) assumes no sliding, the model's own DM "
                                  "load is the theoretical load (tests/test_scenario_split_mu.py)",
    "speed_error_max_pct_after_first_launch": "the first launch runs with Table III's initial "
                                              "Kp = 5 and misses 1 % with the Python reference too "
                                              "(README, tests/test_scenario_drive_cycle.py)",
}
#: targets reported but not gated, with the reason
UNGATED = {
    "split-mu": {"max_lateral_deviation_m":
                 "not a target of the split-mu test condition (tests/test_scenario_split_mu.py); "
                 "the f64 reference misses it the same way"},
}
#: end of the drive cycle's first launch (s)
FIRST_LAUNCH_END = 30.0


def speed_error_after(trace, t_start: float) -> float:
    """Max dyno speed error after t_start in % of the largest reference (both sides),
    as tests/test_scenario_drive_cycle.py computes it; NaN when the trace is shorter."""
    later = trace["t"] > t_start
    if not np.any(later):
        return float("nan")
    worst = 0.0
    for side in ("l", "r"):
        ref = trace[f"omega_ref_{side}"]
        err = np.abs(trace[f"omega_dm_{side}"] - ref)
        worst = max(worst, 100.0 * float(np.max(err[later])) / float(np.max(np.abs(ref))))
    return worst


def targets_met(scenario: str, metrics: dict) -> dict:
    """The paper's targets against the scenario's figures (split-mu: load vs model)."""
    out = {}
    for key, limit in TARGETS.items():
        figure = TARGET_FIGURES.get(scenario, {}).get(key, key)
        value = float(metrics[figure])
        if not np.isfinite(value) and figure != key:      # window shorter than the first launch
            figure, value = key, float(metrics[key])
        ungated = UNGATED.get(scenario, {}).get(key)
        note = ungated
        if figure != key:
            note = (f"checked on {figure}: {FIGURE_REASONS.get(figure, '')}; {key} itself "
                    f"{float(metrics[key]):.3g}")
        out[key] = {"figure": figure, "value": value, "target": limit,
                    "met": bool(np.isfinite(value) and value <= limit),
                    "gated": ungated is None, **({"note": note} if note else {})}
    return out


def gated_targets_met(targets: dict) -> bool:
    return all(t["met"] for t in targets.values() if t["gated"])



def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1 or len(x) < n:
        return x.copy()
    kernel = np.ones(n) / n
    pad = n // 2
    padded = np.concatenate([np.full(pad, x[0]), x, np.full(n - 1 - pad, x[-1])])
    return np.convolve(padded, kernel, mode="valid")


def _work_kwh(torque: np.ndarray, speed: np.ndarray, dt: float) -> float:
    return float(np.sum(torque * speed) * dt / J_PER_KWH)


def side_metrics(trace: Trace, side: str, dt: float, settle: float = 0.5) -> dict:
    """Metrics of one side; the first `settle` seconds (start-up transient) are excluded,
    unless the run is not longer than that: then every sample counts."""
    keep = trace["t"] >= settle
    if not keep.any():
        keep = np.ones_like(keep)
    ref = trace[f"omega_ref_{side}"][keep]
    dm = trace[f"omega_dm_{side}"][keep]
    shaft = trace[f"T_shaft_{side}"][keep]
    theory = trace[f"T_theory_{side}"][keep]
    model = trace[f"T_model_{side}"][keep]
    scale = max(float(np.max(np.abs(ref))), 1e-9)
    err = dm - ref
    load_err = shaft - theory
    model_err = shaft - model
    n_win = max(1, int(round(RIPPLE_WINDOW / dt)))
    ripple = shaft - _moving_mean(shaft, n_win)
    w_bench = _work_kwh(shaft, dm, dt)
    w_theory = _work_kwh(theory, ref, dt)
    w_model = _work_kwh(model, ref, dt)
    status = trace[f"status_{side}"][keep].astype(np.int64)
    return {
        "speed_error_max_pct": 100.0 * float(np.max(np.abs(err))) / scale,
        "speed_error_rms_pct": 100.0 * float(np.sqrt(np.mean(err ** 2))) / scale,
        "speed_error_max_rad_s": float(np.max(np.abs(err))),
        "load_error_rms_nm": float(np.sqrt(np.mean(load_err ** 2))),
        "load_error_max_nm": float(np.max(np.abs(load_err))),
        "load_error_vs_model_rms_nm": float(np.sqrt(np.mean(model_err ** 2))),
        "load_error_vs_model_max_nm": float(np.max(np.abs(model_err))),
        "load_ripple_pp_nm": float(np.percentile(ripple, 99.5) - np.percentile(ripple, 0.5)),
        "work_bench_kwh": w_bench,
        "work_theory_kwh": w_theory,
        "work_model_kwh": w_model,
        "work_error_pct": 100.0 * abs(w_bench - w_theory) / max(abs(w_theory), 1e-12),
        "work_error_vs_model_pct": 100.0 * abs(w_bench - w_model) / max(abs(w_model), 1e-12),
        "adhesion_limited_share": float(np.mean((status & 4) != 0)),
        "tuning_locked_share": float(np.mean((status & 1) != 0)),
        "kp_final": float(trace[f"kp_{side}"][-1]),
        "ki_final": float(trace[f"ki_{side}"][-1]),
    }


def compute_metrics(trace: Trace, dt: float, scenario: str | None = None) -> dict:
    """Figures of the whole trace; `targets` per the scenario's policy (`targets_met`)."""
    lateral = np.abs(trace["y"] - trace["y_ref"])
    sides = {side: side_metrics(trace, side, dt) for side in SIDES}
    worst = {key: max(sides[s][key] for s in SIDES)
             for key in ("speed_error_max_pct", "speed_error_rms_pct", "load_error_rms_nm",
                         "load_error_max_nm", "load_ripple_pp_nm", "work_error_pct",
                         "load_error_vs_model_rms_nm", "work_error_vs_model_pct")}
    summary = {"max_lateral_deviation_m": float(np.max(lateral)), **worst}
    summary["speed_error_max_pct_after_first_launch"] = speed_error_after(trace, FIRST_LAUNCH_END)
    summary["targets"] = targets_met(scenario or "", summary)
    summary["sides"] = sides
    summary["duration_s"] = float(trace["t"][-1])
    summary["finite"] = bool(all(np.all(np.isfinite(trace[c])) for c in trace))
    return summary


def comparison_table(results: dict[str, dict]) -> str:
    """Markdown table of the key figures, one column per controller."""
    rows = (("max lateral deviation (m)", "max_lateral_deviation_m"),
            ("dyno speed error max (%)", "speed_error_max_pct"),
            ("dyno speed error RMS (%)", "speed_error_rms_pct"),
            ("load error RMS vs (22) (N*m)", "load_error_rms_nm"),
            ("load error max vs (22) (N*m)", "load_error_max_nm"),
            ("load error RMS vs model (N*m)", "load_error_vs_model_rms_nm"),
            ("load ripple p-p (N*m)", "load_ripple_pp_nm"),
            ("mechanical work vs (22) (%)", "work_error_pct"))
    names = list(results)
    lines = ["| figure | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label, key in rows:
        cells = []
        for name in names:
            value = results[name][key]
            cells.append("n/a" if value is None or not math.isfinite(value) else f"{value:.3g}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compare_controllers_text(scenario: str, results: dict[str, dict]) -> str:
    """Heading, the comparison table and the paper's targets for the first controller."""
    lines = [f"## {scenario}", "", comparison_table(results)]
    first = next(iter(results))
    lines.append(f"Targets ({first}): " + "; ".join(
        f"{v['figure']} {v['value']:.3g} <= {v['target']:g} "
        f"{'met' if v['met'] else 'NOT met'}{'' if v['gated'] else ' (not gated)'}"
        for v in results[first]["targets"].values()))
    return "\n".join(lines) + "\n"
