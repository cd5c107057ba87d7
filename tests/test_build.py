"""The built FMUs and SSP: valid, with units, reproducible."""
import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim_build.builder as build
from fmu_runtime.units import UNITS

IDENTIFIERS = ("StepperTable", "AirBearingVehicle", "Autocollimator", "PointingController", "OrbitalSubsatellite")


def test_five_fmus_with_fixed_identifiers(fmu_paths):
    assert sorted(fmu_paths) == sorted(IDENTIFIERS)


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_fmpy_validation_reports_nothing(fmu_paths, identifier):
    assert validate_fmu(str(fmu_paths[identifier])) == []


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_every_real_has_a_defined_unit_or_is_dimensionless(fmu_paths, identifier):
    description = read_model_description(str(fmu_paths[identifier]))
    defined = {unit.name for unit in description.unitDefinitions}
    for variable in description.modelVariables:
        if variable.unit is not None:
            assert variable.unit in defined
            assert variable.unit in UNITS
        if variable.type == "Real" and variable.causality in ("input", "output"):
            assert variable.description
    angles = [v for v in description.modelVariables if v.unit == "rad"]
    assert all(v.displayUnit == "arcsec" for v in angles)


def test_connection_variables_of_the_issue(fmu_paths):
    expected = {
        "StepperTable": ({"command"}, {"position", "saturated"}),
        "AirBearingVehicle": ({"attach_point"}, {"attitude", "rate", "tension"}),
        "OrbitalSubsatellite": ({"attach_point"}, {"attitude", "rate", "tension"}),  # the same interface
        "Autocollimator": ({"attitude"}, {"measurement", "in_range"}),
        "PointingController": ({"measurement", "line_of_action_angle"}, {"command", "attitude_prior", "attitude_estimate", "rate_estimate",
                                                 "cm_estimate", "innovation", "integral"}),
    }
    for identifier, (inputs, outputs) in expected.items():
        variables = read_model_description(str(fmu_paths[identifier])).modelVariables
        assert {v.name for v in variables if v.causality == "input"} == inputs
        assert outputs <= {v.name for v in variables if v.causality == "output"}
    controller = read_model_description(str(fmu_paths["PointingController"])).modelVariables
    calculated = {v.name for v in controller if v.causality == "calculatedParameter"}
    assert calculated == {"K1", "K2", "K3", "K4", "L1", "L2", "L3"}


def test_builds_are_byte_identical(tmp_path, built):
    fmus, ssp = built
    again = build.build_fmu(build.FMU_SOURCES[1], tmp_path)
    first = [p for p in fmus if p.name == again.name][0]
    assert again.read_bytes() == first.read_bytes()


def test_guid_follows_the_content(fmu_paths):
    guids = {read_model_description(str(p)).guid for p in fmu_paths.values()}
    assert len(guids) == len(IDENTIFIERS)


def test_ssp_holds_the_ssd_parameter_sets_and_fmus(ssp_path):
    with zipfile.ZipFile(ssp_path) as archive:
        names = set(archive.namelist())
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    assert "SystemStructure.ssd" in names
    assert {f"resources/{i}.fmu" for i in IDENTIFIERS if i != "OrbitalSubsatellite"} <= names
    assert "resources/fine_pointing.ssv" in names
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    components = [c.get("name") for c in root.findall("ssd:System/ssd:Elements/ssd:Component", ns)]
    assert sorted(components) == ["controller", "sensor", "table", "vehicle"]


def test_the_docs_variable_tables_list_every_declared_variable_with_its_whole_description():
    from cosim_build import variable_tables

    text = variable_tables.rst_variable_tables()
    for source in build.FMU_SOURCES:
        cls = build.slave_class(source)
        assert f"``{cls.__name__}``" in text
        for variable in cls.VARIABLES:
            assert f"   * - ``{variable.name}``" in text, f"the tables lack {cls.__name__}.{variable.name}"
    # the unit's bracket goes (the table has a column for it), a description's own bracket stays
    assert "     - Estimate the mass-center offset (G_d = [0 1 4]); false gives G_d = [0 1 0]\n" in text
    assert "     - Vehicle mass m\n" in text and "     - State weight on dq/dt [(rad/s)^-2]\n" in text


def test_every_part_of_the_native_layer_compiles_against_the_limited_api_of_python_3_9():
    """Each translation unit on its own, with Python.h's Py_LIMITED_API = 3.9 declarations checked against ours."""
    import subprocess
    import sysconfig

    from cosim_build import native

    units = [path for path in (native.SOURCE, *native.CORE) if path.suffix == ".c"]
    assert [path.name for path in units] == ["fmi2_python.c", "python_loader.c", "slave_bridge.c", "front_end.c"]
    for unit in units:
        completed = subprocess.run(["gcc", "-std=gnu11", "-fsyntax-only", "-Wall", "-Wextra", "-Werror",
                                    "-Wno-deprecated-declarations", "-DCHECK_STABLE_ABI",
                                    f"-I{sysconfig.get_paths()['include']}", str(unit)], capture_output=True, text=True)
        assert completed.returncode == 0, f"{unit.name}: {completed.stderr}"


def test_only_the_python_loader_and_the_bridge_call_python():
    """The FMI 2.0 front end and the front ends' common part reach Python only through the bridge, so an FMI 3.0
    front end can share the core."""
    import re

    from cosim_build import native

    for front in (native.SOURCE, native.SOURCE.with_name("front_end.c")):
        assert "py." not in front.read_text(), front.name
    for part in native.CORE:  # no FMI 2.0 type or function in the core (fmi2Status, fmi2Component, ...)
        assert not re.findall(r"\bfmi2[A-Z]\w*", part.read_text()), part.name


def test_the_fmi3_front_end_compiles_against_the_limited_api_of_python_3_9_and_calls_python_only_through_the_core():
    """The FMI 3.0 front end under the same stable-ABI check as the FMI 2.0 one, with no py. call and no copy of
    the core: the core stays free of FMI 3.0 names as of FMI 2.0 ones."""
    import re
    import subprocess
    import sysconfig

    from cosim_build import native

    completed = subprocess.run(["gcc", "-std=gnu11", "-fsyntax-only", "-Wall", "-Wextra", "-Werror",
                                "-Wno-deprecated-declarations", "-DCHECK_STABLE_ABI",
                                f"-I{sysconfig.get_paths()['include']}", str(native.SOURCE3)],
                               capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    assert "py." not in native.SOURCE3.read_text()
    for part in native.CORE:
        assert not re.findall(r"\bfmi3[A-Z]\w*", part.read_text()), part.name
    assert [name for name, _ in native.sources(3)] == ["fmi3_python.c", "fmi3Functions.h", "fmi3FunctionTypes.h",
                                                       "fmi3PlatformTypes.h", *(p.name for p in native.CORE)]
