"""Host builds of the generated controller C, loaded with cffi (API mode).

`build(sources, toolchain)` compiles the generated C of both precisions, the
hand-written helpers (dynogen_math.c) and a small harness into one CPython extension
module and imports it. Everything is compiled by the toolchain's compiler with
exactly

    -std=c99 -ffp-contract=off -fno-fast-math -O<level> -fPIC

(nothing of Python's own CFLAGS), so the compiler matrix gcc/clang x -O0/-O2/-O3
really builds what it names. The extension module itself is cffi's API-mode module
(`FFI.set_source` + `emit_c_code`): cffi checks at compile time that the structs
declared to it - written here from the controller's signal declarations, never
copied from a header - match the generated header field by field.

The build folder is `build/verify/<key>` in the repository (gitignored;
DYNOGEN_VERIFY_BUILD_DIR moves it); the key is
a sha256 of every source file's bytes, the generated harness text, the compiler's
version banner, the flags, cffi's version and the Python ABI. A build is reused
while the key is unchanged and made in a temporary folder renamed into place when
complete, so concurrent test processes never see half a build; beyond 48 folders
the least recently used ones (unused for an hour) are removed.

The harness (C, generated per precision from the same signal declarations) has
- `dynogen_harness_run_<p>`: runs N steps over an input array, resetting the state
  where asked, and stores every output and every state element after each step,
  so an open-loop comparison is one call, not N;
- `dynogen_harness_bench_<p>`: N steps without recording (the benchmark loop);
- `dynogen_harness_params_<p>`: the parameter struct flattened in declaration
  order (the values the C actually runs with).

`instrument=True` builds a decision-coverage variant (see `coverage.py`).
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import importlib.machinery
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

REPO = Path(__file__).resolve().parents[3]
C_SRC = REPO / "c_src"
GENERATED = C_SRC / "generated"
#: build folders (gitignored); DYNOGEN_VERIFY_BUILD_DIR overrides
BUILD_ROOT = Path(os.environ.get("DYNOGEN_VERIFY_BUILD_DIR") or (REPO / "build" / "verify"))

#: compiled into every build of the controller (DESIGN.md, numeric-equivalence policy)
FP_FLAGS = ("-std=c99", "-ffp-contract=off", "-fno-fast-math")
COMPILERS = ("gcc", "clang")
OPT_LEVELS = ("-O0", "-O2", "-O3")
PRECISIONS = ("f64", "f32")
HAND_WRITTEN = ("dynogen_types.h", "dynogen_math.h", "dynogen_math.c")
HARNESS_VERSION = "2"
#: added to every compile so a missing prototype (implicit int) cannot slip through;
#: a diagnostic flag only, no effect on code generation
HARNESS_ONLY_FLAGS = ("-Werror=implicit-function-declaration",)

REAL_C = {"f64": "float64_t", "f32": "float32_t"}
REAL_CDEF = {"f64": "double", "f32": "float"}
REAL_NP = {"f64": np.float64, "f32": np.float32}


class BuildError(RuntimeError):
    """The C could not be compiled or loaded (the message holds command and output)."""


class ToolMissing(BuildError):
    """A compiler is not installed: a verification failure, never a skip."""


@dataclass(frozen=True)
class Toolchain:
    cc: str = "gcc"
    opt: str = "-O2"

    @property
    def name(self) -> str:
        return f"{self.cc} {self.opt}"

    @property
    def flags(self) -> tuple[str, ...]:
        return FP_FLAGS + (self.opt,)


DEFAULT_TOOLCHAIN = Toolchain("gcc", "-O2")
MATRIX = tuple(Toolchain(cc, opt) for cc in COMPILERS for opt in OPT_LEVELS)


# --------------------------------------------------------------------------------------
# sources and the controller's interface
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sources:
    """Where the generated C (per precision) and the hand-written helpers are."""
    generated: Path
    hand_written: Path

    def files(self, precisions: Iterable[str] = PRECISIONS) -> list[Path]:
        out = [self.hand_written / name for name in HAND_WRITTEN]
        for p in precisions:
            out += [self.generated / f"dynogen_ctrl_{p}.h", self.generated / f"dynogen_ctrl_{p}.c",
                    self.generated / f"dynogen_ctrl_params_{p}.c"]
        return out

    def check(self, precisions: Iterable[str] = PRECISIONS) -> None:
        missing = [str(f) for f in self.files(precisions) if not f.is_file()]
        if missing:
            raise BuildError("C sources missing: " + ", ".join(missing))


def find_sources(c_dir: str | os.PathLike | None = None) -> Sources:
    """Sources in `c_dir` (default: the repository's c_src/generated). The hand-written
    helpers are taken from `c_dir` itself if there, else from its parent, else from the
    repository's c_src."""
    gen = Path(c_dir) if c_dir is not None else GENERATED
    for cand in (gen, gen.parent, C_SRC):
        if all((cand / name).is_file() for name in HAND_WRITTEN):
            return Sources(gen.resolve(), cand.resolve())
    return Sources(gen.resolve(), C_SRC)


@dataclass(frozen=True)
class Interface:
    """The controller's C interface, from its signal declarations (snpi_rbf)."""
    m: int
    n: int
    inputs: tuple
    outputs: tuple
    state: tuple
    params: tuple

    @classmethod
    def for_shape(cls, m: int, n: int) -> "Interface":
        from ..controller.snpi_rbf import INPUTS, OUTPUTS, param_signals, state_signals
        return cls(m, n, tuple(INPUTS), tuple(OUTPUTS), tuple(state_signals(m, n)),
                   tuple(param_signals(m, n)))

    @classmethod
    def for_params(cls, params: dict) -> "Interface":
        c = params["c_initial"]
        return cls.for_shape(len(c), len(c[0]))

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.inputs)

    @property
    def real_outputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.outputs if s.ctype != "uint32")

    @property
    def u32_outputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.outputs if s.ctype == "uint32")

    def elements(self, group: str) -> list[str]:
        from ..signals import element_names
        return list(element_names(getattr(self, group)))


