"""Compiler flags, quality gates and host builds of the generated C, in one place.

Used by the tests (tests/test_codegen_*.py), the benchmark and the verification and
firmware work, so every build of the generated C uses the same flags:
- `BASE_FLAGS`: C99, no floating-point contraction, no fast-math, no math errno, the
  full warning set with -Werror;
- `TARGETS`: host gcc and clang, arm-none-eabi-gcc for Cortex-M4F (f32) and Cortex-M7
  (f64) with hard-float ABI;
- `check_symbols`: no heap, stdio, exit or libm symbol referenced by the objects;
- `run_misra`: cppcheck with its MISRA C:2012 addon and the project's rule-text file;
- `build_shared` / `load_model`: a host shared library of a model's generated C loaded
  with cffi (ABI mode); `cffi_cdef`, the one declaration of a generated API for cffi
  (this ABI mode and the verification's API-mode extensions), from the model's signals;
- `casadi_codegen`: CasADi's own C code generator on the same Function (tests only).
A missing tool raises `ToolMissing`; callers must treat that as a failure.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

REPO = Path(__file__).resolve().parent.parent
C_SRC = REPO / "c_src"
GENERATED = C_SRC / "generated"
MISRA_DIR = Path(__file__).resolve().parent / "misra"

STD_FLAGS = ("-std=c99",)
#: no contraction, no fast-math (DESIGN.md); no errno from math functions, so the
#: correctly rounded sqrt is the instruction, not a libm call (c_src/dynogen_math.h)
FP_FLAGS = ("-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
WARNING_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wdouble-promotion",
                 "-Wshadow", "-Wcast-qual", "-Wstrict-prototypes", "-Wmissing-prototypes",
                 "-Werror")
BASE_FLAGS = STD_FLAGS + FP_FLAGS + WARNING_FLAGS

HAND_WRITTEN_SOURCES = ("dynogen_math.c",)
HAND_WRITTEN_HEADERS = ("dynogen_types.h", "dynogen_math.h")


class ToolMissing(RuntimeError):
    """A compiler or checker needed by a gate is not installed."""


class BuildError(RuntimeError):
    """A compiler or checker rejected the code (message holds command and output)."""


@dataclass(frozen=True)
class Target:
    name: str
    cc: str
    binutils_prefix: str          # "" (host) or "arm-none-eabi-"
    flags: tuple[str, ...]
    precisions: tuple[str, ...]   # generated variants built for this target

    @property
    def nm(self) -> str:
        return self.binutils_prefix + "nm"

    @property
    def ld(self) -> str:
        return self.binutils_prefix + "ld"

    @property
    def objdump(self) -> str:
        return self.binutils_prefix + "objdump"


CORTEX_M4F_FLAGS = ("-mthumb", "-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
CORTEX_M7_FLAGS = ("-mthumb", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard")

TARGETS = {
    "gcc": Target("gcc", "gcc", "", ("-O2",), ("f64", "f32")),
    "clang": Target("clang", "clang", "", ("-O2",), ("f64", "f32")),
    "cortex-m4f": Target("cortex-m4f", "arm-none-eabi-gcc", "arm-none-eabi-",
                         ("-O2", *CORTEX_M4F_FLAGS), ("f32",)),
    "cortex-m7": Target("cortex-m7", "arm-none-eabi-gcc", "arm-none-eabi-",
                        ("-O2", *CORTEX_M7_FLAGS), ("f64",)),
}


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise ToolMissing(f"{name} is not installed (needed by a quality gate)")
    return path


def _run(cmd: Sequence[str], cwd: Path | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(list(cmd), cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)}\nexit {proc.returncode}\n{proc.stdout}{proc.stderr}")
    return proc


def _default_models() -> tuple:
    from dynogen import registry
    return (registry.get(registry.DEFAULT),)


def model_sources(model, precisions: Iterable[str], generated_dir: Path = GENERATED) -> list[Path]:
    """The generated C sources (step/init and default parameters) of one model."""
    from .generate import file_names
    return [generated_dir / name for p in precisions if p in model.precisions
            for name in file_names(model, p)[1:]]


def model_headers(model, precisions: Iterable[str], generated_dir: Path = GENERATED) -> list[Path]:
    from .generate import file_names
    return [generated_dir / file_names(model, p)[0] for p in precisions if p in model.precisions]


def controller_sources(precisions: Iterable[str], generated_dir: Path = GENERATED,
                       c_dir: Path = C_SRC, models: Sequence | None = None) -> list[Path]:
    """Hand-written C sources and the generated C of `models` (default: the registry's
    default model) for the precisions."""
    precisions = tuple(precisions)
    out = [c_dir / name for name in HAND_WRITTEN_SOURCES]
    for model in (models if models is not None else _default_models()):
        out += model_sources(model, precisions, generated_dir)
    return out


def include_flags(generated_dir: Path = GENERATED, c_dir: Path = C_SRC) -> list[str]:
    return [f"-I{c_dir}", f"-I{generated_dir}"]


def compile_objects(target: Target, sources: Iterable[Path], out_dir: Path,
                    includes: Sequence[str] = (), extra: Sequence[str] = ()) -> list[Path]:
    """Compile each source to an object with the target's flags; warnings are errors."""
    cc = tool(target.cc)
    out_dir.mkdir(parents=True, exist_ok=True)
    objects = []
    for src in sources:
        obj = out_dir / f"{target.name}-{Path(src).stem}.o"
        _run([cc, *BASE_FLAGS, *target.flags, *includes, *extra, "-c", str(src), "-o", str(obj)])
        objects.append(obj)
    return objects


