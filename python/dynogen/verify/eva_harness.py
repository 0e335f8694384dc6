"""The Eva harness of a model's step: a main() that calls the step once from every state
and every input of a domain (templates/eva_main.c.j2).

Takes a `Layout` (the model's resolved signals), a precision, the model's parameters
and a domain; gives the C text of the harness and the list of its assertions.

Every domain gives each state element any finite value of the precision, and the
parameters the generated defaults. The inputs (`domains(lay)`):
- "accepted": each input anywhere in its declared range (`model.input_ranges`: what
  the input guard accepts; an input without one ranges over the finite line);
- "rejected:NAME": input NAME one of what the guard rejects (finite below or above its
  range, NaN, +Inf, -Inf: each its own case, kept apart by Eva), every other input
  anything (finite, NaN, +Inf, -Inf, merged into one abstract value).
Together they cover every input vector: either all inputs are accepted, or some input
is rejected, whatever the others are. Kept apart, each case lets Eva see the guard's
verdict exactly; one product of every case of every input would be 6^n states.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources

import jinja2

from ..codegen.passes.write_c import c_literal
from ..model import input_ranges
from . import ieee
from .layout import Layout
from .sources import model_files

ACCEPTED = "accepted"
REJECTED = "rejected:"
TEMPLATE = "eva_main.c.j2"

REAL_C = {"f64": "float64_t", "f32": "float32_t"}
MAX_C = {"f64": "DBL_MAX", "f32": "FLT_MAX"}
MAX = {"f64": 1.7976931348623157e308, "f32": ieee.F32_MAX}
INTERVAL = {"f64": "double", "f32": "float"}


@dataclass(frozen=True)
class Assertion:
    """A finiteness assertion after the step: its ACSL name, what it is about and its
    predicate as Frama-C's report prints it."""
    name: str
    signal: str       # "out.torque_cmd" or "state.w[2]"
    predicate: str    # "\\is_finite(out.torque_cmd)"


@dataclass(frozen=True)
class Harness:
    text: str
    assertions: tuple[Assertion, ...]
    file_name: str


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    text = resources.files("dynogen.verify").joinpath("templates", TEMPLATE).read_text("utf-8")
    return jinja2.Environment(loader=jinja2.DictLoader({TEMPLATE: text}),
                              undefined=jinja2.StrictUndefined, trim_blocks=True,
                              lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def _interval(lo: float, hi: float, precision: str) -> str:
    return f"Frama_C_{INTERVAL[precision]}_interval({_lit(lo, precision)}, {_lit(hi, precision)})"


def _lit(x: float, precision: str) -> str:
    if x == MAX[precision]:
        return MAX_C[precision]
    if x == -MAX[precision]:
        return "-" + MAX_C[precision]
    return c_literal(x, precision)


def _range(lo: float, hi: float, precision: str) -> tuple[float, float]:
    """[lo, hi] rounded to the precision as the generated guard compares, within the
    finite values."""
    top = MAX[precision]
    lo_p = -top if lo == -math.inf else max(ieee.round_to(lo, precision), -top)
    hi_p = top if hi == math.inf else min(ieee.round_to(hi, precision), top)
    return lo_p, hi_p


def _special(precision: str) -> list[dict]:
    real = REAL_C[precision]
    return [{"label": "NaN", "expr": f"({real})NAN"},
            {"label": "+Inf", "expr": f"({real})INFINITY"},
            {"label": "-Inf", "expr": f"-({real})INFINITY"}]


def accepted_cases(lo: float, hi: float, precision: str) -> list[dict]:
    """The input anywhere in its range [lo, hi] (binary64 values)."""
    lo_p, hi_p = _range(lo, hi, precision)
    return [{"label": f"in [{lo_p!r}, {hi_p!r}]", "expr": _interval(lo_p, hi_p, precision)}]


def rejected_cases(lo: float, hi: float, precision: str) -> list[dict]:
    """What the guard rejects of an input with range [lo, hi]: finite below, finite
    above (where the range leaves room), NaN, +Inf, -Inf."""
    top = MAX[precision]
    lo_p, hi_p = _range(lo, hi, precision)
    cases = []
    if lo_p > -top:
        below = ieee.next_after(lo_p, -math.inf, precision)
        cases.append({"label": f"finite below {lo_p!r}", "expr": _interval(-top, below, precision)})
    if hi_p < top:
        above = ieee.next_after(hi_p, math.inf, precision)
        cases.append({"label": f"finite above {hi_p!r}", "expr": _interval(above, top, precision)})
    return cases + _special(precision)


def any_cases(precision: str) -> list[dict]:
    """Any value of the precision: finite, NaN, +Inf, -Inf."""
    top = MAX[precision]
    return [{"label": "any finite", "expr": _interval(-top, top, precision)}] + _special(precision)


def domains(lay: Layout) -> list[str]:
    return [ACCEPTED] + [REJECTED + name for name in lay.input_names]


def _inputs(lay: Layout, precision: str, params: dict, domain: str) -> list[dict]:
    """Per input in assignment order: name, cases, and whether Eva merges its cases (the
    rejected input comes last, its cases kept apart)."""
    ranges = input_ranges(lay.model, params)
    if domain == ACCEPTED:
        return [{"name": n, "cases": accepted_cases(*ranges[n], precision), "merge": False}
                for n in lay.input_names]
    if not domain.startswith(REJECTED) or domain[len(REJECTED):] not in lay.input_names:
        raise ValueError(f"domain {domain!r}: not one of {domains(lay)}")
    bad = domain[len(REJECTED):]
    others = [{"name": n, "cases": any_cases(precision), "merge": True}
              for n in lay.input_names if n != bad]
    return others + [{"name": bad, "cases": rejected_cases(*ranges[bad], precision),
                      "merge": False}]


def file_name(lay: Layout, precision: str, domain: str) -> str:
    return f"{lay.prefix}_eva_{domain.replace(':', '_')}_{precision}.c"


def render(lay: Layout, precision: str, params: dict, domain: str) -> Harness:
    """The harness of one model, precision and domain."""
    inputs = _inputs(lay, precision, params, domain)
    state_u32 = {s.name for s in lay.iface.state if s.ctype == "uint32"}
    state = [{"name": el, "u32": el.split("[")[0] in state_u32} for el in lay.state_elements]
    reals = list(lay.real_outputs)
    text = _environment().get_template(TEMPLATE).render(
        model_name=lay.model.name, prefix=lay.prefix, precision=precision,
        sfx="_" + precision, real=REAL_C[precision], header=model_files(lay.model, precision)[0],
        interval=INTERVAL[precision], max=MAX_C[precision], domain=domain,
        n_state=len(state), state=state, inputs=inputs, real_outputs=reals)
    assertions = [Assertion(f"dynogen_finite_out_{i}", f"out.{n}", f"\\is_finite(out.{n})")
                  for i, n in enumerate(reals)]
    assertions += [Assertion(f"dynogen_finite_state_{i}", f"state.{lv['name']}",
                             f"\\is_finite(S.state.{lv['name']})")
                   for i, lv in enumerate(state) if not lv["u32"]]
    return Harness(text, tuple(assertions), file_name(lay, precision, domain))