# --------------------------------------------------------------------------------------
# generated text: cffi declarations and the C harness
# --------------------------------------------------------------------------------------
def _fields(signals, precision: str) -> str:
    lines = []
    for s in signals:
        ctype = "uint32_t" if s.ctype == "uint32" else REAL_CDEF[precision]
        lines.append(f"    {ctype} {s.name}{''.join(f'[{k}]' for k in s.shape)};")
    return "\n".join(lines)


def cdef(iface: Interface, precisions: Sequence[str], instrument: bool = False) -> str:
    """cffi declarations of the generated API and of the harness, from the signals."""
    out = []
    for p in precisions:
        sfx, real = "_" + p, REAL_CDEF[p]
        out.append(f"""
typedef struct {{
{_fields(iface.params, p)}
}} dynogen_ctrl_params{sfx}_t;
typedef struct {{
{_fields(iface.state, p)}
}} dynogen_ctrl_state{sfx}_t;
typedef struct {{ dynogen_ctrl_params{sfx}_t params; dynogen_ctrl_state{sfx}_t state; }} dynogen_ctrl{sfx}_t;
typedef struct {{
{_fields(iface.inputs, p)}
}} dynogen_ctrl_in{sfx}_t;
typedef struct {{
{_fields(iface.outputs, p)}
}} dynogen_ctrl_out{sfx}_t;
void dynogen_ctrl_init{sfx}(dynogen_ctrl{sfx}_t *S, const dynogen_ctrl_params{sfx}_t *P);
void dynogen_ctrl_reset{sfx}(dynogen_ctrl{sfx}_t *S);
void dynogen_ctrl_step{sfx}(dynogen_ctrl{sfx}_t *S, const dynogen_ctrl_in{sfx}_t *in, dynogen_ctrl_out{sfx}_t *out);
extern const dynogen_ctrl_params{sfx}_t dynogen_ctrl_default_params{sfx};
const dynogen_ctrl_params{sfx}_t *dynogen_harness_default_params{sfx}(void);
void dynogen_harness_params{sfx}(const dynogen_ctrl_params{sfx}_t *P, {real} *flat);
void dynogen_harness_run{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    const uint8_t *reset, uint32_t n, {real} *out_real, uint32_t *out_u32, {real} *state);
{real} dynogen_harness_bench{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    uint32_t n_rows, uint32_t n_steps);
""")
        if instrument:
            out.append(f"uint32_t dynogen_cov_size{sfx}(void);\n"
                       f"void dynogen_cov_read{sfx}(uint64_t *counts);\n"
                       f"void dynogen_cov_clear{sfx}(void);\n")
    return "".join(out)


