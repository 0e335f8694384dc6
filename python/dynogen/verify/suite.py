"""The whole back-to-back verification of one configuration, as `dynogen verify` runs it.

Steps (each recorded in the result, each a condition of `equivalent`):
1. C sources: generated from the configuration into a temporary folder through
   the code generator's Python API (`dynogen.codegen.generate`), or taken from a
   folder (`--c-dir`);
2. the vector set (`vectors.generate_vectors`; `quick`: scale 0.25);
3. per precision: the Python reference; the C (gcc -O2) against it, every output and
   state element, every step, by ULP distance (0 required); the compiler matrix
   (gcc, clang x -O0, -O2, -O3: each 0 ULP and the same bytes); the documented
   input-fault behaviour on the run; decision coverage over the parameter campaign
   (`coverage.campaign`); the sanitizer run (ASan + UBSan, gcc; clang too unless
   quick);
4. f32 against f64: measured per signal (not a pass/fail figure);
5. closed loop, per scenario: f64 C in the loop against the Python controller in the
   loop, every trace column bit for bit; f32 C in the loop: the paper's targets, and
   a window bit for bit against the float32 reference in the loop. Full scenario
   lengths unless quick. Scenarios run in parallel worker processes (`jobs`).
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

import numpy as np

import dynogen

from . import backtoback, cbuild, closedloop, coverage, sanitize
from .reference import run_reference

SCENARIO_NAMES = ("dlc", "split-mu", "drive-cycle")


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
    """Everything `dynogen verify` found (verify.json is `as_dict()`)."""
    data: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)        # name -> bool
    plots: dict = field(default_factory=dict, repr=False)   # inputs of the report's figures

    @property
    def equivalent(self) -> bool:
        return bool(self.checks) and all(self.checks.values())

    def as_dict(self) -> dict:
        return {"tool": "dynogen verify", "version": dynogen.__version__,
                "equivalent": self.equivalent, "checks": self.checks, **self.data}


def generate_sources(cfg, precisions, folder: Path) -> cbuild.Sources:
    """Generate the C for cfg into folder with the code generator's Python API."""
    from dynogen.codegen import generate

    gen = generate.generate(cfg, tuple(precisions))
    generate.write_files(gen.files, folder)
    return cbuild.Sources(folder.resolve(), cbuild.C_SRC)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _closed_loop_job(kind, name, config_path, sources, precisions, duration, f32_window,
                     show_progress, t0=None):
    """Worker: the C runs ("c") or the Python-controller run ("python") of a scenario."""
    from ..config import load_config
    cfg = load_config(config_path)
    progress = Progress(show_progress, t0=t0) if show_progress else None
    if kind == "python":
        return kind, name, closedloop.python_run(name, cfg, duration, progress)
    iface = cbuild.Interface.for_shape(cfg.controller.rbf_nodes, cfg.controller.rbf_inputs)
    b = cbuild.build(sources, cbuild.DEFAULT_TOOLCHAIN, precisions, iface)
    return kind, name, closedloop.c_runs(name, cfg, {p: b for p in precisions}, precisions,
                                         duration, f32_window, progress)


def _plot_traces(res: closedloop.ScenarioResult, points: int = 4000) -> dict:
    """Decimated columns of the closed-loop traces for the report's figures."""
    keep = ("t", "omega_ref_l", "omega_dm_l", "T_cmd_l", "T_shaft_l", "T_theory_l", "T_model_l")
    out = {}
    for key, tr in res.traces.items():
        n = len(tr["t"])
        idx = np.unique(np.linspace(0, n - 1, min(n, points)).astype(np.int64))
        out[key] = {c: tr[c][idx].tolist() for c in keep if c in tr}
    return out


