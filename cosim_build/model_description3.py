"""The FMI 3.0 modelDescription.xml of a slave class, translated from its FMI 2.0 one.

Both describe the same declared ``VARIABLES``; writing the FMI 3.0 file from
the FMI 2.0 writer's output (:func:`cosim_build.model_description.model_description`)
keeps one place that turns a declaration into units, display units, bounds,
starts and dependencies.  What FMI 3.0 changes is done here: the GUID becomes
the ``instantiationToken``; each ``ScalarVariable`` with its ``Real``,
``Integer`` or ``Boolean`` child becomes one ``Float64``, ``Int32`` or
``Boolean`` element; indices of the model structure become value references;
and the independent variable ``time`` that FMI 3.0 requires is declared, with
the value reference after the last declared variable.
"""
from __future__ import annotations

from xml.etree import ElementTree as ET

from fmu_runtime.units import UNITS

from .model_description import model_description

__all__ = ["TIME_NAME", "TYPES", "model_description3"]

#: FMI 2.0 type element -> FMI 3.0 variable element
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
#: the independent variable, whose value reference is len(VARIABLES): the native layer answers it
TIME_NAME = "time"

# the attributes of FMI 3.0's fmiModelDescription and CoSimulation, in the schema's order
_HEADER = ("modelName", "description", "author", "version", "license", "generationTool",
           "variableNamingConvention")
_CO_SIMULATION = {
    "needsExecutionTool": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "providesPerElementDependencies": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "hasEventMode": "false",
    "providesIntermediateUpdate": "false",
    "canReturnEarlyAfterIntermediateUpdate": "false",
}


def _unit_definitions(source: ET.Element) -> ET.Element:
    """The FMI 2.0 unit definitions, with the second that ``time`` needs if no variable uses it."""
    definitions = source if source is not None else ET.Element("UnitDefinitions")
    if not any(unit.get("name") == "s" for unit in definitions):
        second = ET.Element("Unit", {"name": "s"})
        ET.SubElement(second, "BaseUnit", {k: str(v) for k, v in UNITS["s"].exponents})
        units = sorted([*definitions, second], key=lambda unit: unit.get("name"))
        definitions = ET.Element("UnitDefinitions")
        definitions.extend(units)
    return definitions


def _references(indices: str, references: dict) -> str:
    return " ".join(references[index] for index in indices.split())


def model_description3(cls, token: str, generation_tool: str) -> bytes:
    """The FMI 3.0 co-simulation modelDescription.xml of a ModelSlave class, ``token`` its instantiationToken."""
    source = ET.fromstring(model_description(cls, token, generation_tool))
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", "modelName": source.get("modelName"),
                                              "instantiationToken": token})
    root.attrib.update({name: source.get(name) for name in _HEADER if source.get(name) is not None})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": source.find("CoSimulation").get("modelIdentifier"),
                                         **_CO_SIMULATION})
    root.append(_unit_definitions(source.find("UnitDefinitions")))
    categories = source.find("LogCategories")
    for category in categories:  # pythonfmu's descriptions name the FMI 2.0 statuses
        category.set("description", category.get("description").replace("fmi2", "fmi3"))
    root.append(categories)
    root.append(source.find("DefaultExperiment"))
    variables = ET.SubElement(root, "ModelVariables")
    references = {}
    for index, scalar in enumerate(source.find("ModelVariables"), start=1):
        typed = scalar[0]
        element = ET.SubElement(variables, TYPES[typed.tag], dict(scalar.attrib))
        element.attrib.update(typed.attrib)
        references[str(index)] = scalar.get("valueReference")
    ET.SubElement(variables, "Float64", {"name": TIME_NAME, "valueReference": str(len(references)),
                                         "description": "Simulation time [s]", "causality": "independent",
                                         "variability": "continuous", "unit": "s"})
    structure = ET.SubElement(root, "ModelStructure")
    for group, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in source.findall(f"ModelStructure/{group}/Unknown"):
            attributes = {"valueReference": references[unknown.get("index")]}
            if unknown.get("dependencies") is not None:
                attributes["dependencies"] = _references(unknown.get("dependencies"), references)
            if unknown.get("dependenciesKind") is not None:
                attributes["dependenciesKind"] = unknown.get("dependenciesKind")
            ET.SubElement(structure, tag, attributes)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