def _c_elem(group_access: str, element: str) -> str:
    return f"{group_access}{element}"


def harness_h(precision: str) -> str:
    """Prototypes of the harness for one precision."""
    sfx, real = "_" + precision, REAL_C[precision]
    return f"""/* Verification harness, {precision} (dynogen.verify.cbuild). */
#ifndef DYNOGEN_HARNESS{sfx.upper()}_H
#define DYNOGEN_HARNESS{sfx.upper()}_H
#include "dynogen_ctrl{sfx}.h"
const dynogen_ctrl_params{sfx}_t *dynogen_harness_default_params{sfx}(void);
void dynogen_harness_params{sfx}(const dynogen_ctrl_params{sfx}_t *P, {real} *flat);
void dynogen_harness_run{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    const uint8_t *reset, uint32_t n, {real} *out_real, uint32_t *out_u32, {real} *state);
{real} dynogen_harness_bench{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    uint32_t n_rows, uint32_t n_steps);
uint32_t dynogen_cov_size{sfx}(void);
void dynogen_cov_read{sfx}(uint64_t *counts);
void dynogen_cov_clear{sfx}(void);
#endif
"""


def harness_c(iface: Interface, precision: str) -> str:
    """C source of the harness for one precision (generated from the signals)."""
    sfx, real = "_" + precision, REAL_C[precision]
    k_in = len(iface.inputs)
    n_real, n_u32 = len(iface.real_outputs), len(iface.u32_outputs)
    n_state = len(iface.elements("state"))
    load = "\n".join(f"        in.{name} = row[{i}];" for i, name in enumerate(iface.input_names))
    store_u32 = "\n".join(f"        out_u32[(size_t)k * {max(n_u32, 1)}u + {i}u] = out.{name};"
                          for i, name in enumerate(iface.u32_outputs))
    first_real = iface.real_outputs[0]
    return f"""/* Verification harness, {precision}: generated by dynogen.verify.cbuild from the
 * controller's signal declarations. Not part of the controller. */
#include <stddef.h>
#include "dynogen_ctrl{sfx}.h"

#include "dynogen_harness_{precision}.h"

const dynogen_ctrl_params{sfx}_t *dynogen_harness_default_params{sfx}(void)
{{
    return &dynogen_ctrl_default_params{sfx};
}}

void dynogen_harness_params{sfx}(const dynogen_ctrl_params{sfx}_t *P, {real} *flat)
{{
    dynogen_ctrl_params_values{sfx}(P, flat);
}}

void dynogen_harness_run{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    const uint8_t *reset, uint32_t n, {real} *out_real, uint32_t *out_u32, {real} *state)
{{
    dynogen_ctrl{sfx}_t S;
    dynogen_ctrl_in{sfx}_t in;
    dynogen_ctrl_out{sfx}_t out;
    uint32_t k;
    dynogen_ctrl_init{sfx}(&S, P);
    for (k = 0u; k < n; k++) {{
        const {real} *row = &inputs[(size_t)k * {k_in}u];
        if (reset[k] != 0u) {{
            dynogen_ctrl_reset{sfx}(&S);
        }}
{load}
        dynogen_ctrl_step{sfx}(&S, &in, &out);
        /* the generated flat views: the reference model's element order */
        dynogen_ctrl_out_values{sfx}(&out, &out_real[(size_t)k * {n_real}u]);
{store_u32}
        dynogen_ctrl_state_values{sfx}(&S.state, &state[(size_t)k * {n_state}u]);
    }}
    (void)out_u32;
}}

{real} dynogen_harness_bench{sfx}(const dynogen_ctrl_params{sfx}_t *P, const {real} *inputs,
    uint32_t n_rows, uint32_t n_steps)
{{
    dynogen_ctrl{sfx}_t S;
    dynogen_ctrl_in{sfx}_t in;
    dynogen_ctrl_out{sfx}_t out;
    {real} acc = 0;
    uint32_t k;
    uint32_t r = 0u;
    dynogen_ctrl_init{sfx}(&S, P);
    for (k = 0u; k < n_steps; k++) {{
        const {real} *row = &inputs[(size_t)r * {k_in}u];
{load}
        dynogen_ctrl_step{sfx}(&S, &in, &out);
        acc = acc + out.{first_real};
        r = (r + 1u < n_rows) ? (r + 1u) : 0u;
    }}
    return acc;
}}
"""


