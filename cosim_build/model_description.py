"""The modelDescription.xml of a slave class, written from its declared ``VARIABLES``.

pythonfmu's own writer leaves out units, display units and ``InitialUnknowns``
(so ``fmpy.validation`` rejects it) and stamps the build time; this one writes
what FMI 2.0 asks for and nothing that changes between builds.
"""
from __future__ import annotations

from xml.etree import ElementTree as ET

from fmu_runtime.units import UNITS
from fmu_runtime.variables import Variable

__all__ = ["model_description"]


def _format_start(variable: Variable) -> str:
    if variable.kind == "Boolean":
        return "true" if variable.start else "false"
    if variable.kind == "Integer":
        return str(int(variable.start))
    return repr(float(variable.start))


def _initial_dependencies(cls, variable: Variable, indices: dict) -> dict:
    """An initial unknown's ``index`` and ``dependencies``: every parameter and the inputs it is computed from.

    The knowns of initialization mode are the inputs and the variables with
    ``initial="exact"`` (here: the parameters).  The model is made from all
    parameters, so every initial unknown lists them all (a superset is what a
    host may always assume), and the inputs its ``initial_inputs`` names
    (``None``: every input).
    """
    inputs = [v.name for v in cls.VARIABLES if v.causality == "input"]
    read = inputs if variable.initial_inputs is None else variable.initial_inputs
    unknown = sorted(set(read) - set(inputs))
    if unknown:
        raise ValueError(f"{cls.__name__}.{variable.name}: initial_inputs names {', '.join(unknown)}, "
                         f"not an input of {cls.__name__}")
    knowns = [v for v in cls.VARIABLES if v.initial == "exact" or v.name in read]
    return {"index": str(indices[variable.name]), "dependencies": " ".join(str(indices[v.name]) for v in knowns)}


def model_description(cls, guid: str, generation_tool: str) -> bytes:
    """The modelDescription.xml of a ModelSlave class."""
    variables = cls.VARIABLES
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": cls.__name__,
        "guid": guid,
        "description": cls.description,
        "author": cls.author,
        "version": cls.version,
        "license": cls.license,
        "generationTool": generation_tool,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cls.__name__,
        "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    used_units = sorted({v.unit for v in variables if v.unit})
    unit_definitions = ET.SubElement(root, "UnitDefinitions") if used_units else None
    for name in used_units:
        unit = UNITS[name]
        element = ET.SubElement(unit_definitions, "Unit", {"name": name})
        ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in unit.exponents})
        for display, factor in unit.display:
            ET.SubElement(element, "DisplayUnit", {"name": display, "factor": repr(factor)})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in cls.log_categories.items():
        ET.SubElement(categories, "Category", {"name": name, "description": text})
    experiment = cls.default_experiment
    ET.SubElement(root, "DefaultExperiment", {
        "startTime": repr(experiment.start_time),
        "stopTime": repr(experiment.stop_time),
        "stepSize": repr(experiment.step_size),
    })
    model_variables = ET.SubElement(root, "ModelVariables")
    for reference, variable in enumerate(variables):
        attributes = {"name": variable.name, "valueReference": str(reference),
                      "description": variable.description, "causality": variable.causality,
                      "variability": variable.variability}
        if variable.initial and variable.causality != "input":
            attributes["initial"] = variable.initial
        element = ET.SubElement(model_variables, "ScalarVariable", attributes)
        type_attributes = {}
        if variable.unit:
            type_attributes["unit"] = variable.unit
            if variable.display_unit:
                type_attributes["displayUnit"] = variable.display_unit
        for bound in ("min", "max"):
            value = getattr(variable, bound)
            if value is not None:
                type_attributes[bound] = str(int(value)) if variable.kind == "Integer" else repr(float(value))
        if variable.start is not None:
            type_attributes["start"] = _format_start(variable)
        ET.SubElement(element, variable.kind, type_attributes)
    structure = ET.SubElement(root, "ModelStructure")
    indices = {v.name: i + 1 for i, v in enumerate(variables)}
    outputs = [v for v in variables if v.causality == "output"]
    if outputs:
        element = ET.SubElement(structure, "Outputs")
        for variable in outputs:
            # outputs are computed in doStep only: none changes when an input is set
            ET.SubElement(element, "Unknown", {"index": str(indices[variable.name]), "dependencies": ""})
    initial_unknowns = [v for v in variables
                        if (v.causality == "output" and v.initial in ("approx", "calculated"))
                        or v.causality == "calculatedParameter"]
    if initial_unknowns:
        element = ET.SubElement(structure, "InitialUnknowns")
        for variable in initial_unknowns:
            ET.SubElement(element, "Unknown", _initial_dependencies(cls, variable, indices))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
