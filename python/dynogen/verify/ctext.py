"""The C text of the verification programs, rendered from the Jinja2 templates in
`dynogen/verify/templates/` (package data).

Takes a `Layout` (a model and its resolved signals) and a precision; gives the text of
- the cffi harness (`harness.h.j2`, `harness.c.j2`; its prototypes `harness_decls.j2`
  are also cffi's declarations of it),
- the coverage counters added to an instrumented source (`coverage.c.j2`),
- the standalone vector-file runner of the sanitizer builds (`vecrun.c.j2`),
- the C loop around CasADi's own generated C of the benchmark (`casadi_bench.c.j2`).
"""
from __future__ import annotations

import functools
from importlib import resources

import jinja2

from .layout import Layout

REAL_C = {"f64": "float64_t", "f32": "float32_t"}
REAL_CDEF = {"f64": "double", "f32": "float"}
REAL_BYTES = {"f64": 8, "f32": 4}
TEMPLATES = ("harness_decls.j2", "harness.h.j2", "harness.c.j2", "coverage.c.j2", "vecrun.c.j2",
             "casadi_bench.c.j2")


@functools.lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    root = resources.files("dynogen.verify").joinpath("templates")
    text = {name: root.joinpath(name).read_text("utf-8") for name in TEMPLATES}
    return jinja2.Environment(loader=jinja2.DictLoader(text), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def render(name: str, **context) -> str:
    return environment().get_template(name).render(**context)


def harness_names(lay: Layout, precision: str) -> tuple[str, str]:
    """(header, source) file names of a model's harness in one precision."""
    return f"{lay.prefix}_harness_{precision}.h", f"{lay.prefix}_harness_{precision}.c"


def context(lay: Layout, precision: str, real_type: dict = REAL_C, instrument: bool = False) -> dict:
    """What every template of one model and precision is rendered with."""
    from .sources import model_files

    header = model_files(lay.model, precision)[0]
    h_name, _ = harness_names(lay, precision)
    reals = lay.real_outputs
    return {
        "model_name": lay.model.name, "prefix": lay.prefix, "precision": precision,
        "sfx": "_" + precision, "real": real_type[precision], "header": header,
        "harness_header": h_name,
        "guard": f"{lay.model.macro_prefix}_HARNESS_{precision.upper()}_H",
        "n_in": len(lay.inputs), "n_out": len(lay.outputs), "n_real": len(reals),
        "n_u32": max(1, len(lay.u32_outputs)), "u32_outputs": lay.u32_outputs,
        "n_state": len(lay.state_elements), "n_params": len(lay.param_elements),
        "input_names": lay.input_names,
        "bench_output": reals[0] if reals else lay.u32_outputs[0],
        "instrument": instrument,
    }


def harness_cdef(lay: Layout, precision: str, instrument: bool = False) -> str:
    """cffi declarations of the harness (and of the coverage counters)."""
    return render("harness_decls.j2", **context(lay, precision, REAL_CDEF, instrument))


def harness_h(lay: Layout, precision: str) -> str:
    return render("harness.h.j2", **context(lay, precision, instrument=True))


def harness_c(lay: Layout, precision: str) -> str:
    return render("harness.c.j2", **context(lay, precision))


def coverage_c(prefix: str, precision: str, n_decisions: int) -> str:
    """Counters, hit function and read/clear API of an instrumented source."""
    return render("coverage.c.j2", prefix=prefix, sfx="_" + precision,
                  hit=coverage_hit(prefix, precision), n_decisions=n_decisions,
                  n_slots=max(1, n_decisions))


def coverage_hit(prefix: str, precision: str) -> str:
    """Name of the counting function wrapped around each decision."""
    return f"{prefix}_cov_hit_{precision}"


def vecrun_c(lay: Layout, precision: str) -> str:
    """The vector-file runner of the sanitizer builds."""
    ctx = context(lay, precision)
    rbytes = REAL_BYTES[precision]
    kinds = "".join(lay.output_kinds)
    kinds_len = len(kinds) + (-len(kinds)) % 4
    outputs, index = [], 0
    for name, kind in zip(lay.output_names, lay.output_kinds):
        outputs.append({"name": name, "u32": kind == "u", "index": index})
        index += kind == "f"
    ctx.update(rbytes=rbytes, kinds_len=kinds_len,
               kinds_padded=kinds + "\\0" * (kinds_len - len(kinds)),
               rec=len(lay.real_outputs) * rbytes + len(lay.u32_outputs) * 4
               + len(lay.state_elements) * rbytes,
               outputs=outputs)
    return render("vecrun.c.j2", **ctx)