# --------------------------------------------------------------------------------------
# compiling
# --------------------------------------------------------------------------------------
def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise ToolMissing(f"compiler {name} is not installed (install the Debian package "
                          f"{'clang' if name.startswith('clang') else 'gcc'})")
    return path


_VERSIONS: dict[str, str] = {}


def compiler_version(cc: str) -> str:
    if cc not in _VERSIONS:
        proc = subprocess.run([tool(cc), "--version"], capture_output=True, text=True)
        _VERSIONS[cc] = proc.stdout.splitlines()[0] if proc.stdout else cc
    return _VERSIONS[cc]


def run_cmd(cmd: Sequence[str], cwd: Path | None = None, env=None) -> subprocess.CompletedProcess:
    proc = subprocess.run(list(cmd), cwd=cwd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(str(c) for c in cmd)}\nexit {proc.returncode}\n"
                         f"{proc.stdout}{proc.stderr}")
    return proc


def _key(parts: Iterable[tuple[str, bytes]]) -> str:
    h = hashlib.sha256()
    for name, data in parts:
        h.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


@dataclass
class Build:
    """A loaded build: cffi `ffi` and `lib`, its folder, key and what it was built from."""
    key: str
    path: Path
    toolchain: Toolchain
    precisions: tuple[str, ...]
    iface: Interface
    sources: Sources
    ffi: object
    lib: object
    instrumented: bool = False
    conditionals: dict = field(default_factory=dict)     # precision -> list (instrumented)
    reused: bool = False

    # ---- helpers used by the back-to-back runs --------------------------------------
    def default_params(self, precision: str):
        return getattr(self.lib, f"dynogen_ctrl_default_params_{precision}")

    def params_pointer(self, precision: str):
        """Pointer to the compiled-in default parameters (dynogen_ctrl_params_<p>.c)."""
        return getattr(self.lib, f"dynogen_harness_default_params_{precision}")()

    def new_params(self, precision: str, params: dict):
        """A parameter struct filled from SI parameters (`snpi_rbf.params_from_config`
        form), each value converted to the precision as the reference's ops.const does."""
        from ..signals import flatten
        from ..controller.snpi_rbf import params_in
        from ..ops import float_ops

        flat = flatten(self.iface.params, params_in(params, float_ops(precision)))
        struct = self.ffi.new(f"dynogen_ctrl_params_{precision}_t *")
        elems = self.iface.elements("params")
        for name, value in zip(elems, flat):
            _set_element(struct, name, float(value))
        return struct

    def flat_params(self, precision: str, pointer=None) -> np.ndarray:
        """The parameters a run uses (default: the compiled-in defaults), flattened."""
        n = len(self.iface.elements("params"))
        flat = np.zeros(n, dtype=REAL_NP[precision])
        getattr(self.lib, f"dynogen_harness_params_{precision}")(
            pointer if pointer is not None else self.params_pointer(precision),
            self.ffi.from_buffer(f"{REAL_CDEF[precision]}[]", flat))
        return flat

    def pointer(self, precision: str, array: np.ndarray):
        ctype = {np.dtype(np.float64): "double[]", np.dtype(np.float32): "float[]",
                 np.dtype(np.uint32): "uint32_t[]", np.dtype(np.uint8): "uint8_t[]"}[array.dtype]
        return self.ffi.from_buffer(ctype, array)


