"""Build the FMUs and the SSP archive, reproducibly.

pythonfmu's own builder writes a modelDescription without units, without
``InitialUnknowns`` (so ``fmpy.validation`` rejects it), with a random GUID and
the build time, and zips files with their mtimes.  This builder reuses
pythonfmu's slave runtime and binaries but writes the archive itself:

* the modelDescription comes from each slave's declared ``VARIABLES``
  (:mod:`cosim.slave`): units and display units, ``ModelStructure`` with
  ``Outputs`` and ``InitialUnknowns``;
* the GUID is a UUID derived from the archive's other contents, and every zip
  entry has a fixed timestamp and mode, so the same sources give the same
  bytes;
* the linux64 binary is an entry library compiled from ``fmu_loader.c``
  (:mod:`cosim.native`) in front of pythonfmu's own, so that hosts without a
  Python of their own (C, C++) can load the FMUs.
"""
from __future__ import annotations

import hashlib
import importlib
import io
import re
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Tuple
from xml.etree import ElementTree as ET

import pythonfmu

from . import native
from .slave import UNITS, Variable

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "fmus"
SSP_DIR = ROOT / "ssp"
SSP_NAME = "tethered_pointing.ssp"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
GENERATION_TOOL = f"cosim.build on pythonfmu {pythonfmu.__version__}"


@dataclass(frozen=True)
class FmuSource:
    """Where an FMU's slave script lives and which packages it ships."""

    script: str  # dotted module of the script, e.g. "plant_fmu.stepper_table"
    packages: Tuple[str, ...]  # model packages copied under resources/

    @property
    def module_name(self) -> str:
        return self.script.rsplit(".", 1)[1]


FMU_SOURCES = (
    FmuSource("plant_fmu.stepper_table", ("plant_fmu",)),
    FmuSource("plant_fmu.air_bearing_vehicle", ("plant_fmu",)),
    FmuSource("plant_fmu.autocollimator_sensor", ("plant_fmu",)),
    FmuSource("controller_fmu.pointing_controller", ("controller_fmu",)),
)


def slave_class(source: FmuSource):
    """The ModelSlave subclass defined by an FMU script."""
    from .slave import ModelSlave

    module = importlib.import_module(source.script)
    classes = [c for c in vars(module).values()
               if isinstance(c, type) and issubclass(c, ModelSlave) and c is not ModelSlave]
    if len(classes) != 1:
        raise RuntimeError(f"{source.script} must define exactly one ModelSlave, found {len(classes)}")
    return classes[0]


