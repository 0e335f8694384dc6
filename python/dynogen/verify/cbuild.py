"""Host builds of a model's generated C, loaded with cffi (API mode).

Takes a `Model`, its `Sources` and a toolchain; gives a loaded `Build` whose `run`
plays a vector set through the C in one call (`vectors.Results`).

`build(model, sources, toolchain)` compiles the model's generated C of both precisions,
the hand-written helpers (dynogen_math.c) and a small harness into one CPython extension
module per model and imports it. Everything is compiled by the toolchain's compiler
with exactly

    -std=c99 -ffp-contract=off -fno-fast-math -fno-math-errno -O<level> -fPIC

(nothing of Python's own CFLAGS), so the compiler matrix gcc/clang x -O0/-O2/-O3
really builds what it names. The extension module is cffi's API-mode module
(`FFI.set_source` + `emit_c_code`) declared by `dynogen.codegen.compilers.cffi_cdef`
from the model's signals (the one declaration of a generated API for cffi) plus the
harness prototypes (templates/harness_decls.j2): cffi checks at compile time that the
structs match the generated header field by field.

The build folder is `build/verify/<prefix>-<key>` in the repository (gitignored;
DYNOGEN_VERIFY_BUILD_DIR moves it); the key is a sha256 of the model's C prefix, every
source file's bytes, the harness text, the compiler's version banner, the flags, cffi's
version and the Python ABI. A build is reused while the key is unchanged and made in a
temporary folder renamed into place when complete, so concurrent test processes never
see half a build; beyond 64 folders the least recently used ones (unused for an hour)
are removed.

The harness (templates/harness.c.j2, per precision, from the model's signals) has
- `<prefix>_harness_run_<p>`: runs N steps over an input array, resetting the state
  where asked, and stores every output and every state element after each step
  through the generated flat views, so an open-loop comparison is one call, not N;
- `<prefix>_harness_bench_<p>`: N steps without recording (the benchmark loop);
- `<prefix>_harness_params_<p>`: the parameter struct flattened in declaration order
  (the values the C actually runs with).

`instrument=True` builds a decision-coverage variant (`instrument.instrument_source`).
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import io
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

from ..model import Model, params_in
from . import ctext
from .instrument import instrument_source
from .layout import Layout
from .sources import (C_SRC, GENERATED, HAND_WRITTEN, PRECISIONS, REPO, Sources,  # noqa: F401
                      build_folder,
                      SourcesMissing, find_sources, model_precisions)
from .vectors import Results, VectorSet, real_dtype


def _build_root() -> Path:
    return build_folder("verify", "DYNOGEN_VERIFY_BUILD_DIR")


#: build folders (gitignored); DYNOGEN_VERIFY_BUILD_DIR overrides
BUILD_ROOT = _build_root()

#: compiled into every build of the generated C (DESIGN.md, numeric-equivalence policy)
#: (-fno-math-errno: the correctly rounded sqrt is the instruction, no libm call)
FP_FLAGS = ("-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
COMPILERS = ("gcc", "clang")
OPT_LEVELS = ("-O0", "-O2", "-O3")
HARNESS_VERSION = "3"
#: added to every compile so a missing prototype (implicit int) cannot slip through;
#: a diagnostic flag only, no effect on code generation
HARNESS_ONLY_FLAGS = ("-Werror=implicit-function-declaration",)

REAL_C = ctext.REAL_C
REAL_CDEF = ctext.REAL_CDEF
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


def cdef(lay: Layout, precisions: Sequence[str], instrument: bool = False) -> str:
    """cffi declarations of the model's generated API and of the harness."""
    from dynogen.codegen.compilers import cffi_cdef

    return "".join(cffi_cdef(lay.model, lay.iface, p) + ctext.harness_cdef(lay, p, instrument)
                   for p in precisions)