def _set_element(struct, element: str, value: float) -> None:
    """struct.<element> = value for an element name like 'c_initial[2][1]'."""
    name, _, rest = element.partition("[")
    if not rest:
        setattr(struct, name, value)
        return
    idx = [int(i) for i in ("[" + rest).strip("[]").split("][")]
    target = getattr(struct, name)
    for i in idx[:-1]:
        target = target[i]
    target[idx[-1]] = value


_LOADED: dict[str, object] = {}


def _import_module(name: str, path: Path):
    if name in _LOADED:
        return _LOADED[name]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    _LOADED[name] = module
    return module


def build(sources: Sources | None = None, toolchain: Toolchain = DEFAULT_TOOLCHAIN,
          precisions: Sequence[str] = PRECISIONS, iface: Interface | None = None,
          instrument: bool = False, build_root: Path | None = None) -> Build:
    """Compile (or reuse) and load the controller + harness for `toolchain`."""
    import cffi

    sources = sources or find_sources()
    precisions = tuple(precisions)
    sources.check(precisions)
    if iface is None:
        from ..config import load_config
        cfg = load_config()
        iface = Interface.for_shape(cfg.controller.rbf_nodes, cfg.controller.rbf_inputs)
    cc = tool(toolchain.cc)
    root = Path(build_root) if build_root is not None else BUILD_ROOT

    # every text that goes into the build, by name
    texts: dict[str, bytes] = {}
    conditionals: dict[str, list] = {}
    for f in sources.files(precisions):
        texts[f.name] = f.read_bytes()
    if instrument:
        from .coverage import instrument_source
        for p in precisions:
            name = f"dynogen_ctrl_{p}.c"
            new_text, conds = instrument_source(texts[name].decode("utf-8"), p)
            texts[name] = new_text.encode("utf-8")
            conditionals[p] = conds
    for p in precisions:
        texts[f"dynogen_harness_{p}.h"] = harness_h(p).encode()
        texts[f"dynogen_harness_{p}.c"] = harness_c(iface, p).encode()
    declarations = cdef(iface, precisions, instrument)
    includes = "".join(f'#include "dynogen_harness_{p}.h"\n' for p in precisions)
    key = _key(list(sorted(texts.items())) + [
        ("cdef", declarations.encode()), ("harness", HARNESS_VERSION.encode()),
        ("cc", compiler_version(toolchain.cc).encode()), ("flags", " ".join(toolchain.flags + HARNESS_ONLY_FLAGS).encode()),
        ("cffi", cffi.__version__.encode()), ("abi", (sysconfig.get_config_var("EXT_SUFFIX") or "").encode()),
        ("instrument", b"1" if instrument else b"0")])
    short = key[:16]
    modname = f"_dynogen_verify_{short}"
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    folder = root / short
    so_path = folder / f"{modname}{suffix}"
    done = folder / "build.json"
    reused = done.is_file() and so_path.is_file()
    if not reused:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{short}-", dir=root))
        try:
            for name, data in texts.items():
                (tmp / name).write_bytes(data)
            ffi = cffi.FFI()
            ffi.cdef(declarations)
            ffi.set_source(modname, includes + "\n")
            with contextlib.redirect_stdout(io.StringIO()):
                ffi.emit_c_code(str(tmp / f"{modname}.c"))
            py_inc = sysconfig.get_paths()["include"]
            objects = []
            c_files = [n for n in texts if n.endswith(".c")] + [f"{modname}.c"]
            for name in c_files:
                obj = tmp / (Path(name).stem + ".o")
                extra = [f"-I{py_inc}"] if name == f"{modname}.c" else []
                run_cmd([cc, *toolchain.flags, *HARNESS_ONLY_FLAGS, "-fPIC", f"-I{tmp}", *extra, "-c", str(tmp / name),
                         "-o", str(obj)])
                objects.append(str(obj))
            run_cmd([cc, "-shared", "-Wl,-Bsymbolic", *objects, "-o", str(tmp / so_path.name)])
            (tmp / "build.json").write_text(json.dumps({
                "key": key, "toolchain": toolchain.name, "compiler": compiler_version(toolchain.cc),
                "flags": list(toolchain.flags), "precisions": list(precisions),
                "instrumented": instrument, "sources": {n: hashlib.sha256(d).hexdigest()
                                                         for n, d in sorted(texts.items())},
                "conditionals": conditionals}, indent=2) + "\n")
            try:
                os.rename(tmp, folder)
            except OSError:
                if not done.is_file():       # not a concurrent identical build: retry once
                    shutil.rmtree(folder, ignore_errors=True)
                    os.rename(tmp, folder)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    if instrument and not conditionals:
        conditionals = json.loads(done.read_text())["conditionals"]
    if reused:
        try:
            os.utime(done)                 # least recently used first when pruning
        except OSError:
            pass
    else:
        prune(root)
    try:
        module = _import_module(modname, so_path)
    except ImportError as exc:
        raise BuildError(f"cannot load {so_path}: {exc}") from exc
    return Build(key, folder, toolchain, precisions, iface, sources, module.ffi, module.lib,
                 instrument, conditionals, reused)


