"""Frama-C Eva on one harness: the command line, the run, and its alarms.

Takes C files (a harness from `eva_harness` and the model's generated sources) and an
include path; gives an `EvaResult`: every alarm Eva could not discharge (file, line,
function, kind, predicate), the status of each harness assertion, whether the analysis
reached the end of main, and the run time.

How the step is analysed (`eva_command`):
- Eva's abstract domains are non-relational: the generated code computes a condition
  into a `const bool` local and selects through `dynogen_sel_*` (dynogen_math.h), so
  by default Eva forgets which operand a condition selected and reports clamped values
  as unclamped. Three options keep that relation, none of them changes the program:
  the selects are inlined (`-inline-calls`), the equality domain links each bool to
  its comparison, and a small `-eva-slevel` keeps the two sides of each select apart;
  `-eva-subdivide-non-linear` bounds squares such as dx * dx below by zero.
- Frama-C 25's inliner assigns the inlined result to a `const` temporary and Eva then
  reports that write as an invalid memory access (a tool artefact, reproduced on a
  three-line program). The sources are therefore preprocessed with `-Dconst=`: a
  qualifier that only forbids writes, removed from a program that compiles with it,
  leaves every computed value the same.
- `-warn-special-float none` lets NaN and infinities flow as values (the "special"
  domain, to prove the step free of undefined behaviour on them); `non-finite` makes
  every operation that may produce one an alarm (the "finite" domain).
- dynogen_math.h's square roots are GCC's `__builtin_sqrt`/`__builtin_sqrtf` (the
  correctly rounded instruction); Frama-C knows neither, and would treat the result as
  any value. They are analysed as C99's `sqrt`/`sqrtf` (`SQRT_AS_LIBC`: the same
  correctly rounded IEEE operation), which Frama-C's libc specifies and Eva computes.
- unsigned overflow and signed/unsigned downcasts are alarms too (not undefined
  behaviour in C, but a wrapped status word or index would be a defect).
"""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

#: Eva's alarm kinds (the "property kind" column of the report) that are undefined
#: behaviour in C, or a wrapped/downcast integer
UB_KINDS = ("mem_access", "index_bound", "initialization", "dangling_pointer",
            "pointer_value", "differing_blocks", "pointer_comparison", "separation",
            "overlap", "function_pointer", "valid_string", "signed_overflow",
            "unsigned_overflow", "signed_downcast", "unsigned_downcast", "float_to_int",
            "shift", "division_by_zero", "bool_value", "enum_value")
#: alarm kinds about non-finite floating-point values
FLOAT_KINDS = ("is_nan_or_infinite", "is_nan")
#: -warn-special-float of the two kinds of run: NaN and infinities as values (undefined
#: behaviour only), or an alarm wherever a NaN may be produced (the generated parameters
#: hold infinities on purpose, e.g. an unused table end, so "non-finite" cannot be used)
MODES = {"ub": "none", "nan": "nan"}
#: preprocessor arguments that make the builtin square roots the libc's (see above)
SQRT_AS_LIBC = ("-include", "math.h", "-D__builtin_sqrt=sqrt", "-D__builtin_sqrtf=sqrtf")
SLEVEL = 20
SUBDIVIDE = 10


class ToolMissing(RuntimeError):
    """frama-c is not installed (Debian package frama-c-base; `make setup`)."""


class EvaFailed(RuntimeError):
    """frama-c did not run to the end (parse error, crash, time-out)."""


@dataclass(frozen=True)
class Alarm:
    file: str
    line: int
    function: str
    kind: str
    status: str
    predicate: str

    def undefined_behaviour(self, mode: str) -> bool:
        """In a "ub" run every alarm is one: NaN and infinities are values there, and
        Eva's `is_nan_or_infinite` alarm then guards a conversion to an integer."""
        return mode == "ub" or self.kind not in FLOAT_KINDS

    def key(self) -> tuple:
        return (self.file, self.line, self.kind, self.predicate)