def check_header(target: Target, header: Path, out_dir: Path, includes: Sequence[str] = ()) -> None:
    """A header must compile on its own (self-contained) with the full warning set."""
    cc = tool(target.cc)
    src = out_dir / f"hdr-{header.stem}.c"
    src.write_text(f'#include "{header.name}"\n#include "{header.name}"\n'
                   "extern int dynogen_header_check;\n", encoding="utf-8")
    _run([cc, *BASE_FLAGS, *target.flags, *includes, f"-I{header.parent}", "-c", str(src),
          "-o", str(out_dir / f"hdr-{target.name}-{header.stem}.o")])


# --------------------------------------------------------------------------------------
# symbols
# --------------------------------------------------------------------------------------
LIBM = """acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1
frexp ilogb ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt
erf erfc lgamma tgamma ceil floor nearbyint rint lrint llrint round lround llround trunc
fmod remainder remquo copysign nan nextafter nexttoward fdim fmax fmin fma""".split()
FORBIDDEN = set(LIBM) | {f + "f" for f in LIBM} | {f + "l" for f in LIBM} | {
    "malloc", "calloc", "realloc", "free", "aligned_alloc", "exit", "_exit", "_Exit", "abort",
    "atexit", "quick_exit", "printf", "fprintf", "sprintf", "snprintf", "vprintf", "vfprintf",
    "vsprintf", "vsnprintf", "puts", "fputs", "putchar", "fputc", "putc", "getchar", "fgets",
    "fopen", "fclose", "fread", "fwrite", "fflush", "scanf", "sscanf", "fscanf", "perror",
    "stdout", "stderr", "stdin", "__errno_location", "errno"}
# compiler-generated block moves/fills are fine (no libc state, no I/O, no heap)
ALLOWED_EXTERNAL = {"memcpy", "memset", "memmove", "__aeabi_memcpy", "__aeabi_memcpy4",
                    "__aeabi_memcpy8", "__aeabi_memset", "__aeabi_memset4", "__aeabi_memclr",
                    "__aeabi_memclr4", "__aeabi_memclr8", "__aeabi_memmove"}


def _nm(nm: str, obj: Path, undefined: bool) -> set[str]:
    out = _run([tool(nm), "-u" if undefined else "--defined-only", str(obj)]).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()}


def check_symbols(target: Target, objects: Sequence[Path]) -> list[str]:
    """Problems: an object references a heap, stdio, exit/abort or libm symbol."""
    problems = []
    for obj in objects:
        for sym in sorted(_nm(target.nm, obj, undefined=True)):
            if sym in FORBIDDEN or sym.lstrip("_") in FORBIDDEN:
                problems.append(f"{obj.name}: references forbidden symbol {sym}")
    return problems