def verify(cfg, precisions=("f64", "f32"), c_dir: Path | None = None, quick: bool = False,
           config_path: Path | None = None, jobs: int | None = None, strict_coverage: bool = False,
           progress: Progress | None = None, scenarios=SCENARIO_NAMES,
           work_dir: Path | None = None) -> Verification:
    """Run the whole verification; returns the findings (nothing written)."""
    from ..controller.snpi_rbf import params_from_config
    from .vectors import generate_vectors

    progress = progress or Progress(False)
    precisions = tuple(precisions)
    result = Verification()
    d = result.data
    t_start = time.monotonic()
    timings = {}
    params = params_from_config(cfg)
    iface = cbuild.Interface.for_params(params)
    d["config"] = {"file": str(config_path) if config_path else "shipped bench.toml",
                   "sha256": hashlib.sha256(cfg.source_text.encode("utf-8")).hexdigest()}
    d["mode"] = "quick" if quick else "full"
    d["precisions"] = list(precisions)

    with tempfile.TemporaryDirectory(prefix="dynogen-verify-", dir=work_dir) as tmp:
        tmp = Path(tmp)
        # 1. sources ---------------------------------------------------------------
        if c_dir is None:
            progress("generating the C from the reference model (dynogen.codegen)")
            sources = generate_sources(cfg, precisions, tmp / "generated")
            origin = "generated for this run by dynogen.codegen"
        else:
            sources = cbuild.find_sources(c_dir)
            origin = f"--c-dir {c_dir}"
        sources.check(precisions)
        manifest = sources.generated / "manifest.json"
        d["c_sources"] = {"origin": origin,
                          "files": {f.name: _sha(f) for f in sources.files(precisions)},
                          "manifest": json.loads(manifest.read_text()) if manifest.is_file() else None}
        d["build"] = cbuild.describe()
        # 2. vectors ------------------------------------------------------------------
        scale = 0.25 if quick else 1.0
        vectors = generate_vectors(cfg, scale=scale)
        d["vectors"] = {"seed": vectors.seed, "scale": scale, "steps": vectors.n_steps,
                        "sequences": [{"label": lab, "steps": n} for lab, n in vectors.sequences]}
        # builds -------------------------------------------------------------------------
        t0 = time.monotonic()
        progress("building the C with cffi (" + ", ".join(tc.name for tc in cbuild.MATRIX) + ")")
        builds = cbuild.build_matrix(sources, precisions, iface)
        default = builds[cbuild.DEFAULT_TOOLCHAIN.name]
        progress("building the decision-coverage instrumented C")
        instrumented = cbuild.build(sources, cbuild.DEFAULT_TOOLCHAIN, precisions, iface, instrument=True)
        timings["builds_s"] = round(time.monotonic() - t0, 1)
        d["build"]["reused"] = {name: b.reused for name, b in builds.items()}

        # 3. open loop per precision -----------------------------------------------------
        d["open_loop"], d["compiler_matrix"], d["fault_handling"] = {}, {}, {}
        d["coverage"], d["sanitizers"] = {}, {}
        references, open_loops = {}, []
        for p in precisions:
            t0 = time.monotonic()
            progress(f"{p}: Python reference over {vectors.n_steps} steps")
            references[p] = run_reference(vectors, p, params=params)
            progress(f"{p}: C ({default.toolchain.name}) against the reference")
            ol = backtoback.open_loop(default, vectors, p, references[p])
            open_loops.append(ol)
            d["open_loop"][p] = ol.as_dict()
            result.checks[f"open_loop_{p}_0_ulp"] = ol.equal
            progress(f"{p}: open loop {ol.comparison.summary(limit=3)}")
            d["compiler_matrix"][p] = backtoback.compiler_matrix(builds, vectors, p, references[p], progress)
            result.checks[f"compiler_matrix_{p}_same_bits"] = d["compiler_matrix"][p]["all_equal"]
            fb = backtoback.fault_behaviour(vectors, ol.got, params)
            d["fault_handling"][p] = fb
            result.checks[f"fault_handling_{p}"] = fb["passed"]
            cov = coverage.campaign(instrumented, vectors, p, params, strict_coverage, progress)
            d["coverage"][p] = cov.as_dict()
            result.checks[f"decision_coverage_{p}"] = cov.passed
            result.checks[f"open_loop_{p}_parameter_variants_0_ulp"] = cov.runs_equal
            progress(cov.summary())
            d["sanitizers"][p] = {}
            for cc in (("gcc",) if quick else ("gcc", "clang")):
                progress(f"{p}: ASan + UBSan ({cc}) over the vector set")
                san = sanitize.run_sanitized(sources, vectors, p, cc, references[p], params, cfg,
                                             work_dir=tmp)
                d["sanitizers"][p][cc] = san
                result.checks[f"sanitizers_{p}_{cc}_clean"] = san["clean"]
                result.checks[f"sanitizers_{p}_{cc}_0_ulp"] = san["bit_identical_to_reference"]
            timings[f"open_loop_{p}_s"] = round(time.monotonic() - t0, 1)
            result.plots[f"openloop_{p}"] = (references[p], ol.got, vectors)
        d["ulp_histogram"] = backtoback.ulp_histogram(open_loops)
        # 4. f32 against f64 ------------------------------------------------------------
        if "f32" in precisions:
            ref64 = references.get("f64") or run_reference(vectors, "f64", params=params)
            got32 = next(o.got for o in open_loops if o.precision == "f32")
            keep = backtoback.comparable_steps(vectors, params)
            d["f32_vs_f64"] = {"note": f"f32 C against the f64 reference over {int(keep.sum())} of "
                                       f"{vectors.n_steps} steps: valid inputs in both precisions, in "
                                       "sequences whose input-validity pattern is the same in both",
                               "steps": int(keep.sum()),
                               "signals": backtoback.f32_deviation(ref64, got32, keep)}
            result.plots["f32_vs_f64"] = (ref64, got32, keep)

        # 5. closed loop -------------------------------------------------------------------
        t0 = time.monotonic()
        d["closed_loop"] = {}
        n_jobs = max(1, jobs if jobs is not None else min(2 * len(scenarios), os.cpu_count() or 1))
        durations = {s: closedloop.scenario_duration(s, cfg, quick) for s in scenarios}
        progress(f"closed loop: {', '.join(f'{s} {durations[s]:g} s' for s in scenarios)} "
                 f"({n_jobs} process{'es' if n_jobs > 1 else ''})")
        jobs_list = [("c", sc) for sc in scenarios]
        if "f64" in precisions:
            jobs_list += [("python", sc) for sc in scenarios]
        # longest first: the Python-controller runs, then by scenario length
        jobs_list.sort(key=lambda j: (j[0] != "python", -durations[j[1]]))
        runs: dict = {}
        args = (config_path, sources, precisions)
        if n_jobs == 1:
            for kind, sc in jobs_list:
                _k, _n, runs[(kind, sc)] = _closed_loop_job(kind, sc, *args, durations[sc],
                                                            closedloop.F32_WINDOW_SECONDS,
                                                            progress.enabled, progress.t0)
        else:
            import multiprocessing
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx) as pool:
                futures = [pool.submit(_closed_loop_job, kind, sc, *args, durations[sc],
                                       closedloop.F32_WINDOW_SECONDS, progress.enabled, progress.t0)
                           for kind, sc in jobs_list]
                for f in futures:
                    kind, sc, data = f.result()
                    runs[(kind, sc)] = data
        for name in scenarios:
            res = closedloop.combine(name, durations[name], runs[("c", name)], runs.get(("python", name)))
            data = res.as_dict()
            d["closed_loop"][name] = data
            result.plots[f"closedloop_{name}"] = _plot_traces(res)
            if "f64" in precisions:
                result.checks[f"closed_loop_{name}_f64_identical"] = data["f64"]["comparison"]["identical"]
                progress(f"closed loop {name} f64: "
                         + ("bit-identical traces" if data["f64"]["comparison"]["identical"] else
                            f"DIFFERENT, first: {data['f64']['comparison']['first_mismatch']}"))
            if "f32" in precisions:
                result.checks[f"closed_loop_{name}_f32_targets"] = data["f32"]["targets_met"]
                result.checks[f"closed_loop_{name}_f32_window_identical"] = \
                    data["f32"]["window_vs_float32_reference"]["identical"]
            del res, data
        runs.clear()
        timings["closed_loop_s"] = round(time.monotonic() - t0, 1)
    timings["total_s"] = round(time.monotonic() - t_start, 1)
    d["timings"] = timings
    d["fault_behaviour"] = FAULT_BEHAVIOUR
    return result


FAULT_BEHAVIOUR = (
    "Input faults (controller/input_guard.py, the same in Python and C): an input is valid "
    "when it lies in its documented range (|omega_ref|, |omega_meas| <= omega_limit, "
    "|domega_ref| <= domega_limit, 0 <= fx_max <= fx_max_limit, 0 <= enable <= 1); NaN and "
    "+-Inf fail both comparisons and are invalid. While any input is invalid the controller "
    "sets STATUS_INPUT_FAULT (and no other flag), commands torque_cmd = +0.0 (the dyno "
    "free-wheels), reports dydu = 0 and leaves its whole state unchanged; invalid inputs are "
    "replaced by 0 before any arithmetic, so no NaN or infinity is ever computed with or "
    "stored. enable <= 0.5 (valid) gives STATUS_DISABLED with the same zero torque and held "
    "state. The first valid, enabled sample afterwards runs normally (recovery without reset). "
    "-0.0, subnormals and in-range huge values are valid inputs.")
