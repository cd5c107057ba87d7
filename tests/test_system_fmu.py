"""The laboratory system as one FMU (``tethered-pointing build --system-fmu``, cosim_tools.system_fmu): valid,
its interface the components' parameters (the default experiment's values) and outputs, and the master's
Jacobi run at the container's step bit for bit, in this process, in a fresh venv with only fmpy, and in fmusim.

The container (fmpy.container_fmu) has one coupling algorithm: every component steps on the inputs of the step
before, then every connection is copied. That is the master's Jacobi; its Gauss-Seidel differs by a coupling
error (checked below, so that a container that ran Gauss-Seidel, or no coupling, would fail).
"""
import csv
import json
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import cosim_build.builder as build
from cosim import ssp
from cosim.errors import CosimError
from cosim.simulation import simulate
from cosim_tools.system_fmu import PLATFORM, build_system_fmu, system_fmu_path
from tests.outside_tools import outside_tool
from fresh_venvs import _run_script

STEP = 0.05  # the SSD's step, the container's fixedInternalStepSize
STOP = 30.0
#: the tunables a user of the system needs, and the main outputs, by the master's names
TUNABLES = ("vehicle.cm_offset", "controller.noise_ratio", "sensor.seed", "vehicle.seed", "vehicle.initial_attitude")
MAIN_OUTPUTS = ("vehicle.attitude", "table.position", "controller.attitude_prior", "controller.innovation",
                "controller.attitude_estimate", "controller.rate_estimate", "controller.cm_estimate",
                "vehicle.tension")
COMPONENTS = {"controller": "PointingController", "table": "StepperTable", "vehicle": "AirBearingVehicle",
              "sensor": "Autocollimator"}
#: a run away from the default experiment, set through the container's parameters and the master's overrides
CHANGED = {"vehicle.cm_offset": 0.001, "controller.noise_ratio": 2.0, "sensor.seed": 7,
           "vehicle.initial_attitude": 5e-4}


@pytest.fixture(scope="module")
def system_fmu(ssp_path, tmp_path_factory):
    return build_system_fmu(ssp_path, tmp_path_factory.mktemp("system") / "TetheredPointing.fmu")


@pytest.fixture(scope="module")
def jacobi(ssp_path):
    """The master's Jacobi at the container's step: the default experiment and the changed one."""
    return (simulate(ssp_path, stop_time=STOP, step_size=STEP, algorithm="jacobi").data,
            simulate(ssp_path, stop_time=STOP, step_size=STEP, algorithm="jacobi", parameters=CHANGED).data)


def _assert_same_run(theirs, ours, names):
    np.testing.assert_array_equal(theirs["time"], ours["time"])
    for name in names:
        assert theirs[name].astype(float).tobytes() == ours[name].astype(float).tobytes(), name


def test_the_system_fmu_is_valid_fmi3_for_x86_64_linux_with_the_laboratorys_interface(system_fmu):
    assert validate_fmu(str(system_fmu)) == []
    description = read_model_description(str(system_fmu))
    assert description.fmiVersion == "3.0" and float(description.coSimulation.fixedInternalStepSize) == STEP
    variables = {v.name: v for v in description.modelVariables}
    assert all(variables[name].causality == "parameter" for name in TUNABLES)
    assert all(variables[name].causality == "output" for name in MAIN_OUTPUTS)
    assert [v.name for v in description.modelVariables if v.causality == "input"] == []  # the SSD connects all
    assert variables["vehicle.attitude"].unit == "rad" and variables["vehicle.tension"].unit == "N"
    with zipfile.ZipFile(system_fmu) as archive:
        binaries = {name.split("/")[1] for name in archive.namelist() if name.startswith("binaries/")}
    assert binaries == {PLATFORM}


def test_every_bound_and_display_unit_a_component_declares_is_on_the_system_fmus_variable(system_fmu, fmu_paths):
    variables = {v.name: v for v in read_model_description(str(system_fmu)).modelVariables}
    bounded = 0
    for component, identifier in COMPONENTS.items():
        for variable in read_model_description(str(build.fmi3_twin(fmu_paths[identifier]))).modelVariables:
            if variable.causality in ("parameter", "calculatedParameter", "output"):
                exposed = variables[f"{component}.{variable.name}"]
                for attribute in ("unit", "displayUnit", "min", "max"):
                    assert getattr(exposed, attribute) == getattr(variable, attribute), (exposed.name, attribute)
                bounded += variable.min is not None or variable.max is not None
    assert bounded >= 2 and variables["vehicle.attitude"].displayUnit == "arcsec"


def test_every_parameter_of_the_default_experiment_is_the_start_of_the_system_fmus_parameter(system_fmu):
    """The system-level parameter set (fine_pointing.ssv, which the SSD binds) read on its own."""
    description = read_model_description(str(system_fmu))
    starts = {v.name: v.start for v in description.modelVariables if v.causality == "parameter"}
    default = ssp.read_ssv(build.SSP_DIR / "fine_pointing.ssv")
    assert len(default) >= 10
    for name, parameter in default.items():
        literal = {True: "true", False: "false"}.get(parameter.value) if parameter.type == "Boolean" else None
        assert starts[name] == (literal or repr(parameter.value)), name
    # and every parameter of every component is there, from the components' own declarations
    for path in build.SSP_DIR.glob("fine_pointing/*.ssv"):
        assert {f"{path.stem}.{name}" for name in ssp.read_ssv(path)} <= set(starts)