def api_symbols(model, precision: str) -> list[str]:
    """The symbols of a model's generated API in one precision."""
    sfx, prefix = "_" + precision, model.c_prefix
    return [f"{prefix}_init{sfx}", f"{prefix}_reset{sfx}", f"{prefix}_step{sfx}",
            f"{prefix}_default_params{sfx}", f"{prefix}_state_values{sfx}",
            f"{prefix}_params_values{sfx}", f"{prefix}_out_values{sfx}",
            f"{prefix}_in_from_values{sfx}"]


def check_linked(target: Target, objects: Sequence[Path], roots: Sequence[str],
                 out: Path) -> list[str]:
    """Problems: what the API needs, linked alone, references outside our objects.

    The objects (compiled with -ffunction-sections -fdata-sections) are partially linked
    with section garbage collection from the API symbols; every relocation left must
    point into the linked code itself or to memcpy/memset (struct copies). This shows,
    e.g., that the f32 controller on the Cortex-M4F needs no double-precision soft-float
    helper even though dynogen_math.c also holds the f64 helpers.
    """
    roots_args = [arg for r in roots for arg in ("-u", r)]
    _run([tool(target.ld), "-r", "--gc-sections", *roots_args, *[str(o) for o in objects],
          "-o", str(out)])
    defined = _nm(target.nm, out, undefined=False)
    missing = [r for r in roots if r not in defined]
    problems = [f"{out.name}: API symbol {r} not defined" for r in missing]
    text = _run([tool(target.objdump), "-r", str(out)]).stdout
    referenced = set()
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3 and re.fullmatch(r"[0-9a-fA-F]+", parts[0]):
            if parts[1].endswith("_NONE"):      # null relocation left by --gc-sections
                continue
            sym = re.split(r"[+-]0x", parts[2])[0]
            if not sym.startswith("."):
                referenced.add(sym)
    for sym in sorted(referenced):
        if sym in FORBIDDEN:
            problems.append(f"{out.name}: references forbidden symbol {sym}")
        elif sym not in defined and sym not in ALLOWED_EXTERNAL:
            problems.append(f"{out.name}: references external symbol {sym}")
    return problems


SECTION_FLAGS = ("-ffunction-sections", "-fdata-sections")


# --------------------------------------------------------------------------------------
# MISRA (cppcheck addon)
# --------------------------------------------------------------------------------------
MISRA_ADDON = Path("/usr/lib/x86_64-linux-gnu/cppcheck/addons/misra.py")
RULE_TEXTS = MISRA_DIR / "rule_texts.txt"
DEVIATIONS = C_SRC / "MISRA_DEVIATIONS.md"


@dataclass(frozen=True)
class Finding:
    file: str
    line: int
    rule: str
    text: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.rule} {self.text}"


def misra_addon_path() -> Path:
    env = os.environ.get("DYNOGEN_MISRA_ADDON")
    path = Path(env) if env else MISRA_ADDON
    if not path.is_file():
        raise ToolMissing(f"cppcheck MISRA addon not found at {path} (set DYNOGEN_MISRA_ADDON)")
    return path


def deviations() -> list[dict]:
    """Deviations listed in c_src/MISRA_DEVIATIONS.md (table rows: rule | file | reason)."""
    if not DEVIATIONS.is_file():
        return []
    rows = []
    for line in DEVIATIONS.read_text("utf-8").splitlines():
        m = re.match(r"^\|\s*(\d+\.\d+)\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|", line)
        if m:
            rows.append({"rule": m.group(1), "place": m.group(2), "reason": m.group(3)})
    return rows


