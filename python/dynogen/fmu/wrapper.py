"""The FMI wrapper C of a model's FMU, from the Jinja2 templates in templates/.

Takes a `variables.Layout` and the hashes of the model; gives the text of the wrapper
source, which includes the model's generated header and the FMI headers (fmi2Functions.h
or fmi3Functions.h, from the importer: fmpy's `c-code/` here). Every value the C holds is
one of the layout's variables; no C is written outside the templates.
"""
from __future__ import annotations

from importlib import resources

import jinja2

from .. import __version__
from ..codegen.emit import CTYPE, c_comment_text, c_literal
from .variables import Layout

TEMPLATES = {"2": "fmi2.c.j2", "3": "fmi3.c.j2"}


def wrapper_name(lay: Layout) -> str:
    """The wrapper's file name: `<model identifier>_fmi<version>.c`."""
    return f"{lay.model_identifier}_fmi{lay.fmi}.c"


def _env() -> jinja2.Environment:
    return jinja2.Environment(undefined=jinja2.StrictUndefined, trim_blocks=True,
                              lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def _var(v, precision: str) -> dict:
    start_c = c_literal(v.start, precision) if v.kind == "real" and v.start is not None else ""
    return {"vr": v.vr, "name": c_comment_text(v.name), "lvalue": v.lvalue, "start_c": start_c}


def wrapper_source(lay: Layout, token: str, header: str, source_sha256: str,
                   params_sha256: str) -> str:
    """The wrapper C of the layout's FMU (FMI version and precision of the layout)."""
    p = lay.precision
    text = resources.files("dynogen.fmu").joinpath("templates", TEMPLATES[lay.fmi]) \
        .read_text("utf-8")
    reals = [v for v in lay.variables if v.kind == "real"]
    params = lay.params
    first_param_vr = params[0].vr if params else len(lay.variables)
    return _env().from_string(text).render(
        version=__version__, model_name=lay.model.name, prefix=lay.model.c_prefix,
        precision=p, sfx="_" + p, real=CTYPE[p], zero=c_literal(0.0, p),
        fmi_real="Float32" if p == "f32" else "Float64", header=header, token=token,
        ts_c=c_literal(lay.ts, "f64"), ts_text=f"{lay.ts:g}",
        source_sha256=source_sha256, params_sha256=params_sha256,
        first_param_vr=first_param_vr,
        inputs=[_var(v, p) for v in lay.inputs],
        reals=[_var(v, p) for v in reals],
        settable=[_var(v, p) for v in reals if v.causality in ("input", "parameter")],
        uint32s=[_var(v, p) for v in lay.variables if v.kind == "uint32"])
