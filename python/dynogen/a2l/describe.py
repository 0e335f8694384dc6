"""The objects of a firmware image's A2L, from the model's signal declarations.

Takes: an `Image` (model, precision, records) and the bench configuration. Gives:
the template context of templates/a2l.j2: CHARACTERISTICs (the parameters, limits
from the configuration's validated ranges, `dynogen.a2l.limits`), MEASUREMENTs (the
state; the inputs, outputs, status bits and step count where the image keeps them),
one COMPU_METHOD per unit, the status flag table, record layouts, GROUPs per role,
and the XCP slave's IF_DATA numbers. Addresses are left 0: a2ltool fills them, with
the data types and dimensions checked, from the image's DWARF (`dynogen.a2l.link`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .. import __version__
from ..signals import Signal
from . import xcp_slave
from .image import Image
from .limits import parameter_limits

#: A2L data type and its range, per C type of a signal
DATATYPES = {
    ("real", "f32"): ("FLOAT32_IEEE", -3.4028234663852886e38, 3.4028234663852886e38),
    ("real", "f64"): ("FLOAT64_IEEE", -1.7976931348623157e308, 1.7976931348623157e308),
    ("uint32", "f32"): ("ULONG", 0.0, 4294967295.0),
    ("uint32", "f64"): ("ULONG", 0.0, 4294967295.0),
}

#: record -> (object name prefix, group, description of the group)
RECORDS = {
    "params": ("params", "parameters", "controller parameters (calibration)"),
    "state": ("state", "state", "controller state after the last step"),
    "inputs": ("inputs", "inputs", "inputs of the last control step"),
    "outputs": ("outputs", "outputs", "outputs of the last control step"),
}

FLAG_METHOD = "CM_flag"
FLAG_TABLE = "CV_flag"
COUNT_METHOD = "CM_count"


@dataclass(frozen=True)
class A2lObject:
    name: str
    description: str
    datatype: str
    layout: str           # record layout (CHARACTERISTICs)
    method: str           # COMPU_METHOD
    lower: str
    upper: str
    dims: tuple[int, ...]
    symbol: str
    bit_mask: int = 0


def a2l_string(text: str) -> str:
    """Text for an A2L string literal."""
    return text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ")


def number(value: float) -> str:
    return repr(float(value))


def method_name(unit: str) -> str:
    """COMPU_METHOD name of a unit: CM_ and the unit with * / ^ spelled out."""
    spelled = unit.replace("*", "_").replace("/", "_per_").replace("^", "")
    spelled = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", spelled)).strip("_")
    return "CM_" + (spelled or "1")


def _describe(sig: Signal) -> str:
    doc = sig.doc or sig.name
    return a2l_string(f"{doc} [{sig.unit}]")


def _limits(elements: list, lo_type: float, hi_type: float) -> tuple[str, str]:
    if not elements or any(e is None for e in elements):
        return number(lo_type), number(hi_type)
    lo = max(lo_type, min(e[0] for e in elements))
    hi = min(hi_type, max(e[1] for e in elements))
    return number(lo), number(hi)


def _objects(record: str, symbol: str, signals, precision: str, limits=None) -> list[A2lObject]:
    prefix = RECORDS[record][0]
    out, flat = [], 0
    for sig in signals:
        datatype, lo, hi = DATATYPES[(sig.ctype, precision)]
        n = sig.size
        if limits is not None:
            lower, upper = _limits(limits[flat:flat + n], lo, hi)
        else:
            lower, upper = number(lo), number(hi)
        flat += n
        method = COUNT_METHOD if sig.ctype == "uint32" else method_name(sig.unit)
        out.append(A2lObject(f"{prefix}.{sig.name}", _describe(sig), datatype,
                             f"RL_{datatype}", method, lower, upper, tuple(sig.shape),
                             f"{symbol}.{sig.name}"))
    return out


def _status_bits(image: Image, symbol: str) -> list[A2lObject]:
    model = image.model
    if not model.status_bits or "outputs" not in image.records:
        return []
    return [A2lObject(f"outputs.{model.status_output}.{bit.name}",
                      a2l_string(f"{bit.doc} (bit {model.status_macro(bit)})"), "ULONG",
                      "", FLAG_METHOD, "0.0", "1.0", (),
                      f"{symbol}.{model.status_output}", bit.value)
            for bit in model.status_bits]


def describe(image: Image, cfg) -> dict:
    """The template context of the image's A2L."""
    model, precision = image.model, image.precision
    params = model.params_from_config(cfg)
    iface = model.interface(params)
    instance = image.symbol("instance")
    characteristics = _objects("params", f"{instance}.params", iface.params, precision,
                               parameter_limits(model, cfg))
    groups = {"parameters": [c.name for c in characteristics]}
    measurements = _objects("state", f"{instance}.state", iface.state, precision)
    groups["state"] = [m.name for m in measurements]
    for record, signals in (("inputs", iface.inputs), ("outputs", iface.outputs)):
        if record in image.records:
            objs = _objects(record, image.symbol(record), signals, precision)
            measurements += objs
            groups[RECORDS[record][1]] = [m.name for m in objs]
    flags = _status_bits(image, image.symbol("outputs"))
    if flags:
        measurements += flags
        groups["status"] = [m.name for m in flags]
    if "steps" in image.records:
        measurements.append(A2lObject("steps", "control steps run since reset", "ULONG", "",
                                      COUNT_METHOD, "0.0", "4294967295.0", (),
                                      image.symbol("steps")))
        groups.setdefault("outputs", []).append("steps")
    units = sorted({s.unit for s in (*iface.params, *iface.state, *iface.inputs,
                                     *iface.outputs) if s.ctype == "real"})
    names = [method_name(u) for u in units]
    if len(set(names)) != len(names):
        raise ValueError(f"model {model.name}: two units give the same COMPU_METHOD name "
                         f"({', '.join(units)})")
    used = {o.method for o in (*characteristics, *measurements)}
    ts = params.get("ts")
    cycle, unit = xcp_slave.event_cycle(float(ts)) if ts is not None else (0, 0)
    group_docs = {g: d for _, g, d in RECORDS.values()}
    group_docs["status"] = f"flags of the status word {model.status_output}"
    return {
        "generator": f"dynogen {__version__} (dynogen a2l)",
        "project": model.c_prefix,
        "module": f"{model.c_prefix}_{precision}",
        "title": a2l_string(model.title or model.doc),
        "model": model.name,
        "precision": precision,
        "has_xcp": image.has_xcp,
        "characteristics": characteristics,
        "measurements": measurements,
        "methods": [(method_name(u), a2l_string(u)) for u in units
                    if method_name(u) in used],
        "count_method": COUNT_METHOD if COUNT_METHOD in used else None,
        "flag_method": FLAG_METHOD if FLAG_METHOD in used else None,
        "flag_table": FLAG_TABLE,
        "layouts": sorted({c.layout for c in characteristics}),
        "groups": [(g, group_docs[g], names) for g, names in groups.items() if names],
        "xcp": xcp_slave,
        "event_cycle": cycle,
        "event_unit": unit,
    }


def object_count(context: dict) -> int:
    return len(context["characteristics"]) + len(context["measurements"])


__all__ = ["A2lObject", "describe", "object_count", "method_name", "a2l_string"]