def run_misra(sources: Sequence[Path], work_dir: Path, includes: Sequence[str] = ()) -> list[Finding]:
    """cppcheck 2.10 + MISRA addon with the project's rule texts; returns all findings.

    The addon JSON is written at run time (absolute paths), so the rule-text file is
    passed to the addon and every finding carries its rule text (without it cppcheck
    prints only rule numbers and merges findings with equal text at one place).
    """
    cppcheck = tool("cppcheck")
    addon = misra_addon_path()
    work_dir.mkdir(parents=True, exist_ok=True)
    cfg = work_dir / "misra.json"
    cfg.write_text(json.dumps({"script": str(addon), "args": [f"--rule-texts={RULE_TEXTS}"]}),
                   encoding="utf-8")
    build = work_dir / "cppcheck-build"
    build.mkdir(exist_ok=True)
    template = "{file}|{line}|{id}|{severity}|{message}"
    cmd = [cppcheck, "--std=c99", "--language=c", "--enable=all", "--inconclusive",
           f"--addon={cfg}", f"--addon-python={sys.executable}",
           f"--cppcheck-build-dir={build}", "--suppress=missingIncludeSystem",
           "--suppress=unusedFunction", "--error-exitcode=3",
           "--quiet", f"--template={template}", "-D__GNUC__", *includes,
           *[str(s) for s in sources]]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work_dir)
    findings = []
    for line in (proc.stdout + proc.stderr).splitlines():
        parts = line.split("|", 4)
        if len(parts) == 5 and parts[1].isdigit():
            findings.append(Finding(Path(parts[0]).name, int(parts[1]), parts[2], parts[4]))
        elif line.strip() and not line.startswith("Checking") and "files checked" not in line:
            findings.append(Finding("cppcheck", 0, "output", line.strip()))
    if proc.returncode not in (0, 3) and not findings:
        findings.append(Finding("cppcheck", 0, "exit", f"exit {proc.returncode}: {proc.stderr}"))
    return findings


# --------------------------------------------------------------------------------------
# host builds loaded with cffi
# --------------------------------------------------------------------------------------
def build_shared(sources: Sequence[Path], out: Path, includes: Sequence[str] = (),
                 flags: Sequence[str] = BASE_FLAGS, cc: str = "gcc",
                 extra: Sequence[str] = ("-O2",), libs: Sequence[str] = ()) -> Path:
    """Host shared library (-fPIC -shared) from C sources."""
    out.parent.mkdir(parents=True, exist_ok=True)
    _run([tool(cc), *flags, *extra, "-fPIC", "-shared", *includes, *[str(s) for s in sources],
          "-o", str(out), *libs])
    return out


def _cdef_field(sig, real: str) -> str:
    ctype = "uint32_t" if sig.ctype == "uint32" else real
    return f"{ctype} {sig.name}{''.join(f'[{n}]' for n in sig.shape)};"


def cffi_cdef(model, iface, precision: str, abi: bool = False) -> str:
    """cffi declarations of a model's generated API in one precision, written from its
    resolved signals (`Model.interface(params)`) with templates in cffi_templates/.

    abi: for cffi's ABI mode (dlopen), which reads the const default parameters as a
    variable; API mode (a compiled extension) declares them const and checks every
    struct against the generated header at compile time."""
    import jinja2
    from importlib import resources

    real = {"f64": "double", "f32": "float"}[precision]
    text = resources.files("dynogen.codegen").joinpath("cffi_templates", "api.cdef.j2") \
        .read_text("utf-8")
    env = jinja2.Environment(undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)
    return env.from_string(text).render(
        prefix=model.c_prefix, sfx="_" + precision, real=real, abi=abi,
        params=[_cdef_field(s, real) for s in iface.params],
        state=[_cdef_field(s, real) for s in iface.state],
        inputs=[_cdef_field(s, real) for s in iface.inputs],
        outputs=[_cdef_field(s, real) for s in iface.outputs])


def load_model(model, iface, precision: str, lib_path: Path):
    """(ffi, lib) of a shared library built from a model's generated C of one precision
    (cffi ABI mode)."""
    import cffi
    ffi = cffi.FFI()
    ffi.cdef(cffi_cdef(model, iface, precision, abi=True))
    return ffi, ffi.dlopen(str(lib_path))


def casadi_codegen(function, out_dir: Path, real: str = "double") -> Path:
    """CasADi's own C for `function` (casadi_real = real); for cross-checks in tests."""
    import casadi
    out_dir.mkdir(parents=True, exist_ok=True)
    name = f"{function.name()}_casadi.c"
    cg = casadi.CodeGenerator(name, {"casadi_real": real, "with_header": False})
    cg.add(function)
    cg.generate(str(out_dir) + os.sep)
    return out_dir / name


def casadi_cdef(function, real: str = "double") -> str:
    n = function.name()
    return (f"int {n}(const {real}** arg, {real}** res, long long* iw, {real}* w, int mem);\n"
            f"int {n}_work(long long* sz_arg, long long* sz_res, long long* sz_iw, long long* sz_w);\n")
