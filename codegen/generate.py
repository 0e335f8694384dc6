"""Generate the C files of models (per precision) and manifest.json from a configuration.

`generate(cfg, models, precisions)` is pure: it returns the file names and their exact
text. `write_files(files, out_dir)` puts them in place only once all of them are
written. Same inputs give byte-identical files (no dates, no machine paths, fixed
orders). Every model of the registry goes through the same code: the model's
description (`dynogen.model.Model`) is all this module knows of it.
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
from typing import Iterable, Sequence

import casadi
import jinja2
import numpy as np

import dynogen
from dynogen import elementary, ops as ops_module, signals as sigmod
from dynogen.model import Model, module_relative_name

from . import emit, trace

PRECISION_DOC = {"f64": "IEEE binary64 (float64_t)", "f32": "IEEE binary32 (float32_t)"}
PRECISION_CHOICES = {"f64": ("f64",), "f32": ("f32",), "all": ("f64", "f32")}

#: modules every generated model depends on, before the model's own traced modules
COMMON_MODULES = (ops_module, sigmod)


class OutputError(RuntimeError):
    """The output folder cannot be written."""


def file_names(model: Model, precision: str) -> tuple[str, str, str]:
    sfx = "_" + precision
    prefix = model.c_prefix
    return (f"{prefix}{sfx}.h", f"{prefix}{sfx}.c", f"{prefix}_params{sfx}.c")


def precisions_of(model: Model, precisions: Iterable[str]) -> tuple[str, ...]:
    """The asked precisions the model is generated in."""
    return tuple(p for p in precisions if p in model.precisions)


# --------------------------------------------------------------------------------------
# hashes
# --------------------------------------------------------------------------------------
def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _source_modules(model: Model):
    seen, out = set(), []
    for mod in COMMON_MODULES + tuple(model.traced_modules):
        if mod.__name__ not in seen:
            seen.add(mod.__name__)
            out.append((module_relative_name(mod), mod))
    return out


def model_sources(model: Model) -> dict[str, str]:
    """sha256 of each source file of the model, by its package-relative name."""
    return {name: sha256_bytes(Path(mod.__file__).read_bytes())
            for name, mod in _source_modules(model)}


def model_source_sha256(model: Model) -> str:
    h = hashlib.sha256()
    for name, mod in _source_modules(model):
        data = Path(mod.__file__).read_bytes()
        h.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def _canonical(value):
    if isinstance(value, (tuple, list)):
        return [_canonical(v) for v in value]
    return float(value).hex()


def params_sha256(params: dict) -> str:
    """sha256 of the parameter values (exact, as float.hex)."""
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


def _flat_view(model: Model, kind: str, count_name: str, what: str, signals,
               precision: str) -> dict:
    """A `<prefix>_<kind>_values` function: the real elements of a struct as one array,
    in declaration order, arrays row-major (the order of signals.flatten)."""
    reals = [s for s in signals if s.ctype != "uint32"]
    elements = list(sigmod.element_names(reals))
    return {"kind": kind, "what": what, "count": len(elements),
            "macro": f"{model.macro_prefix}_N_{count_name}_{precision.upper()}",
            "struct": f"{model.c_prefix}_{kind}_{precision}_t", "elements": elements}


def _docstring_lines(text: str, start: str | None = None) -> list[str]:
    lines = text.strip("\n").splitlines()
    if start is not None:
        for i, line in enumerate(lines):
            if line.strip().startswith(start):
                lines = lines[i:]
                break
    return [emit.c_comment_text(line) for line in lines]


def _first_line(fn) -> str:
    doc = (getattr(fn, "__doc__", None) or "").strip()
    return emit.c_comment_text(doc.splitlines()[0]) if doc else ""


def _function_name(fn) -> str:
    """'snpi_rbf.step' of a model function, for comments."""
    module = getattr(fn, "__module__", "") or ""
    return f"{module.rsplit('.', 1)[-1]}.{getattr(fn, '__name__', 'step')}"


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


def _uses_module(emitted: Sequence[trace.TracedFunction], short: str) -> bool:
    return any(frame[0] == short for tf in emitted for origin in tf.origins.values()
               for frame in origin.stack)


@dataclass
class Generated:
    files: dict[str, str]          # name -> text, in writing order (manifest last)
    manifest: dict
    seconds: float                 # wall time of tracing and emission
    model_seconds: dict[str, float]  # the same per model


def _generate_model(env, cfg, model: Model, precisions, files: dict) -> tuple[dict, float]:
    """Write the files of one model into `files`; return its manifest entry and the
    seconds its tracing and emission took."""
    t0 = time.perf_counter()
    params = model.params_from_config(cfg)
    step_name, init_name = _function_name(model.step), _function_name(model.initial_state)
    common = {
        "version": dynogen.__version__,
        "model_name": model.name,
        "title": emit.c_comment_text(model.title or (model.doc[:1].upper() + model.doc[1:])),
        "model_sha256": model_source_sha256(model),
        "params_sha256": params_sha256(params),
        "status_output": model.status_output,
        "status_bits": [{"macro": model.status_macro(bit), "value": bit.value,
                         "doc": emit.c_comment_text(bit.doc)} for bit in model.status_bits],
        "algorithm": _docstring_lines(model.algorithm),
        "step_source": step_name, "init_source": init_name,
        "params_source": _function_name(model.params_from_config),
        "step_file": step_name.split(".")[0] + ".py",
        "init_doc": _first_line(model.initial_state),
        "prefix": model.c_prefix,
        "macro_prefix": model.macro_prefix,
    }
    int_names = {model.status_output: {bit.value: model.status_macro(bit)
                                       for bit in model.status_bits}} if model.status_bits else {}
    functions: dict[str, dict] = {}
    names: list[str] = []
    for precision in precisions:
        tm = trace.trace_model(model, cfg, precision)
        step = emit.emit_function(tm.step, precision, integer_names=int_names)
        reset = emit.emit_function(tm.reset, precision)
        if step.uses_infinity or reset.uses_infinity:
            raise emit.CodegenError(f"{model.name}: an infinite constant in the step or reset code")
        inits, uses_inf = [], False
        for sig in tm.params:
            lines, inf = _param_init(sig, params[sig.name], precision)
            uses_inf = uses_inf or inf
            inits.append({"doc": _doc(sig), "lines": lines})
        uses_exp = _uses_module((tm.step, tm.reset), "elementary")
        ctx = dict(common, precision=precision, sfx="_" + precision,
                   precision_doc=PRECISION_DOC[precision],
                   guard=f"{model.macro_prefix}_{precision.upper()}_H",
                   params_fields=_fields(tm.params, precision),
                   state_fields=_fields(tm.state, precision),
                   in_fields=_fields(tm.inputs, precision),
                   out_fields=_fields(tm.outputs, precision),
                   real_type=emit.CTYPE[precision],
                   flat_views=[_flat_view(model, "state", "STATE", "the state", tm.state, precision),
                               _flat_view(model, "params", "PARAMS", "the parameters", tm.params,
                                          precision),
                               _flat_view(model, "out", "OUT_REALS",
                                          "the outputs but " + ", ".join(
                                              s.name for s in tm.outputs if s.ctype == "uint32")
                                          if any(s.ctype == "uint32" for s in tm.outputs)
                                          else "the outputs", tm.outputs, precision)],
                   in_view=_flat_view(model, "in", "IN", "the inputs", tm.inputs, precision),
                   exp_doc=_docstring_lines(elementary.__doc__ or "", "Method") if uses_exp else [],
                   reset_body=reset.lines, step_body=step.lines,
                   params_init=inits, uses_infinity=uses_inf)
        h_name, c_name, p_name = file_names(model, precision)
        files[h_name] = env.get_template("header.h.j2").render(ctx)
        files[c_name] = env.get_template("source.c.j2").render(ctx)
        files[p_name] = env.get_template("params.c.j2").render(ctx)
        names += [h_name, c_name, p_name]
        for fname, em in ((f"{model.c_prefix}_step_{precision}", step),
                          (f"{model.c_prefix}_reset_{precision}", reset)):
            functions[fname] = {
                "operations": em.n_operations,
                "operation_counts": em.op_counts,
                "selects_from_if_else": em.selects_fused,
                "integer_outputs": em.integer_outputs,
                "casadi_instructions": em.casadi_instructions,
                "casadi_operations": em.casadi_operations,
                "c_body_lines": len(em.lines),
            }
    return {
        "c_prefix": model.c_prefix,
        "role": model.role,
        "doc": model.doc,
        "precisions": list(precisions),
        "model_source_sha256": common["model_sha256"],
        "model_sources": model_sources(model),
        "parameters_sha256": common["params_sha256"],
        "functions": functions,
        "files": names,
    }, time.perf_counter() - t0


def generate(cfg, models: Sequence[Model], precisions=("f64", "f32")) -> Generated:
    """All files of the models for the configuration and precisions, as text.

    A model is generated in the asked precisions it declares (`Model.precisions`).
    """
    t0 = time.perf_counter()
    env = _env()
    files: dict[str, str] = {}
    entries: dict[str, dict] = {}
    seconds: dict[str, float] = {}
    for model in models:
        entries[model.name], seconds[model.name] = _generate_model(
            env, cfg, model, precisions_of(model, precisions), files)
    manifest = {
        "generator": "dynogen codegen",
        "version": dynogen.__version__,
        "casadi_version": casadi.__version__,
        "config_sha256": sha256_bytes(cfg.source_text.encode("utf-8")),
        "precisions": list(precisions),
        "models": entries,
        "files": {name: sha256_bytes(text.encode("utf-8")) for name, text in files.items()},
        "lines": {name: text.count("\n") for name, text in files.items()},
    }
    files["manifest.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return Generated(files, manifest, time.perf_counter() - t0, seconds)


# --------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------
def _remove_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:
        pass


def remove_stale(out_dir: str | os.PathLike, generated: Iterable[str],
                 models: Sequence[Model]) -> list[Path]:
    """Remove from `out_dir` the generated files of `models` (any precision) that are not
    in `generated` (left by an earlier run; manifest.json no longer lists them), so the
    folder holds exactly what the manifest lists. Returns what was removed."""
    keep = set(generated)
    removed = []
    for model in models:
        for precision in PRECISION_CHOICES["all"]:
            for name in file_names(model, precision):
                path = Path(out_dir) / name
                if name in keep or not path.is_file():
                    continue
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