@dataclass
class Build:
    """A loaded build of one model: cffi `ffi` and `lib`, its folder, key and what it was
    built from."""
    key: str
    path: Path
    toolchain: Toolchain
    precisions: tuple[str, ...]
    layout: Layout
    sources: Sources
    ffi: object
    lib: object
    instrumented: bool = False
    conditionals: dict = field(default_factory=dict)     # precision -> decisions (instrumented)
    reused: bool = False

    @property
    def model(self) -> Model:
        return self.layout.model

    @property
    def prefix(self) -> str:
        return self.layout.prefix

    def fn(self, name: str, precision: str):
        """The function `<prefix>_<name>_<precision>` of the build."""
        return getattr(self.lib, f"{self.prefix}_{name}_{precision}")

    def ctype(self, kind: str, precision: str) -> str:
        """C type name of a model struct: kind '' (instance), 'params', 'state', 'in', 'out'."""
        return f"{self.prefix}{'_' + kind if kind else ''}_{precision}_t"

    def params_pointer(self, precision: str):
        """Pointer to the compiled-in default parameters (<prefix>_params_<p>.c)."""
        return self.fn("harness_default_params", precision)()

    def new_params(self, precision: str, params: dict):
        """A parameter struct filled from SI parameters (`Model.params_from_config`
        form), each value converted to the precision as the reference's ops.const does."""
        from ..ops import float_ops
        from ..signals import flatten

        flat = flatten(self.layout.iface.params, params_in(params, float_ops(precision)))
        struct = self.ffi.new(f"{self.ctype('params', precision)} *")
        for name, value in zip(self.layout.param_elements, flat):
            _set_element(struct, name, float(value))
        return struct

    def flat_params(self, precision: str, pointer=None) -> np.ndarray:
        """The parameters a run uses (default: the compiled-in defaults), flattened."""
        flat = np.zeros(len(self.layout.param_elements), dtype=REAL_NP[precision])
        self.fn("harness_params", precision)(
            pointer if pointer is not None else self.params_pointer(precision),
            self.ffi.from_buffer(f"{REAL_CDEF[precision]}[]", flat))
        return flat

    def pointer(self, array: np.ndarray):
        ctype = {np.dtype(np.float64): "double[]", np.dtype(np.float32): "float[]",
                 np.dtype(np.uint32): "uint32_t[]", np.dtype(np.uint8): "uint8_t[]"}[array.dtype]
        return self.ffi.from_buffer(ctype, array)

    def input_rows(self, vectors: VectorSet, precision: str) -> np.ndarray:
        """The vector set's columns of the model's inputs, rounded to the precision."""
        missing = [n for n in self.layout.input_names if n not in vectors.names]
        if missing:
            raise ValueError(f"the vector set has no column for the input(s) "
                             f"{', '.join(missing)} of {self.model.name}")
        cols = [vectors.names.index(name) for name in self.layout.input_names]
        return np.ascontiguousarray(vectors.as_precision(precision)[:, cols],
                                    dtype=real_dtype(precision))

    def run(self, vectors: VectorSet, precision: str, params: dict | None = None) -> Results:
        """Outputs and state per step of the C over `vectors` (one C call).

        params: SI parameters to run with (default: the compiled-in default parameters)."""
        lay = self.layout
        pointer = self.new_params(precision, params) if params is not None \
            else self.params_pointer(precision)
        real = real_dtype(precision)
        data = self.input_rows(vectors, precision)
        n = data.shape[0]
        resets = np.ascontiguousarray(vectors.reset_mask().astype(np.uint8))
        n_real, n_u32 = len(lay.real_outputs), len(lay.u32_outputs)
        out_real = np.zeros((n, max(1, n_real)), dtype=real)
        out_u32 = np.zeros((n, max(1, n_u32)), dtype=np.uint32)
        state = np.zeros((n, max(1, len(lay.state_elements))), dtype=real)
        self.fn("harness_run", precision)(
            pointer, self.pointer(data), self.pointer(resets), n, self.pointer(out_real),
            self.pointer(out_u32), self.pointer(state))
        outputs = {}
        for name, kind in zip(lay.output_names, lay.output_kinds):
            if kind == "u":
                outputs[name] = out_u32[:, lay.u32_outputs.index(name)].copy()
            else:
                outputs[name] = out_real[:, lay.real_outputs.index(name)].copy()
        return Results(precision, lay.output_names, lay.output_kinds, lay.state_elements,
                       outputs, state[:, :len(lay.state_elements)].copy(),
                       self.flat_params(precision, pointer), lay.param_elements)

    def coverage_counts(self, precision: str) -> np.ndarray:
        """Counter pairs (false, true) per decision of an instrumented build."""
        n = int(self.fn("cov_size", precision)())
        counts = np.zeros(2 * max(1, n), dtype=np.uint64)
        self.fn("cov_read", precision)(self.ffi.from_buffer("uint64_t[]", counts))
        return counts

    def coverage_clear(self, precision: str) -> None:
        self.fn("cov_clear", precision)()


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


