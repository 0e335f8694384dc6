"""`dynogen sil`: the whole HIL loop as one C executable (software in the loop)."""
from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

from .. import mdf, registry
from ..scenarios.definitions import SCENARIOS, build_scenario
from . import configuration
from .output import check_output, staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "sil", help="run a scenario with the generated C of every model in one executable",
        description="Software in the loop: the generated C of the plant models (vcu, drive "
                    "motors, dvrrt, bench sides) and of the speed controller (one instance per "
                    "side), stepped by a fixed-step scheduler in C generated from the schedule "
                    "of `dynogen simulate`, compiled into one executable (cached under "
                    "build/sil/). Writes trace.csv, metrics.json and the figures as `dynogen "
                    "simulate` does (in f64 the trace is bit for bit the same) and sil.json "
                    "(steps, simulated and loop wall seconds, realtime_factor).")
    p.add_argument("--scenario", required=True, choices=SCENARIOS, help="test condition")
    controllers = tuple(m.name for m in registry.speed_controllers())
    p.add_argument("--controller", default=registry.DEFAULT, choices=controllers,
                   help=f"dyno speed controller (default: {registry.DEFAULT})")
    p.add_argument("--precision", default="f64", choices=("f64", "f32"),
                   help="the controller's precision; f32: converted at its boundary, the "
                        "plant stays f64 (default: f64)")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML, only what differs from the shipped "
                        "bench.toml (default: the shipped bench.toml)")
    configuration.add_set_argument(p)
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default: the scenario's full length)")
    p.add_argument("--realtime", action="store_true",
                   help="pace the loop at the control rate (absolute deadlines on "
                        "CLOCK_MONOTONIC); sil.json reports step times and overruns")
    p.add_argument("--profile", action="store_true",
                   help="also time each step, an instance or a pair (sil.json ns_per_step_of)")
    p.add_argument("--no-pairs", action="store_true",
                   help="step the two sides one by one instead of as vector pairs (the same "
                        "bits, slower; for comparison)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    mdf.add_format_argument(p)
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    p.set_defaults(run=run)


def _plotter(conn) -> None:
    """The figures' process: imports matplotlib while the loop runs, then draws the
    rows it is sent (the trace's `envelope`, columns in COLUMNS order) with `plot_trace`."""
    from ..scenarios.plots import plot_trace
    from ..scenarios.simulate import COLUMNS, Trace
    job = conn.recv()
    if job is None:
        return
    rows, folder, title = job
    plot_trace(Trace({c: np.ascontiguousarray(rows[:, i]) for i, c in enumerate(COLUMNS)}),
               Path(folder), title)


#: bins of the figures' envelope: more than one per pixel column of the plots (9-inch figures at 110 dpi)
FIGURE_BINS = 1000


def envelope(rows, bins: int = FIGURE_BINS):
    """The rows a figure of the trace can show: in each of `bins` equal runs of samples the
    first row and, per column, the rows of its minimum and maximum, plus the last row, in
    order. Lines drawn through them cover the same pixels as through every sample (the
    figures of `simulate` drawn from a tenth to a half of the rows, far faster)."""
    n = rows.shape[0]
    width = n // bins
    if width < 4:
        return rows
    m = rows[:bins * width].reshape(bins, width, rows.shape[1])
    starts = (np.arange(bins) * width)[:, None]
    keep = np.zeros(n, dtype=bool)
    with np.errstate(invalid="ignore"):
        keep[(np.nanargmin(np.where(np.isnan(m), np.inf, m), axis=1) + starts).ravel()] = True
        keep[(np.nanargmax(np.where(np.isnan(m), -np.inf, m), axis=1) + starts).ravel()] = True
    keep[starts.ravel()] = True
    keep[bins * width:] = True
    keep[n - 1] = True
    keep |= np.isnan(rows).any(axis=1)          # gaps stay gaps
    return rows[keep]


class _Figures:
    """`plot_trace` in a second process started before the run, so drawing the figures
    overlaps writing trace.csv (and importing matplotlib overlaps the run)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_plotter, args=(child,), daemon=True)
        self._proc.start()

    def draw(self, trace, folder: Path, title: str) -> None:
        from ..scenarios.simulate import COLUMNS
        rows = envelope(np.column_stack([trace[c] for c in COLUMNS]))
        self._conn.send((rows, str(folder), title))

    def wait(self) -> None:
        self._proc.join()
        if self._proc.exitcode != 0:
            raise OSError(f"the figures could not be drawn (exit {self._proc.exitcode})")

    def cancel(self) -> None:
        if self._proc.is_alive():
            try:
                self._conn.send(None)
            except OSError:
                pass
            self._proc.join(5.0)
            if self._proc.is_alive():
                self._proc.terminate()


def run(args: argparse.Namespace) -> int:
    def err(msg: str) -> None:
        print(f"dynogen sil: {msg}", file=sys.stderr)

    if args.duration is not None and not args.duration > 0.0:
        err(f"--duration {args.duration} must be positive")
        return 2
    if args.realtime and args.profile:
        err("--realtime and --profile exclude each other")
        return 2
    model = registry.get(args.controller)
    if args.precision not in model.precisions:
        err(f"{model.name} is not generated in {args.precision}")
        return 2
    missing = mdf.check_format(args.format)
    if missing:
        err(f"--format {args.format}: {missing}")
        return 1
    cfg = configuration.load(args)
    args.config_record = configuration.record(cfg, args)
    check_output(args.out)             # an unwritable --out is refused before the run
    scenario = build_scenario(args.scenario, cfg)
    mode = "realtime" if args.realtime else ("profile" if args.profile else "run")

    def progress(msg: str) -> None:
        print(f"  {msg}", file=sys.stderr, flush=True)

    started = time.perf_counter()
    figures = None if args.no_plots else _Figures()
    try:
        return _run(args, model, cfg, scenario, mode, progress, err, started, figures)
    finally:
        if figures is not None:
            figures.cancel()


def _run(args, model, cfg, scenario, mode, progress, err, started, figures) -> int:
    from ..scenarios.metrics import compare_controllers_text
    from ..sil.build import BuildError
    from ..sil.harness import PlanError
    from ..sil.loop import run_sil
    from ..sil.run import PASSES, RunError

    print(f"sil: {scenario.name} with {model.name} ({args.precision}) ...", file=sys.stderr,
          flush=True)
    try:
        trace, facts = run_sil(scenario, model, cfg, args.precision, args.duration, mode, progress,
                               pairs=not args.no_pairs, passes=PASSES)
    except PlanError as exc:
        err(f"the schedule cannot be built: {exc}")
        return 1
    except BuildError as exc:
        err(f"build failed: {exc}")
        return 1
    except RunError as exc:
        err(f"the executable failed: {exc}")
        return 1
    exe = Path(facts.pop("executable"))
    try:
        metrics = _write(args, model, scenario, trace, facts, exe, cfg.controller.sample_time,
                         started, figures)
    except RunError as exc:           # nothing written: the staged output is removed
        err(f"the executable failed writing trace.csv: {exc}")
        return 1
    print(compare_controllers_text(scenario.name, {model.name: metrics}))
    print(f"sil: {facts['steps']} samples, {facts['simulated_s']:g} s simulated in "
          f"{facts['loop_wall_s']:.4f} s of loop: realtime_factor {facts['realtime_factor']:.0f}"
          f" ({facts['ns_per_step']:.0f} ns per sample; on the loop's CPU time "
          f"{facts['realtime_factor_cpu']:.0f})")
    if mode == "realtime":
        rt = facts["realtime"]
        print(f"sil: realtime: step max {rt['step_ns_max']} ns, p99 {rt['step_ns_p99']} ns, "
              f"wake-up jitter {rt['jitter_ns']} ns, overruns {rt['overruns']}")
    if mode == "profile":
        print("sil: ns per step: " + ", ".join(f"{k} {v:.0f}" for k, v in
                                                facts["ns_per_step_of"].items()))
    print(f"results written to {args.out}")
    return 0


def _write(args, model, scenario, trace, facts, exe: Path, ts: float, started: float,
           figures) -> dict:
    """The output folder, whole or not at all: the figures (drawn in the second process
    meanwhile), metrics.json, the trace files and sil.json; returns the metrics."""
    from ..scenarios.metrics import compute_metrics
    from ..sil.run import write_csv

    phases = {"to_trace_s": time.perf_counter() - started}
    with staged_output(args.out) as out:
        if figures is not None:
            figures.draw(trace, out, f"{scenario.name}, {model.name}")
        phases["figures_sent_s"] = time.perf_counter() - started
        metrics = compute_metrics(trace, ts, scenario.name)
        metrics.update({"scenario": scenario.name, "controller": model.name})
        if args.precision != "f64":
            metrics["precision"] = args.precision
        if args.format in ("csv", "both"):
            # the executable's writer: the bytes of write_trace_csv in a third of the time
            write_csv(exe, trace, out / "trace.csv")
        if args.format in ("mf4", "both"):
            mdf.write_traces(trace, out, "mf4", model, args.precision,
                             title=f"dynogen sil, {scenario.name}, {model.name} ({args.precision})")
        (out / "metrics.json").write_text(
            json.dumps({**metrics, "config": args.config_record}, indent=2) + "\n")
        phases["csv_written_s"] = time.perf_counter() - started
        if figures is not None:
            figures.wait()
            phases["figures_drawn_s"] = time.perf_counter() - started
        facts["command_phases_s"] = phases
        facts["targets_met"] = all(t["met"] for t in metrics["targets"].values() if t["gated"])
        facts["command_wall_s"] = time.perf_counter() - started
        facts["config_sha256"] = args.config_record["sha256"]
        (out / "sil.json").write_text(json.dumps(facts, indent=2) + "\n")
    return metrics
