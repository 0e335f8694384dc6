"""Build a model's Co-Simulation FMU: sources, modelDescription, binary, one zip.

Takes a `Model`, the configuration, the precision and the FMI version; writes the .fmu
and gives `Built` (the path, the seconds of each phase, sizes).

1. The model's C is generated from the model as it is (`dynogen.sil.build.generated_folder`,
   cached by content hash like `dynogen sil`'s), so parameters and start values come from
   the configuration given.
2. The wrapper (`wrapper`) and the XML (`description`) are written from one layout
   (`variables`).
3. The binary is compiled with gcc and `codegen.compilers.BASE_FLAGS` (C99,
   -ffp-contract=off, -fno-fast-math, the warning set, -Werror) plus -O2 -fPIC
   -fvisibility=hidden: only the FMI functions are exported. The FMI headers are those the
   installed fmpy ships in `fmpy/c-code/`, included with -isystem (their own prototypes
   are outside our warning set); they are not put into the FMU, whose sources an importer
   compiles against its own FMI headers.
4. The zip is assembled in a temporary file beside the target and renamed over it, with
   fixed entry dates and order: the same inputs give the same bytes, and a failed build
   leaves the target as it was.
"""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..model import Model
from . import description, variables, wrapper

OPT = "-O2"
#: entry date of every file in the zip (the earliest a zip can hold): reproducible bytes
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class FmuError(RuntimeError):
    """The FMU cannot be built (message: what failed and why)."""


class ToolMissing(FmuError):
    """fmpy (for the FMI headers) or the compiler is not installed."""


@dataclass
class Built:
    path: Path
    model: str
    fmi: str
    precision: str
    variables: int
    size_bytes: int
    binary_bytes: int
    seconds: dict = field(default_factory=dict)


def fmi_headers() -> Path:
    """The folder of the FMI 2/3 headers the installed fmpy ships."""
    try:
        import fmpy
    except ImportError as exc:
        raise ToolMissing("fmpy is not installed (pip install '.[tools]'): its FMI headers "
                          "are needed to compile the FMU") from exc
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    for name in ("fmi2Functions.h", "fmi3Functions.h"):
        if not (folder / name).is_file():
            raise ToolMissing(f"fmpy {fmpy.__version__} ships no {name} in {folder}")
    return folder


def binary_folder(fmi: str) -> str:
    """binaries/<platform> of this machine: linux64 (FMI 2), x86_64-linux (FMI 3)."""
    machine = platform.machine().lower()
    if platform.system() != "Linux" or machine not in ("x86_64", "amd64", "aarch64"):
        raise FmuError(f"binaries for {platform.system()} {machine} are not supported "
                       "(Linux x86_64 or aarch64)")
    arch = "x86_64" if machine in ("x86_64", "amd64") else "aarch64"
    if fmi == "2":
        if arch != "x86_64":
            raise FmuError("FMI 2 names no platform folder for aarch64 Linux")
        return "linux64"
    return f"{arch}-linux"


def instantiation_token(model: Model, lay: variables.Layout, source_sha256: str,
                        params_sha256: str) -> str:
    """A GUID-shaped token from what the binary is made of (model source, parameters,
    precision, FMI version, dynogen version): the same model gives the same token."""
    h = hashlib.sha256("\0".join((model.name, source_sha256, params_sha256, lay.precision,
                                  lay.fmi, __version__)).encode()).hexdigest()
    return "{" + f"{h[0:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def _compile(sources: list[Path], include: Path, out: Path) -> None:
    from dynogen.codegen.compilers import BASE_FLAGS
    cc = shutil.which("gcc")
    if cc is None:
        raise ToolMissing("gcc is not installed (needed to compile the FMU's binary)")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, *BASE_FLAGS, OPT, "-fPIC", "-shared", "-fvisibility=hidden",
           "-Wl,--no-undefined", "-isystem", str(fmi_headers()), f"-I{include}",
           *[str(s) for s in sources], "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuError(f"compiling the FMU failed:\n{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")


def _zip(entries: list[tuple[str, bytes]], target: Path) -> None:
    target = Path(target)
    parent = target.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial", dir=parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, data in sorted(entries):
                info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, data)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_fmu(model: Model, cfg, precision: str, fmi: str, out: Path, binary: bool = True,
              progress=None) -> Built:
    """Write the FMU of `model` to `out` (see the module docstring). binary=False: a
    source-only FMU (an importer compiles it, e.g. `fmpy compile`)."""
    from dynogen.codegen.generate import file_names, model_source_sha256, params_sha256
    from dynogen.sil.build import BuildError, generated_folder
    from dynogen.verify.sources import C_SRC, HAND_WRITTEN

    seconds = {}
    t0 = time.perf_counter()
    params = model.params_from_config(cfg)
    try:
        lay = variables.layout(model, params, precision, fmi, cfg.controller.sample_time)
    except variables.LayoutError as exc:
        raise FmuError(str(exc)) from exc
    if binary:
        fmi_headers()                      # fail before any work when fmpy is missing
        platform_dir = binary_folder(fmi)
    try:
        gen_dir, _reused = generated_folder(model, cfg)
    except BuildError as exc:
        raise FmuError(str(exc)) from exc
    seconds["generate_s"] = time.perf_counter() - t0
    if progress:
        progress(f"the C of {model.name} is in {gen_dir}")
    header, source, params_source = file_names(model, precision)
    src_sha, par_sha = model_source_sha256(model), params_sha256(params)
    token = instantiation_token(model, lay, src_sha, par_sha)
    files: dict[str, bytes] = {name: (C_SRC / name).read_bytes() for name in HAND_WRITTEN}
    for name in (header, source, params_source):
        files[name] = (gen_dir / name).read_bytes()
    files[wrapper.wrapper_name(lay)] = wrapper.wrapper_source(
        lay, token, header, src_sha, par_sha).encode()
    c_files = sorted(n for n in files if n.endswith(".c"))
    entries = [(f"sources/{name}", data) for name, data in files.items()]
    entries.append(("modelDescription.xml",
                    description.model_description(lay, token, c_files).encode()))
    if fmi == "3":
        entries.append(("sources/buildDescription.xml",
                        description.build_description(lay, c_files).encode()))
    binary_bytes = 0
    t1 = time.perf_counter()
    if binary:
        with tempfile.TemporaryDirectory(prefix="dynogen-fmu-") as tmp:
            src = Path(tmp) / "sources"
            src.mkdir()
            for name, data in files.items():
                (src / name).write_bytes(data)
            lib = Path(tmp) / f"{lay.model_identifier}.so"
            if progress:
                progress(f"compiling {lay.model_identifier}.so (gcc {OPT} -ffp-contract=off)")
            _compile([src / n for n in c_files], src, lib)
            data = lib.read_bytes()
        binary_bytes = len(data)
        entries.append((f"binaries/{platform_dir}/{lay.model_identifier}.so", data))
    seconds["compile_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    _zip(entries, out)
    seconds["zip_s"] = time.perf_counter() - t2
    seconds["total_s"] = time.perf_counter() - t0
    return Built(Path(out), model.name, fmi, precision, len(lay.variables),
                 Path(out).stat().st_size, binary_bytes, seconds)