def build(model: Model, sources: Sources | None = None, toolchain: Toolchain = DEFAULT_TOOLCHAIN,
          precisions: Sequence[str] = PRECISIONS, layout: Layout | None = None,
          instrument: bool = False, build_root: Path | None = None, cfg=None) -> Build:
    """Compile (or reuse) and load the model's C + harness for `toolchain`.

    layout: the model's resolved signals (default: for cfg, default cfg: the shipped one).
    precisions: those of the model's precisions to build."""
    import cffi

    if not isinstance(model, Model):
        raise TypeError(f"build() takes a Model first, not {type(model).__name__}")
    sources = sources or find_sources()
    precisions = model_precisions(model, precisions)
    if not precisions:
        raise BuildError(f"model {model.name} is not generated in any of the precisions asked")
    try:
        sources.check(model, precisions)
    except SourcesMissing as exc:
        raise BuildError(str(exc)) from exc
    lay = layout if layout is not None else Layout.of(model, cfg=cfg)
    cc = tool(toolchain.cc)
    root = Path(build_root) if build_root is not None else BUILD_ROOT

    # every text that goes into the build, by name
    texts: dict[str, bytes] = {}
    conditionals: dict[str, list] = {}
    for f in sources.files(model, precisions):
        texts[f.name] = f.read_bytes()
    if instrument:
        for p in precisions:
            name = sources.source(model, p).name
            new_text, conds = instrument_source(texts[name].decode("utf-8"), p, model.c_prefix)
            texts[name] = new_text.encode("utf-8")
            conditionals[p] = conds
    for p in precisions:
        h_name, c_name = ctext.harness_names(lay, p)
        texts[h_name] = ctext.harness_h(lay, p).encode()
        texts[c_name] = ctext.harness_c(lay, p).encode()
    declarations = cdef(lay, precisions, instrument)
    includes = "".join(f'#include "{ctext.harness_names(lay, p)[0]}"\n' for p in precisions)
    key = _key(list(sorted(texts.items())) + [
        ("prefix", model.c_prefix.encode()),
        ("cdef", declarations.encode()), ("harness", HARNESS_VERSION.encode()),
        ("cc", compiler_version(toolchain.cc).encode()),
        ("flags", " ".join(toolchain.flags + HARNESS_ONLY_FLAGS).encode()),
        ("cffi", cffi.__version__.encode()),
        ("abi", (sysconfig.get_config_var("EXT_SUFFIX") or "").encode()),
        ("instrument", b"1" if instrument else b"0")])
    short = key[:16]
    modname = f"_dynogen_verify_{model.c_prefix}_{short}"
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    folder = root / f"{model.c_prefix}-{short}"
    so_path = folder / f"{modname}{suffix}"
    done = folder / "build.json"
    reused = done.is_file() and so_path.is_file()
    if not reused:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{model.c_prefix}-{short}-", dir=root))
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
                run_cmd([cc, *toolchain.flags, *HARNESS_ONLY_FLAGS, "-fPIC", f"-I{tmp}", *extra,
                         "-c", str(tmp / name), "-o", str(obj)])
                objects.append(str(obj))
            run_cmd([cc, "-shared", "-Wl,-Bsymbolic", *objects, "-o", str(tmp / so_path.name)])
            (tmp / "build.json").write_text(json.dumps({
                "key": key, "model": model.name, "c_prefix": model.c_prefix,
                "toolchain": toolchain.name, "compiler": compiler_version(toolchain.cc),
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
    return Build(key, folder, toolchain, precisions, lay, sources, module.ffi, module.lib,
                 instrument, conditionals, reused)


#: build folders kept in the build root (least recently used removed first)
KEEP_BUILDS = 64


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


def build_matrix(model: Model, sources: Sources | None = None,
                 precisions: Sequence[str] = PRECISIONS, layout: Layout | None = None,
                 toolchains: Sequence[Toolchain] = MATRIX, progress=None) -> dict[str, Build]:
    """One build of the model per toolchain of the matrix, by toolchain name."""
    out = {}
    for tc in toolchains:
        if progress:
            progress(f"{model.name}: building with {tc.name}")
        out[tc.name] = build(model, sources, tc, precisions, layout)
    return out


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
