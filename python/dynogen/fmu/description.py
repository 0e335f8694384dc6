"""modelDescription.xml (FMI 2.0 or 3.0) and buildDescription.xml of a model's FMU.

Takes a `variables.Layout` and the instantiation token; gives the XML texts. Everything in
them comes from the model's signal declarations and the configuration's parameters: names,
units (declared in UnitDefinitions with their SI base units, `units.base_units`),
descriptions, start values (exact: shortest round-trip decimal of the FMU's precision),
causality and variability (`variables`). Co-Simulation only, fixed step: the step is the
sample time, the FMU cannot vary it (`canHandleVariableCommunicationStepSize="false"`;
FMI 3: `fixedInternalStepSize`; both: the DefaultExperiment's stepSize). Same inputs give
the same bytes (no dates).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from .. import __version__
from .units import base_units
from .variables import Layout, Variable

LOG_CATEGORIES = (("logStatusError", "errors: calls the FMU refuses, with the reason"),
                  ("logStatusWarning", "warnings"))


def number(value, kind: str, precision: str) -> str:
    """A start value as xs:double / xs:float text: exact for the precision."""
    if kind in ("uint32",):
        return str(int(value))
    v = float(value)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    if precision == "f32":
        return str(np.float32(v))
    return repr(v)


def _fmi3_type(var: Variable, precision: str) -> str:
    if var.kind == "time":
        return "Float64"
    if var.kind == "uint32":
        return "UInt32"
    return "Float32" if precision == "f32" else "Float64"


def _fmi2_type(var: Variable) -> str:
    return "Integer" if var.kind == "uint32" else "Real"


def _attrs(**kw) -> dict[str, str]:
    return {k: v for k, v in kw.items() if v is not None}


def _unit_definitions(parent: ET.Element, lay: Layout) -> None:
    units = ET.SubElement(parent, "UnitDefinitions")
    for name in lay.units():
        unit = ET.SubElement(units, "Unit", name=name)
        base = base_units(name)
        if base is not None:
            ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in base.items()})


def _log_categories(parent: ET.Element) -> None:
    cats = ET.SubElement(parent, "LogCategories")
    for name, doc in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=doc)


def _text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _common_root(lay: Layout, version: str, token_attr: str, token: str) -> ET.Element:
    model = lay.model
    return ET.Element("fmiModelDescription", _attrs(
        fmiVersion=version, modelName=model.name, **{token_attr: token},
        description=f"{model.doc} ({lay.precision}, {model.c_prefix}; generated C stepped "
                    f"every {lay.ts:g} s)",
        generationTool=f"dynogen {__version__}", variableNamingConvention="flat"))


def model_description(lay: Layout, token: str, sources: list[str]) -> str:
    """modelDescription.xml of the FMU (FMI 2: the source files listed in SourceFiles)."""
    return _fmi3(lay, token) if lay.fmi == "3" else _fmi2(lay, token, sources)


def _fmi3(lay: Layout, token: str) -> str:
    root = _common_root(lay, "3.0", "instantiationToken", token)
    ET.SubElement(root, "CoSimulation", _attrs(
        modelIdentifier=lay.model_identifier, canHandleVariableCommunicationStepSize="false",
        fixedInternalStepSize=repr(lay.ts), canGetAndSetFMUState="false",
        canSerializeFMUState="false", canReturnEarlyAfterIntermediateUpdate="false",
        hasEventMode="false", providesIntermediateUpdate="false"))
    _unit_definitions(root, lay)
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(lay.ts))
    variables = ET.SubElement(root, "ModelVariables")
    for var in lay.variables:
        initial = "exact" if var.causality in ("output", "parameter") else None
        start = None if var.start is None else number(var.start, var.kind, lay.precision)
        unit = var.unit if var.kind != "uint32" else None
        ET.SubElement(variables, _fmi3_type(var, lay.precision), _attrs(
            name=var.name, valueReference=str(var.vr), description=var.description,
            causality=var.causality, variability=var.variability, initial=initial,
            start=start, unit=unit))
    structure = ET.SubElement(root, "ModelStructure")
    for var in lay.outputs:
        ET.SubElement(structure, "Output", valueReference=str(var.vr))
    return _text(root)


def _fmi2(lay: Layout, token: str, sources: list[str]) -> str:
    root = _common_root(lay, "2.0", "guid", token)
    root.set("numberOfEventIndicators", "0")
    cs = ET.SubElement(root, "CoSimulation", _attrs(
        modelIdentifier=lay.model_identifier, canHandleVariableCommunicationStepSize="false",
        canInterpolateInputs="false", canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="false",
        canGetAndSetFMUstate="false", canSerializeFMUstate="false",
        providesDirectionalDerivative="false"))
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", name=name)
    _unit_definitions(root, lay)
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(lay.ts))
    variables = ET.SubElement(root, "ModelVariables")
    for var in lay.variables:
        initial = "exact" if var.causality in ("output", "parameter") else None
        sv = ET.SubElement(variables, "ScalarVariable", _attrs(
            name=var.name, valueReference=str(var.vr), description=var.description,
            causality=var.causality, variability=var.variability, initial=initial))
        start = None if var.start is None else number(var.start, var.kind, lay.precision)
        unit = var.unit if var.kind != "uint32" else None
        ET.SubElement(sv, _fmi2_type(var), _attrs(start=start, unit=unit))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    index = {v.vr: i + 1 for i, v in enumerate(lay.variables)}
    for var in lay.outputs:
        ET.SubElement(outputs, "Unknown", index=str(index[var.vr]))
    return _text(root)


def build_description(lay: Layout, sources: list[str]) -> str:
    """sources/buildDescription.xml (FMI 3): how an importer compiles the sources."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    conf = ET.SubElement(root, "BuildConfiguration", modelIdentifier=lay.model_identifier,
                         description="C99; compile with -ffp-contract=off -fno-fast-math "
                                     "for the reference model's bits")
    files = ET.SubElement(conf, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    return _text(root)
