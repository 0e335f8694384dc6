"""The C scheduler of the SIL executable, rendered from the schedule of `scenarios.simulate`.

Takes the controller model, its precision and the parameters of every instance; gives
the `Plan` of the run: per instance of `SCHEDULE` (in its order) the model, precision,
parameter elements (their offsets in the one parameter file), the input assignments
from its sources, the outputs it must keep for the next sample ("@prev"), and per trace
column of `COLUMN_SOURCES` the C expression that reads it; and `Plan.c_text()`, the
text of templates/sil.c.j2. Nothing here names a signal: every name comes from
simulate's tables and the models' declarations.

Two instances of one model and precision are stepped as one pair (`Unit`, with the
pair step of `codegen.lanes`) at the place of the first when the second's sources of
the sample are all stepped before that place (`pair_units`): the sides of the bench.
Each lane computes its instance's bits, so the trace is the same with or without pairs.

Sources "inst.signal" read the instance's outputs of this sample (`O_<inst>.signal`),
"inst.signal@prev" those of the previous sample (`P_<inst>.signal`, set after reset to
the reset state's element of the same name, as simulate does), numbers are constants
(C99 hexadecimal literals, exact). Values cross a precision boundary by an explicit C
conversion: float64 -> float32 rounds to nearest at the controller's inputs (what the
firmware does), float32 -> float64 is exact at its outputs; uint32 outputs (status
words) are converted to float64 for the trace, as simulate's rows hold them.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from importlib import resources

import jinja2

from .. import __version__
from ..model import Model
from ..scenarios import simulate as sim
from ..verify.layout import Layout

REAL_C = {"f64": "float64_t", "f32": "float32_t"}


class PlanError(ValueError):
    """The schedule cannot be turned into C (a missing source, an unknown signal)."""


@dataclass
class Instance:
    name: str
    model: Model
    precision: str
    layout: Layout
    param_offset: int
    params: list = field(default_factory=list)       # (element, index in the file)
    inputs: list = field(default_factory=list)       # (field, C expression)
    prev: list = field(default_factory=list)         # output names kept for the next sample

    @property
    def prefix(self) -> str:
        return self.model.c_prefix

    @property
    def sfx(self) -> str:
        return "_" + self.precision

    @property
    def real(self) -> str:
        return REAL_C[self.precision]

    def output_type(self, signal: str) -> str:
        for s in self.layout.outputs:
            if s.name == signal:
                if s.shape:
                    raise PlanError(f"{self.name}.{signal} is an array, not a signal")
                return "uint32_t" if s.ctype == "uint32" else self.real
        raise PlanError(f"{self.name} ({self.model.name}) has no output {signal!r}: "
                        f"it has {', '.join(self.layout.output_names)}")


@dataclass
class Unit:
    """One call of the sample: an instance's step, or two instances' pair step."""
    instances: list

    @property
    def pair(self) -> bool:
        return len(self.instances) == 2

    @property
    def name(self) -> str:
        return "_".join(i.name for i in self.instances)

    @property
    def label(self) -> str:
        return "+".join(i.name for i in self.instances)


@dataclass
class Plan:
    instances: list
    columns: list                                    # (column name, C expression)
    n_params: int
    units: list = field(default_factory=list)

    def template_context(self) -> dict:
        from dynogen.codegen.generate import file_names
        from dynogen.codegen.lanes import file_names as pair_names
        headers = []
        for inst in self.instances:
            h = file_names(inst.model, inst.precision)[0]
            if h not in headers:
                headers.append(h)
        for model, p in self.pair_model_precisions():
            headers.append(pair_names(model, p)[0])
        units = [{"name": u.name, "label": u.label, "pair": u.pair,
                  "names": [i.name for i in u.instances], "prefix": u.instances[0].prefix,
                  "sfx": u.instances[0].sfx, "instances": [_view(i) for i in u.instances]}
                 for u in self.units]
        return {"version": __version__, "instances": [_view(i) for i in self.instances],
                "units": units, "columns": self.columns, "n_params": self.n_params,
                "headers": headers}

    def c_text(self) -> str:
        return _environment().get_template("sil.c.j2").render(**self.template_context())

    def pair_model_precisions(self) -> list[tuple[Model, str]]:
        """(model, precision) of the pair steps the executable links, each once."""
        out = []
        for u in self.units:
            key = (u.instances[0].model, u.instances[0].precision)
            if u.pair and key not in out:
                out.append(key)
        return out

    def model_precisions(self) -> list[tuple[Model, str]]:
        """(model, precision) of the generated C the executable links, each once."""
        out = []
        for inst in self.instances:
            if (inst.model, inst.precision) not in out:
                out.append((inst.model, inst.precision))
        return out


def _view(i: Instance) -> dict:
    return {"name": i.name, "model": i.model.name, "prefix": i.prefix, "sfx": i.sfx,
            "real": i.real, "precision": i.precision, "params": i.params,
            "inputs": i.inputs, "prev": i.prev}


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    text = resources.files("dynogen.sil").joinpath("templates", "sil.c.j2").read_text("utf-8")
    return jinja2.Environment(loader=jinja2.DictLoader({"sil.c.j2": text}),
                              undefined=jinja2.StrictUndefined, trim_blocks=True,
                              lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def _literal(value: float, real: str) -> str:
    if not math.isfinite(value):
        raise PlanError(f"constant source {value!r} is not finite")
    text = float(value).hex()
    return text if real == "float64_t" else f"({real}){text}"


def _convert(expr: str, have: str, want: str) -> str:
    return expr if have == want else f"({want})({expr})"


def pair_units(instances: list, reads: dict[str, set[str]]) -> list[Unit]:
    """The schedule's instances as step units: a later instance joins an earlier one of
    the same model and precision when every instance whose outputs of the sample it
    reads (`reads`) comes before the earlier one; otherwise each is stepped alone."""
    place = {inst.name: k for k, inst in enumerate(instances)}   # where each is stepped
    units: list[Unit] = []
    placed: set[str] = set()
    for k, a in enumerate(instances):
        if a.name in placed:
            continue
        unit = Unit([a])
        placed.add(a.name)
        for b in instances[k + 1:]:
            if (b.name not in placed and b.model is a.model and b.precision == a.precision
                    and all(place[src] < k for src in reads[b.name])):
                unit.instances.append(b)
                placed.add(b.name)
                place[b.name] = k
                break
        units.append(unit)
    return units


def plan(controller: Model, precision: str, params: dict[str, dict], pairs: bool = True,
         schedule: tuple = sim.SCHEDULE) -> Plan:
    """The plan of a run: `params` maps every instance of the schedule (`sim.SCHEDULE`,
    or `sim.FAULT_SCHEDULE` with its injectors) to its SI parameters (`sim.plant_params`,
    the controller's `params_from_config`); `pairs`: step the sides as pairs
    (`pair_units`), else every instance alone."""
    if precision not in controller.precisions:
        raise PlanError(f"{controller.name} is not generated in {precision}")
    instances: dict[str, Instance] = {}
    offset = 0
    for name, model_name, _wiring in schedule:
        if model_name == sim.CONTROLLER:
            model, p = controller, precision
        else:
            model = sim.model_named(model_name)
            p = "f64"
        if p not in model.precisions:
            raise PlanError(f"model {model.name} is not generated in {p}")
        lay = Layout.of(model, params[name])
        inst = Instance(name, model, p, lay, offset)
        inst.params = [(e, offset + j) for j, e in enumerate(lay.param_elements)]
        offset += len(lay.param_elements)
        instances[name] = inst

    reads: dict[str, set[str]] = {name: set() for name in instances}

    def source(src, stepped: set[str], reader: str | None = None) -> tuple[str, str]:
        """(C expression, C type) of a source."""
        inst, signal, previous = sim._source(src)
        if inst is None:
            return float(signal).hex(), "float64_t"
        if inst not in instances:
            raise PlanError(f"source {src!r}: no instance {inst!r} in the schedule")
        owner = instances[inst]
        ctype = owner.output_type(signal)
        if previous:
            if signal not in owner.layout.state_elements:
                raise PlanError(f"source {src!r}: {owner.model.name} has no state element "
                                f"{signal!r} to start the previous sample from")
            if signal not in owner.prev:
                owner.prev.append(signal)
            return f"P_{inst}.{signal}", ctype
        if inst not in stepped:
            raise PlanError(f"source {src!r}: {inst} is not stepped before its reader")
        if reader is not None:
            reads[reader].add(inst)
        return f"O_{inst}.{signal}", ctype

    stepped: set[str] = set()
    for name, _model, wiring in schedule:
        inst = instances[name]
        for sig in inst.layout.input_names:
            if sig not in wiring:
                raise PlanError(f"input {name}.{sig} of {inst.model.name} has no source in "
                                "the schedule")
            src = wiring[sig]
            if not isinstance(src, str):
                inst.inputs.append((sig, _literal(src, inst.real)))
                continue
            expr, ctype = source(src, stepped, name)
            inst.inputs.append((sig, _convert(expr, ctype, inst.real)))
        stepped.add(name)
    columns = []
    for col in sim.COLUMNS:
        expr, ctype = source(sim.COLUMN_SOURCES[col], stepped)
        columns.append((col, _convert(expr, ctype, "float64_t")))
    ordered = list(instances.values())
    units = pair_units(ordered, reads) if pairs else [Unit([i]) for i in ordered]
    return Plan(ordered, columns, offset, units)