def _package_files(package: str) -> Iterable[Tuple[str, bytes]]:
    folder = ROOT / package
    for path in sorted(folder.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix in (".py", ".md"):
            yield f"resources/{path.relative_to(ROOT).as_posix()}", path.read_bytes()


def _payload(source: FmuSource, model_identifier: str) -> dict:
    """Every archive member except modelDescription.xml, by archive name."""
    files = {}
    pythonfmu_dir = Path(pythonfmu.__file__).parent
    for path in sorted(pythonfmu_dir.glob("*.py")):
        files[f"resources/pythonfmu/{path.name}"] = path.read_bytes()
    for package in source.packages:
        files.update(_package_files(package))
    # the slave runtime of cosim, not the master: only the standard library and pythonfmu
    files["resources/cosim/__init__.py"] = b'"""FMU-side runtime of cosim: declarative pythonfmu slaves."""\n'
    files["resources/cosim/slave.py"] = (ROOT / "cosim" / "slave.py").read_bytes()
    script_path = ROOT / Path(*source.script.split("."))
    files[f"resources/{source.module_name}.py"] = script_path.with_suffix(".py").read_bytes()
    files["resources/slavemodule.txt"] = source.module_name.encode()
    # the FMUs need nothing beyond the standard library in the host's Python
    files["resources/requirements.txt"] = b"# run-time requirements: the Python standard library only\n"
    binaries = pythonfmu_dir / "resources" / "binaries"
    for path in sorted(binaries.rglob("*")):
        if path.suffix in (".so", ".dll", ".dylib"):
            platform = path.parent.name
            if platform == "linux64":
                # pythonfmu's library leaves libpython unresolved: ship it under its own name,
                # behind an entry library that makes Python global first (cosim.native)
                files[f"binaries/{platform}/{native.REAL_LIBRARY}"] = path.read_bytes()
                files[f"binaries/{platform}/{model_identifier}{path.suffix}"] = native.entry_library()
            else:
                files[f"binaries/{platform}/{model_identifier}{path.suffix}"] = path.read_bytes()
    readme = ROOT / Path(*source.script.split(".")[:-1]) / "README.md"
    if readme.exists():
        files["documentation/README.md"] = readme.read_bytes()
    return files


def _guid(files: dict, model_description_without_guid: bytes) -> str:
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    digest.update(model_description_without_guid)
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def content_guid(members: dict) -> str:
    """The GUID :func:`build_fmu` gives an FMU with these archive members (name -> bytes).

    The master uses it to check that an FMU's binary and resources are the
    ones its modelDescription was built with.
    """
    files = dict(members)
    description = files.pop("modelDescription.xml")
    without_guid = re.sub(rb'\bguid="[^"]*"', b'guid=""', description, count=1)
    return _guid(files, without_guid)


def _format_start(variable: Variable) -> str:
    if variable.kind == "Boolean":
        return "true" if variable.start else "false"
    if variable.kind == "Integer":
        return str(int(variable.start))
    return repr(float(variable.start))


def model_description(cls, guid: str) -> bytes:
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
        "generationTool": GENERATION_TOOL,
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
    unit_definitions = ET.SubElement(root, "UnitDefinitions")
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
            if getattr(variable, bound) is not None:
                type_attributes[bound] = repr(float(getattr(variable, bound)))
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
            ET.SubElement(element, "Unknown", {"index": str(indices[variable.name])})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def write_zip(path: Path, files: dict) -> None:
    """Write ``files`` (name -> bytes) as a zip with fixed dates, modes and order."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            archive.writestr(info, files[name], compresslevel=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_bytes(buffer.getvalue())
    temporary.replace(path)


def build_fmu(source: FmuSource, destination: Path = FMU_DIR) -> Path:
    """Build one FMU into ``destination`` and return its path."""
    cls = slave_class(source)
    files = _payload(source, cls.__name__)
    guid = _guid(files, model_description(cls, guid=""))
    files["modelDescription.xml"] = model_description(cls, guid)
    path = Path(destination) / f"{cls.__name__}.fmu"
    write_zip(path, files)
    return path


def build_ssp(fmu_paths: Iterable[Path], ssp_dir: Path = SSP_DIR, destination: Path | None = None) -> Path:
    """Zip SystemStructure.ssd, the .ssv parameter sets and the FMUs into an .ssp."""
    files = {"SystemStructure.ssd": (ssp_dir / "SystemStructure.ssd").read_bytes()}
    # parameter sets, and in subfolders the component-level bindings of the SSD
    for path in sorted(ssp_dir.glob("*.ssv")) + sorted(ssp_dir.glob("*/*.ssv")):
        files[f"resources/{path.relative_to(ssp_dir).as_posix()}"] = path.read_bytes()
    for path in fmu_paths:
        files[f"resources/{Path(path).name}"] = Path(path).read_bytes()
    destination = Path(destination) if destination else ssp_dir / SSP_NAME
    write_zip(destination, files)
    return destination


def build_all(fmu_dir: Path = FMU_DIR, ssp_dir: Path = SSP_DIR) -> Tuple[list, Path]:
    """Build the four FMUs and the SSP; return (fmu paths, ssp path)."""
    fmus = [build_fmu(source, fmu_dir) for source in FMU_SOURCES]
    return fmus, build_ssp(fmus, ssp_dir)


def main() -> None:
    fmus, ssp = build_all()
    for path in fmus + [ssp]:
        print(path.relative_to(ROOT))


if __name__ == "__main__":
    main()
