"""The whole back-to-back verification of models, as `dynogen verify` runs it.

Takes the configuration and the models (`dynogen.registry.select`); gives a
`Verification`: per model its findings and checks (each check a condition of
`equivalent`). Nothing here names a model: every step reads the `Model`.

Steps, per model:
1. C sources: generated from the configuration into a temporary folder through the
   code generator's Python API (`sources.generate_sources`), or taken from a folder
   (`--c-dir`);
2. the model's vector set (`vectors.generate_vectors`; `quick`: scale 0.25);
3. per precision: the Python reference; the C (gcc -O2) against it, every output and
   state element, every step, by ULP distance (0 required); the compiler matrix (gcc,
   clang x -O0, -O2, -O3: each 0 ULP and the same bytes); the fault-handling check on
   the run (`faults`); decision coverage over the parameter campaign
   (`coverage.campaign`); the sanitizer run (ASan + UBSan, gcc; clang too unless
   quick);
4. f32 against f64: measured per signal (not a pass/fail figure);
5. closed loop, for models of role "speed-controller", per scenario: f64 C in the loop
   against the model's Python reference in the loop, every trace column bit for bit;
   f32 C in the loop: every target the f64 run meets, and a window bit for bit against
   the float32 reference in the loop. Full scenario lengths unless quick. The
   closed-loop runs of all models go to one pool of worker processes (`jobs`). Then
   each scenario in the SIL executable (`closedloop.sil_runs`: the plant models'
   and the controller's generated C in one C loop): f64 bit for bit against the Python
   run, f32 every target the f64 run meets.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import dynogen

from ..model import Model
from . import backtoback, cbuild, closedloop, coverage, faults, sanitize
from .layout import Layout
from .reference import initial_state_row, run_reference
from .sources import Sources, find_sources, generate_sources, model_precisions
from .vectors import generate_vectors

SCENARIO_NAMES = ("dlc", "split-mu", "drive-cycle")
QUICK_SCALE = 0.25


class Progress:
    """Stage messages with elapsed time on stderr."""

    def __init__(self, enabled: bool = True, stream=None, t0: float | None = None):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic() if t0 is None else t0     # monotonic: system-wide on Linux

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"[{time.monotonic() - self.t0:6.1f} s] {message}", file=self.stream, flush=True)


@dataclass
class Verification:
    """Everything `dynogen verify` found (verify.json is `as_dict()`).

    data: run-wide facts and `data["models"][name]`, the findings of each model;
    checks: "<model>: <check>" -> passed."""
    data: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    plots: dict = field(default_factory=dict, repr=False)   # model -> inputs of its figures

    @property
    def equivalent(self) -> bool:
        return bool(self.checks) and all(self.checks.values())

    def model_checks(self, name: str) -> dict:
        head = f"{name}: "
        return {k[len(head):]: v for k, v in self.checks.items() if k.startswith(head)}

    def as_dict(self) -> dict:
        return {"tool": "dynogen verify", "version": dynogen.__version__,
                "equivalent": self.equivalent, "checks": self.checks, **self.data}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _model_by_name(name: str) -> Model:
    from .. import registry
    return registry.get(name)


def _closed_loop_job(kind, model_name, scenario, config_path, sources, precisions, duration,
                     f32_window, show_progress, t0=None):
    """Worker: the C runs ("c") or the Python run ("python") of one model in one scenario.
    Returns None when the model is not in this process's registry (a model registered at
    run time in the parent): the parent then runs the job itself."""
    from .. import registry
    from ..config import load_config

    try:
        model = registry.get(model_name)
    except registry.UnknownModel:
        return kind, model_name, scenario, None
    return kind, model_name, scenario, _run_job(kind, model, scenario, load_config(config_path),
                                                sources, precisions, duration, f32_window,
                                                Progress(show_progress, t0=t0) if show_progress else None)


def _run_job(kind, model, scenario, cfg, sources, precisions, duration, f32_window, progress,
             reduce: bool = True):
    """One closed-loop job; reduced: the traces replaced by digests and plotted columns."""
    if kind == "python":
        run = closedloop.python_run(model, scenario, cfg, duration, progress)
        return closedloop.reduce_run(run) if reduce else run
    b = cbuild.build(model, sources, cbuild.DEFAULT_TOOLCHAIN, precisions, Layout.of(model, cfg=cfg))
    return closedloop.c_runs(model, scenario, cfg, {p: b for p in precisions}, precisions,
                             duration, f32_window, progress, reduce=reduce)


def _open_loop(model: Model, cfg, sources: Sources, precisions, quick: bool, strict_coverage: bool,
               progress: Progress, work_dir: Path) -> tuple[dict, dict, dict]:
    """Steps 2-4 for one model: (findings, checks, figure inputs)."""
    d: dict = {"role": model.role, "c_prefix": model.c_prefix, "precisions": list(precisions)}
    checks: dict = {}
    plots: dict = {}
    timings: dict = {}
    params = model.params_from_config(cfg)
    lay = Layout.of(model, params)
    d["c_files"] = {f.name: _sha(f) for f in sources.model_files(model, precisions)}
    # 2. vectors
    scale = QUICK_SCALE if quick else 1.0
    vectors = generate_vectors(model, cfg, scale=scale)
    d["vectors"] = {"seed": vectors.seed, "scale": scale, "steps": vectors.n_steps,
                    "columns": list(vectors.names),
                    "generator": ("the model's own (Model.vectors)" if model.vectors is not None
                                  else "speed controller (closed-loop-like, boundaries, bad values)"
                                  if model.role == "speed-controller"
                                  else "generic, from the declared input ranges"),
                    "sequences": [{"label": lab, "steps": n} for lab, n in vectors.sequences]}
    # builds
    t0 = time.monotonic()
    progress(f"{model.name}: building the C with cffi ("
             + ", ".join(tc.name for tc in cbuild.MATRIX) + ") and the instrumented C")
    builds = cbuild.build_matrix(model, sources, precisions, lay)
    default = builds[cbuild.DEFAULT_TOOLCHAIN.name]
    instrumented = cbuild.build(model, sources, cbuild.DEFAULT_TOOLCHAIN, precisions, lay,
                                instrument=True)
    timings["builds_s"] = round(time.monotonic() - t0, 1)
    d["build_reused"] = {name: b.reused for name, b in builds.items()}
    # 3. per precision
    d["open_loop"], d["compiler_matrix"], d["fault_handling"] = {}, {}, {}
    d["coverage"], d["sanitizers"] = {}, {}
    references, open_loops = {}, []
    for p in precisions:
        t0 = time.monotonic()
        progress(f"{model.name} {p}: Python reference over {vectors.n_steps} steps")
        references[p] = run_reference(model, vectors, p, params=params)
        ol = backtoback.open_loop(default, vectors, p, references[p])
        open_loops.append(ol)
        d["open_loop"][p] = ol.as_dict()
        checks[f"open_loop_{p}_0_ulp"] = ol.equal
        progress(f"{model.name} {p}: open loop {ol.comparison.summary(limit=3)}")
        d["compiler_matrix"][p] = backtoback.compiler_matrix(builds, vectors, p, references[p],
                                                             progress)
        checks[f"compiler_matrix_{p}_same_bits"] = d["compiler_matrix"][p]["all_equal"]
        fb = faults.fault_behaviour(model, vectors, ol.got, params,
                                    initial_state_row(model, params, p))
        d["fault_handling"][p] = fb
        checks[f"fault_handling_{p}"] = fb["passed"]
        cov = coverage.campaign(instrumented, vectors, p, params, strict_coverage, progress,
                                reference=references[p], cfg=cfg)
        d["coverage"][p] = cov.as_dict()
        checks[f"decision_coverage_{p}"] = cov.passed
        checks[f"open_loop_{p}_parameter_variants_0_ulp"] = cov.runs_equal
        progress(f"{model.name} " + cov.summary())
        d["sanitizers"][p] = {}
        for cc in (("gcc",) if quick else cbuild.COMPILERS):
            progress(f"{model.name} {p}: ASan + UBSan ({cc}) over the vector set")
            san = sanitize.run_sanitized(model, sources, vectors, p, cc, references[p], params,
                                         work_dir=work_dir)
            d["sanitizers"][p][cc] = san
            checks[f"sanitizers_{p}_{cc}_clean"] = san["clean"]
            checks[f"sanitizers_{p}_{cc}_0_ulp"] = san["bit_identical_to_reference"]
        timings[f"open_loop_{p}_s"] = round(time.monotonic() - t0, 1)
        plots[f"openloop_{p}"] = (references[p], ol.got, vectors)
    d["ulp_histogram"] = backtoback.ulp_histogram(open_loops)
    # 4. f32 against f64
    if "f32" in precisions and "f64" in precisions:
        got32 = next(o.got for o in open_loops if o.precision == "f32")
        keep = faults.comparable_steps(model, vectors, params)
        d["f32_vs_f64"] = {"note": f"f32 C against the f64 reference over {int(keep.sum())} of "
                                   f"{vectors.n_steps} steps: valid inputs in both precisions, in "
                                   "sequences whose input-validity pattern is the same in both",
                           "steps": int(keep.sum()),
                           "signals": backtoback.f32_deviation(references["f64"], got32, keep)}
        plots["f32_vs_f64"] = (references["f64"], got32, keep)
    d["fault_behaviour"] = faults.describe(model)
    d["timings"] = timings
    return d, checks, plots


def verify(cfg, models=None, precisions=("f64", "f32"), c_dir: Path | None = None,
           quick: bool = False, config_path: Path | None = None, jobs: int | None = None,
           strict_coverage: bool = False, progress: Progress | None = None,
           scenarios=SCENARIO_NAMES, work_dir: Path | None = None) -> Verification:
    """Run the whole verification of `models` (default: the registry's default model);
    returns the findings (nothing written)."""
    from .. import registry

    if models is None:
        models = (registry.get(registry.DEFAULT),)
    if isinstance(models, Model):
        models = (models,)
    models = tuple(models)
    progress = progress or Progress(False)
    precisions = tuple(precisions)
    result = Verification()
    d = result.data
    t_start = time.monotonic()
    d["config"] = {"file": str(config_path) if config_path else "shipped bench.toml",
                   "sha256": hashlib.sha256(cfg.source_text.encode("utf-8")).hexdigest()}
    d["mode"] = "quick" if quick else "full"
    d["precisions"] = list(precisions)
    d["models"] = {}
    timings: dict = {}

    with tempfile.TemporaryDirectory(prefix="dynogen-verify-", dir=work_dir) as tmp:
        tmp = Path(tmp)
        # 1. sources ---------------------------------------------------------------
        if c_dir is None:
            progress("generating the C of " + ", ".join(m.name for m in models)
                     + " from the reference models (dynogen.codegen)")
            sources = generate_sources(cfg, models, precisions, tmp / "generated")
            origin = "generated for this run by dynogen.codegen"
        else:
            sources = find_sources(c_dir)
            origin = f"--c-dir {c_dir}"
        for m in models:
            try:
                sources.check(m, precisions)
            except Exception as exc:
                raise cbuild.BuildError(str(exc)) from exc
        manifest = sources.generated / "manifest.json"
        d["c_sources"] = {"origin": origin,
                          "hand_written": {f.name: _sha(f) for f in sources.hand_written_files()},
                          "manifest": json.loads(manifest.read_text()) if manifest.is_file() else None}
        d["build"] = cbuild.describe()

        # 2.-4. open loop, per model ------------------------------------------------------
        precs = {}
        for m in models:
            t0 = time.monotonic()
            precs[m.name] = model_precisions(m, precisions)
            md, checks, plots = _open_loop(m, cfg, sources, precs[m.name], quick, strict_coverage,
                                           progress, tmp)
            d["models"][m.name] = md
            result.checks.update({f"{m.name}: {k}": v for k, v in checks.items()})
            result.plots[m.name] = plots
            timings[f"{m.name}_open_loop_s"] = round(time.monotonic() - t0, 1)

        # 5. closed loop, all speed controllers in one pool --------------------------------
        speed = [m for m in models if m.role == "speed-controller"]
        if speed and scenarios:
            t0 = time.monotonic()
            durations = {s: closedloop.scenario_duration(s, cfg, quick) for s in scenarios}
            jobs_list = [(kind, m, sc) for m in speed for sc in scenarios for kind in ("python", "c")]
            # longest first: the Python runs, then by scenario length
            jobs_list.sort(key=lambda j: (j[0] != "python", -durations[j[2]]))
            n_jobs = max(1, jobs if jobs is not None else min(len(jobs_list), os.cpu_count() or 1))
            progress(f"closed loop of {', '.join(m.name for m in speed)}: "
                     f"{', '.join(f'{s} {durations[s]:g} s' for s in scenarios)} "
                     f"({n_jobs} process{'es' if n_jobs > 1 else ''})")
            runs: dict = {}
            todo = []
            if n_jobs > 1:
                import multiprocessing
                ctx = multiprocessing.get_context("spawn")
                with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx) as pool:
                    futures = [(kind, m, sc, pool.submit(
                        _closed_loop_job, kind, m.name, sc, config_path, sources, precs[m.name],
                        durations[sc], closedloop.F32_WINDOW_SECONDS, progress.enabled, progress.t0))
                        for kind, m, sc in jobs_list]
                    for kind, m, sc, f in futures:
                        data = f.result()[3]
                        if data is None:
                            todo.append((kind, m, sc))
                        else:
                            runs[(kind, m.name, sc)] = data
            else:
                todo = jobs_list
            for kind, m, sc in todo:
                runs[(kind, m.name, sc)] = _run_job(kind, m, sc, cfg, sources, precs[m.name],
                                                    durations[sc], closedloop.F32_WINDOW_SECONDS,
                                                    progress if progress.enabled else None)
            for m in speed:
                md = d["models"][m.name]
                md["closed_loop"] = {}
                for name in scenarios:
                    res = closedloop.combine(name, durations[name], runs[("c", m.name, name)],
                                             runs[("python", m.name, name)])
                    if res.f64 and not res.f64["comparison"]["identical"]:
                        # the digests differ: run the pair again, keeping the traces, to
                        # find the first differing sample of each column
                        progress(f"{m.name}: closed loop {name} f64 differs; running it again "
                                 "for the first mismatch")
                        res = closedloop.combine(name, durations[name], *[
                            _run_job(kind, m, name, cfg, sources, precs[m.name], durations[name],
                                     closedloop.F32_WINDOW_SECONDS, None, reduce=False)
                            for kind in ("c", "python")])
                    data = res.as_dict()
                    md["closed_loop"][name] = data
                    result.plots[m.name][f"closedloop_{name}"] = {
                        k: closedloop.plot_columns(v) for k, v in res.traces.items()}
                    key = f"{m.name}: closed_loop_{name}"
                    if "f64" in precs[m.name]:
                        ok = data["f64"]["comparison"]["identical"]
                        result.checks[f"{key}_f64_identical"] = ok
                        progress(f"{m.name}: closed loop {name} f64: "
                                 + ("bit-identical traces" if ok else
                                    f"DIFFERENT, first: {data['f64']['comparison']['first_mismatch']}"))
                    if "f32" in precs[m.name]:
                        result.checks[f"{key}_f32_targets"] = data["f32"]["targets_met"]
                        result.checks[f"{key}_f32_window_identical"] = \
                            data["f32"]["window_vs_float32_reference"]["identical"]
                    sil = closedloop.sil_findings(name, closedloop.sil_runs(
                        m, name, cfg, precs[m.name], durations[name],
                        progress if progress.enabled else None), runs[("python", m.name, name)])
                    data["sil"] = sil
                    if "f64" in sil:
                        ok = sil["f64"]["comparison"]["identical"]
                        result.checks[f"{key}_sil_f64_identical"] = ok
                        progress(f"{m.name}: {name} in the SIL executable, f64: "
                                 + ("bit-identical to the Python run" if ok else
                                    f"DIFFERENT columns {sil['f64']['comparison']['mismatching_columns']}"))
                    if "f32" in sil:
                        result.checks[f"{key}_sil_f32_targets"] = sil["f32"]["targets_met"]
                    del res, data
            runs.clear()
            timings["closed_loop_s"] = round(time.monotonic() - t0, 1)
    timings["total_s"] = round(time.monotonic() - t_start, 1)
    d["timings"] = timings
    return result