#: build folders kept in the build root (least recently used removed first)
KEEP_BUILDS = 48


def prune(root: Path, keep: int = KEEP_BUILDS, min_age_s: float = 3600.0) -> None:
    """Remove the least recently used build folders beyond `keep` (never one used within
    the last `min_age_s`, so concurrent runs never lose a build they are loading)."""
    import time
    try:
        folders = [f for f in root.iterdir() if f.is_dir() and (f / "build.json").is_file()]
    except OSError:
        return
    folders.sort(key=lambda f: (f / "build.json").stat().st_mtime, reverse=True)
    now = time.time()
    for f in folders[keep:]:
        if now - (f / "build.json").stat().st_mtime > min_age_s:
            shutil.rmtree(f, ignore_errors=True)


def build_matrix(sources: Sources | None = None, precisions: Sequence[str] = PRECISIONS,
                 iface: Interface | None = None, toolchains: Sequence[Toolchain] = MATRIX,
                 progress=None) -> dict[str, Build]:
    """One build per toolchain of the matrix, by toolchain name."""
    out = {}
    for tc in toolchains:
        if progress:
            progress(f"building with {tc.name}")
        out[tc.name] = build(sources, tc, precisions, iface)
    return out


def python_include_flags() -> list[str]:
    return [f"-I{sysconfig.get_paths()['include']}"]


def describe() -> dict:
    """Compilers and flags, for the report."""
    out = {"flags": list(FP_FLAGS), "opt_levels": list(OPT_LEVELS), "compilers": {}}
    for cc in COMPILERS:
        try:
            out["compilers"][cc] = compiler_version(cc)
        except ToolMissing as exc:
            out["compilers"][cc] = f"missing: {exc}"
    out["python"] = sys.version.split()[0]
    return out