def test_the_system_fmu_is_the_masters_jacobi_bit_for_bit_and_not_its_gauss_seidel(system_fmu, jacobi, ssp_path):
    result = simulate_fmu(str(system_fmu), stop_time=STOP, output_interval=STEP)
    names = [name for name in jacobi[0].dtype.names[1:]]
    assert set(names) <= set(result.dtype.names)  # every output the master records
    _assert_same_run(result, jacobi[0], names)
    gauss_seidel = simulate(ssp_path, stop_time=STOP, step_size=STEP).data
    coupling = np.max(np.abs(gauss_seidel["vehicle.attitude"] - result["vehicle.attitude"]))
    assert coupling > 1e-3 * np.max(np.abs(result["vehicle.attitude"]))


def test_the_system_fmus_parameters_reach_its_components(system_fmu, jacobi):
    result = simulate_fmu(str(system_fmu), stop_time=STOP, output_interval=STEP, start_values=CHANGED)
    _assert_same_run(result, jacobi[1], MAIN_OUTPUTS + ("sensor.measurement",))
    assert result["vehicle.attitude"][0] == CHANGED["vehicle.initial_attitude"]


def test_the_same_sources_give_the_same_system_fmu_bytes(system_fmu, ssp_path, tmp_path):
    again = build_system_fmu(ssp_path, tmp_path / "again.fmu")
    assert again.read_bytes() == system_fmu.read_bytes()
    assert system_fmu_path(ssp_path) == ssp_path.parent.parent / "system" / "TetheredPointing.fmu"


FMPY_ONLY = """
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    fmu, changed = sys.argv[1], json.loads(sys.argv[2])
    problems = validate_fmu(fmu)
    runs = [simulate_fmu(fmu, stop_time=%r, output_interval=%r, start_values=values) for values in ({}, changed)]
    print(json.dumps({"problems": problems, "leaked": sorted(m for m in %r if m in sys.modules),
                      "runs": [{name: run[name].astype(float).tolist() for name in run.dtype.names} for run in runs]}))
""" % (STOP, STEP, ("cosim", "cosim_build", "plant_fmu", "controller_fmu", "fmu_runtime", "pythonfmu"))


@pytest.mark.slow
def test_a_fresh_venv_with_only_fmpy_runs_the_system_fmu_as_the_masters_jacobi(fmpy_python, system_fmu, jacobi,
                                                                                tmp_path):
    completed = _run_script(fmpy_python, FMPY_ONLY, system_fmu, json.dumps(CHANGED), cwd=tmp_path)
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert report["problems"] == [] and report["leaked"] == []
    for run, ours in zip(report["runs"], jacobi):
        names = ours.dtype.names[1:]
        _assert_same_run({name: np.array(values) for name, values in run.items()}, ours, names)


@pytest.mark.slow
def test_fmusim_runs_the_system_fmu_as_the_masters_jacobi(system_fmu, jacobi, tmp_path):
    fmusim = outside_tool("fmusim")
    result = tmp_path / "fmusim.csv"
    arguments = [str(fmusim), "--stop-time", repr(STOP), "--output-interval", repr(STEP), "--output-file", str(result)]
    for name, value in CHANGED.items():
        arguments += ["--start-value", name, repr(value)]
    completed = subprocess.run(arguments + [str(system_fmu)], capture_output=True, text=True, cwd=tmp_path,
                               timeout=600)
    assert completed.returncode == 0 and completed.stdout + completed.stderr == "", completed.stderr[-3000:]
    with open(result, newline="") as file:
        rows = list(csv.reader(file))
    columns = {name: np.array([float(row[i]) for row in rows[1:]]) for i, name in enumerate(rows[0])}
    # fmusim writes each value with 16 significant digits ("%.16g"): equal to that round-off, not to the bit
    ours = jacobi[1]
    for name in ours.dtype.names:
        np.testing.assert_allclose(columns[name], ours[name].astype(float), rtol=1e-15, atol=0, err_msg=name)


def test_an_ssp_without_its_builds_fmi3_twins_is_refused_in_one_line(ssp_path, tmp_path):
    alone = tmp_path / "ssp" / "tethered_pointing.ssp"
    alone.parent.mkdir()
    alone.write_bytes(ssp_path.read_bytes())
    with pytest.raises(CosimError, match=r"^tethered_pointing.ssp: component 'controller' has no FMI 3.0 twin .*"
                                         r"fmus3/PointingController.fmu; build it with tethered-pointing build$"):
        build_system_fmu(alone, tmp_path / "system.fmu")
    assert not (tmp_path / "system.fmu").exists()


def test_an_ssp_without_a_fixed_step_is_refused_in_one_line(ssp_path, tmp_path):
    with zipfile.ZipFile(ssp_path) as archive:
        files = {name: archive.read(name) for name in archive.namelist()}
    files["SystemStructure.ssd"], count = re.subn(rb"<osp:FixedStepAlgorithm [^>]*/>", b"",
                                                  files["SystemStructure.ssd"])
    assert count == 1
    stepless = ssp_path.parent / "stepless.ssp"  # beside the build's fmus3/
    build.write_zip(stepless, files)
    with pytest.raises(CosimError, match=r"^stepless.ssp: the system FMU steps at a fixed step; the SSD gives none "
                                         r"\(an OSP FixedStepAlgorithm baseStepSize\)$"):
        build_system_fmu(stepless, tmp_path / "system.fmu")


def test_the_build_command_writes_the_system_fmu_and_the_cross_check_folder_and_prints_their_paths(
        built, tmp_path, capsys):
    from cosim_cli.main import main

    out = Path(built[1]).parent.parent
    assert main(["build", "--out", str(out), "--system-fmu", "--cross-check", str(tmp_path / "xc")]) == 0
    printed = capsys.readouterr().out.splitlines()
    system = system_fmu_path(built[1])
    assert printed[-6] == str(system) and system.is_file()
    assert [Path(line).name for line in printed[-5:]] == [Path(p).stem for p in built[0]]
    assert all(Path(line, f"{Path(line).name}_ref.csv").is_file() for line in printed[-5:])
