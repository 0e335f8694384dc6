"""Generate the controller's C files (per precision) and manifest.json from a configuration.

`generate(cfg, precisions)` is pure: it returns the file names and their exact text.
`write_files(files, out_dir)` puts them in place only once all of them are written.
Same inputs give byte-identical files (no dates, no machine paths, fixed orders).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi
import jinja2
import numpy as np

import dynogen
from dynogen import elementary, ops as ops_module
from dynogen.controller import adhesion_limit, input_guard, signals as sigmod, snpi_rbf

from . import emit, trace

PREFIX = "dynogen_ctrl"
PRECISION_DOC = {"f64": "IEEE binary64 (float64_t)", "f32": "IEEE binary32 (float32_t)"}
PRECISION_CHOICES = {"f64": ("f64",), "f32": ("f32",), "all": ("f64", "f32")}

# the model modules whose source the generated code depends on (fixed order)
MODEL_MODULES = (
    ("dynogen/ops.py", ops_module),
    ("dynogen/elementary.py", elementary),
    ("dynogen/controller/signals.py", sigmod),
    ("dynogen/controller/input_guard.py", input_guard),
    ("dynogen/controller/adhesion_limit.py", adhesion_limit),
    ("dynogen/controller/snpi_rbf.py", snpi_rbf),
)


class OutputError(RuntimeError):
    """The output folder cannot be written."""


def file_names(precision: str) -> tuple[str, str, str]:
    sfx = "_" + precision
    return (f"{PREFIX}{sfx}.h", f"{PREFIX}{sfx}.c", f"{PREFIX}_params{sfx}.c")


# --------------------------------------------------------------------------------------
# hashes
# --------------------------------------------------------------------------------------
def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def model_sources() -> dict[str, str]:
    """sha256 of each model source file, by its package-relative name."""
    return {name: sha256_bytes(Path(mod.__file__).read_bytes()) for name, mod in MODEL_MODULES}


def model_source_sha256() -> str:
    h = hashlib.sha256()
    for name, mod in MODEL_MODULES:
        data = Path(mod.__file__).read_bytes()
        h.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def _canonical(value):
    if isinstance(value, tuple):
        return [_canonical(v) for v in value]
    return float(value).hex()


def params_sha256(params: dict) -> str:
    """sha256 of the controller parameter values (exact, as float.hex)."""
    text = json.dumps({k: _canonical(v) for k, v in sorted(params.items())}, sort_keys=True,
                      separators=(",", ":"))
    return sha256_bytes(text.encode())


# --------------------------------------------------------------------------------------
# template context
# --------------------------------------------------------------------------------------
def _env() -> jinja2.Environment:
    text = {name: resources.files("dynogen.codegen").joinpath("templates", name).read_text("utf-8")
            for name in ("_banner.j2", "header.h.j2", "source.c.j2", "params.c.j2")}
    return jinja2.Environment(loader=jinja2.DictLoader(text), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def _doc(sig: sigmod.Signal) -> str:
    text = sig.doc or sig.name
    if sig.unit and sig.unit != "1":
        text += f" [{sig.unit}]"
    return emit.c_comment_text(text)


def _decl(sig: sigmod.Signal, precision: str) -> str:
    ctype = "uint32_t" if sig.ctype == "uint32" else emit.CTYPE[precision]
    dims = "".join(f"[{n}]" for n in sig.shape)
    return f"{ctype} {sig.name}{dims};"


def _fields(signals, precision):
    decls = [_decl(s, precision) for s in signals]
    width = max(len(d) for d in decls)
    return [{"decl": d.ljust(width), "doc": _doc(s)} for d, s in zip(decls, signals)]


def _flat_view(kind: str, count_name: str, what: str, signals, precision: str) -> dict:
    """A `<prefix>_<kind>_values` function: the real elements of a struct as one array,
    in declaration order, arrays row-major (the order of signals.flatten)."""
    reals = [s for s in signals if s.ctype != "uint32"]
    elements = list(sigmod.element_names(reals))
    return {"kind": kind, "what": what, "count": len(elements),
            "macro": f"{PREFIX.upper()}_N_{count_name}_{precision.upper()}",
            "struct": f"{PREFIX}_{kind}_{precision}_t", "elements": elements}


def _docstring_lines(text: str, start: str | None = None) -> list[str]:
    lines = text.strip("\n").splitlines()
    if start is not None:
        for i, line in enumerate(lines):
            if line.strip().startswith(start):
                lines = lines[i:]
                break
    return [emit.c_comment_text(line) for line in lines]


def _param_init(sig: sigmod.Signal, value, precision: str) -> tuple[list[str], bool]:
    uses_inf = False

    def lit(v) -> str:
        nonlocal uses_inf
        v = float(v)
        if precision == "f32":
            v = float(np.float32(v))
        text = emit.c_literal(v, precision)
        uses_inf = uses_inf or "INFINITY" in text
        return text

    if not sig.shape:
        return [f".{sig.name} = {lit(value)},"], uses_inf
    if len(sig.shape) == 1:
        return [f".{sig.name} = {{ {', '.join(lit(v) for v in value)} }},"], uses_inf
    rows = [f"    {{ {', '.join(lit(v) for v in row)} }}," for row in value]
    return [f".{sig.name} = {{"] + rows + ["},"], uses_inf


@dataclass
class Generated:
    files: dict[str, str]          # name -> text, in writing order (manifest last)
    manifest: dict
    seconds: float                 # wall time of tracing and emission


def generate(cfg, precisions=("f64", "f32")) -> Generated:
    """All files for the configuration and precisions, as text."""
    t0 = time.perf_counter()
    env = _env()
    params = snpi_rbf.params_from_config(cfg)
    common = {
        "version": dynogen.__version__,
        "model_sha256": model_source_sha256(),
        "params_sha256": params_sha256(params),
        "status_bits": [{"macro": f"DYNOGEN_STATUS_{name}", "value": value,
                         "doc": emit.c_comment_text(doc)}
                        for name, value, doc in input_guard.STATUS_BITS],
        "algorithm": _docstring_lines(snpi_rbf.__doc__ or "", "One control sample"),
        "exp_doc": _docstring_lines(elementary.__doc__ or "", "Method"),
        "prefix": PREFIX,
    }
    files: dict[str, str] = {}
    functions: dict[str, dict] = {}
    for precision in precisions:
        tc = trace.trace_controller(cfg, precision)
        int_names = {"status": {value: f"DYNOGEN_STATUS_{name}"
                                for name, value, _doc in input_guard.STATUS_BITS}}
        step = emit.emit_function(tc.step, precision, integer_names=int_names)
        reset = emit.emit_function(tc.reset, precision)
        kinds = [k for k in emit.HELPER_ORDER if k in step.local_helpers + reset.local_helpers]
        if step.uses_infinity or reset.uses_infinity:
            raise emit.CodegenError("an infinite constant in the step or reset code")
        inits, uses_inf = [], False
        for sig in tc.params:
            lines, inf = _param_init(sig, params[sig.name], precision)
            uses_inf = uses_inf or inf
            inits.append({"doc": _doc(sig), "lines": lines})
        ctx = dict(common, precision=precision, sfx="_" + precision,
                   precision_doc=PRECISION_DOC[precision],
                   guard=f"{PREFIX.upper()}_{precision.upper()}_H",
                   params_fields=_fields(tc.params, precision),
                   state_fields=_fields(tc.state, precision),
                   in_fields=_fields(tc.inputs, precision),
                   out_fields=_fields(tc.outputs, precision),
                   real_type=emit.CTYPE[precision],
                   flat_views=[_flat_view("state", "STATE", "the state", tc.state, precision),
                               _flat_view("params", "PARAMS", "the parameters", tc.params,
                                          precision),
                               _flat_view("out", "OUT_REALS", "the outputs but status",
                                          tc.outputs, precision)],
                   reset_body=reset.lines, step_body=step.lines,
                   local_helpers=[emit.helper_definition(k, precision) for k in kinds],
                   params_init=inits, uses_infinity=uses_inf)
        h_name, c_name, p_name = file_names(precision)
        files[h_name] = env.get_template("header.h.j2").render(ctx)
        files[c_name] = env.get_template("source.c.j2").render(ctx)
        files[p_name] = env.get_template("params.c.j2").render(ctx)
        for fname, em in ((f"{PREFIX}_step_{precision}", step), (f"{PREFIX}_reset_{precision}", reset)):
            functions[fname] = {
                "operations": em.n_operations,
                "operation_counts": em.op_counts,
                "selects_from_if_else": em.selects_fused,
                "integer_outputs": em.integer_outputs,
                "casadi_instructions": em.casadi_instructions,
                "casadi_operations": em.casadi_operations,
                "c_body_lines": len(em.lines),
            }
    manifest = {
        "generator": "dynogen codegen",
        "version": dynogen.__version__,
        "casadi_version": casadi.__version__,
        "model_source_sha256": common["model_sha256"],
        "model_sources": model_sources(),
        "config_sha256": sha256_bytes(cfg.source_text.encode("utf-8")),
        "parameters_sha256": common["params_sha256"],
        "precisions": list(precisions),
        "functions": functions,
        "files": {name: sha256_bytes(text.encode("utf-8")) for name, text in files.items()},
        "lines": {name: text.count("\n") for name, text in files.items()},
    }
    files["manifest.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return Generated(files, manifest, time.perf_counter() - t0)


# --------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------
def _remove_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:
        pass


def remove_other_precisions(out_dir: str | os.PathLike, precisions) -> list[Path]:
    """Remove the generated files of the precisions not in `precisions` from `out_dir`
    (left by an earlier run; manifest.json no longer lists them). Returns what was removed."""
    removed = []
    for precision in PRECISION_CHOICES["all"]:
        if precision in precisions:
            continue
        for name in file_names(precision):
            path = Path(out_dir) / name
            if path.is_file():
                try:
                    path.unlink()
                except OSError as exc:
                    raise OutputError(f"cannot remove the stale {path}: {exc.strerror or exc}") from exc
                removed.append(path)
    return removed


def write_files(files: dict[str, str], out_dir: str | os.PathLike) -> list[Path]:
    """Write all files into `out_dir`, or none of them.

    The files are first written into a temporary folder inside `out_dir` (same file
    system), then renamed into place one by one (each rename is atomic), manifest
    last. Any failure before the renames leaves `out_dir` as it was.
    """
    out = Path(out_dir)
    created = not out.exists()
    try:
        if out.exists() and not out.is_dir():
            raise NotADirectoryError(f"{out} exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        for name in files:
            target = out / name
            if target.exists() and not target.is_file():
                raise IsADirectoryError(f"{target} exists and is not a regular file")
        tmp = Path(tempfile.mkdtemp(prefix=".dynogen-codegen-", dir=out))
    except OSError as exc:
        if created:
            _remove_empty(out)
        reason = exc.strerror or str(exc)
        raise OutputError(f"cannot write to {out}: {reason}") from exc
    try:
        try:
            for name, text in files.items():
                with open(tmp / name, "w", encoding="utf-8", newline="\n") as fh:
                    fh.write(text)
                    fh.flush()
                    os.fsync(fh.fileno())
            written = []
            for name in files:
                os.replace(tmp / name, out / name)
                written.append(out / name)
        except OSError as exc:
            raise OutputError(f"cannot write to {out}: {exc.strerror or exc}") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if created:
            _remove_empty(out)
        raise
    shutil.rmtree(tmp, ignore_errors=True)
    return written