@dataclass
class EvaResult:
    alarms: list[Alarm]
    assertions: dict[str, str]          # predicate of main's assertions -> status
    completed: bool                      # Eva reached the end of main
    seconds: float
    command: list[str] = field(default_factory=list)
    log: str = ""

    def by_kind(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for a in self.alarms:
            out[a.kind] = out.get(a.kind, 0) + 1
        return dict(sorted(out.items()))


def frama_c() -> str:
    path = shutil.which("frama-c")
    if path is None:
        raise ToolMissing("frama-c not found: install the Debian package frama-c-base "
                          "(`make setup` does)")
    return path


def version() -> str:
    out = subprocess.run([frama_c(), "-version"], capture_output=True, text=True, check=False)
    return out.stdout.strip()


def eva_command(files: Sequence[Path], include: Sequence[Path], special_float: str,
                inline: Sequence[str], csv_path: Path) -> list[str]:
    cpp = " ".join([f"-I{p}" for p in include] + ["-Dconst="] + list(SQRT_AS_LIBC))
    return [frama_c(), "-machdep", "x86_64", f"-cpp-extra-args={cpp}",
            *[str(f) for f in files],
            "-inline-calls", ",".join(inline),
            "-warn-unsigned-overflow", "-warn-signed-downcast", "-warn-unsigned-downcast",
            "-warn-special-float", special_float,
            "-eva", "-eva-domains", "equality", "-eva-slevel", str(SLEVEL),
            "-eva-subdivide-non-linear", str(SUBDIVIDE),
            "-then", "-report-csv", str(csv_path)]


def inline_helpers(precision: str) -> list[str]:
    """The selects and logic of dynogen_math.h that the harness inlines."""
    return [f"dynogen_{kind}_{precision}" for kind in ("sel", "selu", "selc", "and", "or", "not")]


def run(files: Sequence[Path], include: Sequence[Path], special_float: str, precision: str,
        work: Path, timeout: float = 600.0) -> EvaResult:
    """Eva over `files` (the first one holds main); `work` receives the report and log."""
    work.mkdir(parents=True, exist_ok=True)
    csv_path = work / "report.csv"
    cmd = eva_command(files, include, special_float, inline_helpers(precision), csv_path)
    env = dict(os.environ, LC_ALL="C.UTF-8")
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                              check=False)
    except subprocess.TimeoutExpired as exc:
        raise EvaFailed(f"frama-c did not finish in {timeout:.0f} s") from exc
    seconds = time.perf_counter() - start
    log = proc.stdout + proc.stderr
    (work / "eva.log").write_text(log, "utf-8")
    if proc.returncode != 0 or not csv_path.is_file():
        tail = "\n".join(log.strip().splitlines()[-15:])
        raise EvaFailed(f"frama-c exited with status {proc.returncode}:\n{tail}")
    alarms, assertions = parse_report(csv_path)
    completed = ("Frama_C_show_each_dynogen_step_returned" in log
                 and "NON TERMINATING" not in log)
    return EvaResult(alarms, assertions, completed, seconds, cmd, log)


def parse_report(csv_path: Path) -> tuple[list[Alarm], dict[str, str]]:
    """Eva's alarms not proven valid, and the status of each assertion of main (keyed by
    its predicate as printed, e.g. '\\is_finite(out.torque_cmd)')."""
    alarms: list[Alarm] = []
    assertions: dict[str, str] = {}
    with open(csv_path, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh, delimiter="\t"):
            kind, status, prop = row["property kind"], row["status"], row["property"]
            if kind in UB_KINDS or kind in FLOAT_KINDS:
                if not status.startswith("Valid"):
                    alarms.append(Alarm(row["file"], int(row["line"] or 0), row["function"],
                                        kind, status, prop))
            elif kind == "user assertion" and row["function"] == "main":
                assertions[prop] = status
    return alarms, assertions
