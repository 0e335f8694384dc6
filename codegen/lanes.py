"""Pair steps for the host's SIL loop: two instances of a model stepped as one.

Takes a model, the configuration and a precision. Gives the text of
`<prefix>_x2_<p>.h` and `.c`: the pair struct (both instances' state and parameters,
as pairs in the model's flat element order), `<prefix>_x2_pack_<p>` (one lane from an
initialised scalar instance) and `<prefix>_x2_step_<p>` (one step of both lanes; inputs
from, outputs to, the instances' own structs), its body written by
`passes.write_lanes` from the same traced graph as the target C, so each lane computes
the bits of `<prefix>_step_<p>` (that pass's docstring says why).

Host only: c_src/dynogen_lanes.h uses compiler vector extensions. `dynogen sil` steps
two instances of one model at one point of its schedule this way (`sil.harness`), so
the two sides of the bench (controllers, bench halves) share each vector operation.
"""
from __future__ import annotations

import functools
from importlib import resources

import jinja2

from . import trace
from .passes.fuse_selects import fuse_selects
from .passes.ir import element_lists
from .passes.ssa import to_ssa
from .passes.type_values import type_values
from .passes.write_c import CTYPE
from .passes.write_lanes import LANE_TYPE, write_lanes_body

HEADER = "dynogen_lanes.h"


def file_names(model, precision: str) -> tuple[str, str]:
    return (f"{model.c_prefix}_x2_{precision}.h", f"{model.c_prefix}_x2_{precision}.c")


@functools.lru_cache(maxsize=1)
def _env() -> jinja2.Environment:
    text = {name: resources.files("dynogen.codegen").joinpath("templates", name).read_text("utf-8")
            for name in ("lanes.h.j2", "lanes.c.j2")}
    return jinja2.Environment(loader=jinja2.DictLoader(text), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def lanes_files(model, cfg, precision: str) -> dict[str, str]:
    """{file name: text} of the model's pair step in `precision`."""
    from .. import __version__
    from .generate import file_names as scalar_names
    tm = trace.trace_model(model, cfg, precision)
    tf = tm.step
    ins, outs = element_lists(tf.in_signals), element_lists(tf.out_signals)
    ssa = to_ssa(tf)
    fuse_selects(ssa)
    type_values(ssa, precision)
    body, counts = write_lanes_body(ssa, ins, outs, precision)
    n_state = len(ins[0][1])
    n_params = len(ins[2][1])
    h_name, c_name = file_names(model, precision)
    upper = model.c_prefix.upper()
    sfx = "_" + precision
    ctx = dict(version=__version__, model=model.name, prefix=model.c_prefix, sfx=sfx,
               upper=upper, P=precision.upper(), real=CTYPE[precision],
               vtype=LANE_TYPE[precision], lanes_header=HEADER,
               scalar_header=scalar_names(model, precision)[0], header=h_name,
               n_state=n_state, n_params=n_params, body=body,
               n_operations=sum(counts.values()))
    env = _env()
    return {h_name: env.get_template("lanes.h.j2").render(ctx),
            c_name: env.get_template("lanes.c.j2").render(ctx)}
