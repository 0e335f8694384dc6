"""A model's generated C under AddressSanitizer and UndefinedBehaviorSanitizer.

Takes a `Model`, its `Sources`, a vector set and a precision; gives the findings.

A standalone C program (no Python in the process, so no LD_PRELOAD of sanitizer
runtimes into an interpreter) reads a vector file (`.dgv`, `vectors.write_vectors`),
runs every sequence through the generated model (state reset at the start of each) and
writes a result file (`.dgr`, `vectors.read_results`). Its source is rendered from
templates/vecrun.c.j2 with the model's signals (`ctext.vecrun_c`); it fills the inputs
and records outputs, state and parameters through the generated flat views.

`run_sanitized` builds it with

    -std=c99 -ffp-contract=off -fno-fast-math -fno-math-errno -O1 -g -fno-omit-frame-pointer
    -fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow
    -fno-sanitize-recover=all

(gcc 12's -fsanitize=undefined leaves the two float checks out, so they are named),
runs it over the whole vector set and calls it clean when the exit status is 0 and
the sanitizers printed nothing. The results of the sanitized build are compared
with the Python reference too (0 ULP), so the checked code is the verified code.
"""
from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path

from ..model import Model
from . import cbuild, ctext
from .layout import Layout
from .reference import compare_results, run_reference, step_labeler
from .sources import Sources
from .vectors import VectorSet, read_results, write_vectors

SANITIZE_FLAGS = ("-O1", "-g", "-fno-omit-frame-pointer",
                  "-fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow",
                  "-fno-sanitize-recover=all")
SANITIZER_ENV = {
    "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:halt_on_error=1:detect_stack_use_after_return=1",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}


def build_standalone(sources: Sources, lay: Layout, precision: str, out_dir: Path,
                     cc: str = "gcc", flags=SANITIZE_FLAGS) -> Path:
    """Compile the vector-file runner of `precision` into out_dir; return the program."""
    compiler = cbuild.tool(cc)
    out_dir.mkdir(parents=True, exist_ok=True)
    main_c = out_dir / f"{lay.prefix}_vecrun_{precision}.c"
    main_c.write_text(ctext.vecrun_c(lay, precision))
    srcs = [sources.hand_written / "dynogen_math.c", sources.source(lay.model, precision),
            sources.params_source(lay.model, precision), main_c]
    exe = out_dir / f"{lay.prefix}_vecrun_{precision}_{cc}"
    cbuild.run_cmd([compiler, *cbuild.FP_FLAGS, *flags, *cbuild.HARNESS_ONLY_FLAGS,
                    f"-I{sources.hand_written}", f"-I{sources.generated}",
                    *[str(s) for s in srcs], "-o", str(exe)])
    return exe


def run_sanitized(model: Model, sources: Sources, vectors: VectorSet, precision: str,
                  cc: str = "gcc", reference=None, params: dict | None = None, cfg=None,
                  work_dir: Path | None = None) -> dict:
    """Build the runner with ASan+UBSan, run the whole vector set, compare with the
    reference. Returns the findings as a dict (`clean` True when nothing fired;
    `bit_identical_to_reference` beside it)."""
    if params is None:
        from ..config import load_config
        params = model.params_from_config(cfg if cfg is not None else load_config())
    lay = Layout.of(model, params)
    with tempfile.TemporaryDirectory(prefix="dynogen-sanitize-", dir=work_dir) as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        exe = build_standalone(sources, lay, precision, tmp, cc)
        vec = write_vectors(tmp / f"vectors_{precision}.dgv", vectors, precision)
        res = tmp / f"results_{precision}.dgr"
        env = dict(os.environ, **SANITIZER_ENV)
        proc = subprocess.run([str(exe), str(vec), str(res)], capture_output=True, text=True, env=env)
        seconds = time.perf_counter() - t0
        out = {"compiler": cbuild.compiler_version(cc), "flags": list(cbuild.FP_FLAGS + SANITIZE_FLAGS),
               "steps": vectors.n_steps, "exit_status": proc.returncode,
               "sanitizer_output": (proc.stdout + proc.stderr)[-4000:], "seconds": round(seconds, 2)}
        if proc.returncode == 0 and res.is_file():
            if reference is None:
                reference = run_reference(model, vectors, precision, params=params)
            got = read_results(res, lay.output_names, lay.state_elements, lay.param_elements)
            cmp = compare_results(reference, got, step_labeler(vectors))
            out["bit_identical_to_reference"] = cmp.equal
            out["comparison"] = cmp.summary(limit=3)
        # clean: the program ran to its end and no sanitizer printed anything; the bit
        # comparison is reported beside it (and checked by the suite separately)
        out["clean"] = bool(proc.returncode == 0 and not (proc.stdout + proc.stderr).strip())
        out.setdefault("bit_identical_to_reference", False)
        return out
