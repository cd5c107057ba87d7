"""Swapping a component for a user's FMU: the interface matched first, then results, checkpoints and sessions as usual.

The user's FMU is examples/my_controller (a sampled PID written in C against fmpy's FMI 2.0 headers), built
here with gcc; its variants are that FMU with its model description edited.
"""
import importlib.util
import pickle
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim
from cosim.errors import CosimError, CosimTypeError, CosimWarning, ReplacementError
from cosim.replacement import FmuInterface, Variable
from cosim.units import UnitDefinition, conversion, ssd_units, unit_problem
from cosim.simulation import Session, simulate
from cosim_cli import main as cli

from archive_edits import _fmu_with, _replace
from cli_checks import ROOT, _same
from tests.outside_tools import outside_tool

EXAMPLE = ROOT / "examples" / "my_controller"
LEFT_OUT = {"attitude_prior", "attitude_estimate", "rate_estimate", "cm_estimate", "innovation", "time_constant",
            "noise_ratio", "estimate_cm", "attach_point_model"}


def _example(name):
    spec = importlib.util.spec_from_file_location(f"my_controller_{name}", EXAMPLE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def my_controller(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not on the PATH")
    return _example("build").build(tmp_path_factory.mktemp("my_controller"))


def _variant(my_controller, tmp_path, name, *edits):
    data = my_controller.read_bytes()
    for edit in edits:
        data = _fmu_with(data, edit, keep_guid=True)  # the C code checks its own GUID
    path = tmp_path / name
    path.write_bytes(data)
    return path


# the unit rules, on definitions alone

RAD, ARCSEC = UnitDefinition((0,) * 7 + (1,)), UnitDefinition((0,) * 7 + (1,), np.pi / 648000)
KELVIN, CELSIUS = UnitDefinition((0,) * 4 + (1, 0, 0, 0)), UnitDefinition((0,) * 4 + (1, 0, 0, 0), 1.0, 273.15)


@pytest.mark.parametrize("wanted, given, fmu_units, problem, converted", [
    (None, "whatever", {}, None, (1.0, 0.0)),  # the SSD says no unit: no constraint
    ("rad", "rad", {"rad": RAD}, None, (1.0, 0.0)),
    ("rad", "rad", {}, None, (1.0, 0.0)),  # the same name, defined on one side only
    ("rad", "radian", {"radian": RAD}, None, (1.0, 0.0)),  # another name, the same definition
    ("rad", "arcsec", {"arcsec": ARCSEC}, None, (np.pi / 648000, 0.0)),  # a value in rad is 4.8e-6 x the arcsec
    ("K", "degC", {"degC": CELSIUS}, None, (1.0, 273.15)),  # an offset
    ("rad", "rad", {"rad": ARCSEC}, None, (np.pi / 648000, 0.0)),  # one name, two definitions: the definitions
    ("rad", None, {}, "no unit", None),  # to unit_problem; a replacement takes the SSD's unit (match_component)
    ("rad", "m", {"m": UnitDefinition((0, 1, 0, 0, 0, 0, 0, 0))}, "m, not rad", None),
    ("rad", "deg", {}, "'deg' has no BaseUnit to compare it with 'rad'", None),
    ("deg", "rad", {"rad": RAD}, "'deg' has no BaseUnit to compare 'rad' with", None),
])
def test_units_convert_by_their_base_units_factor_and_offset(wanted, given, fmu_units, problem, converted):
    ssd = {"rad": RAD, "K": KELVIN}
    assert unit_problem(wanted, ssd, given, fmu_units) == problem
    if converted is not None:  # a value in the FMU's unit, in the SSD's
        assert conversion(given, fmu_units, wanted, ssd) == pytest.approx(converted, rel=1e-15)


def test_the_interface_reads_fmi2_and_fmi3_types_alike():
    class Described:  # fmpy's ModelVariable as FMI 3.0 gives it
        def __init__(self, name, causality, type, unit):
            self.name, self.causality, self.type, self.unit, self.declaredType = name, causality, type, unit, None

    class Description:
        fmiVersion, unitDefinitions = "3.0", []
        modelVariables = [Described("u", "input", "Float64", "rad"), Described("n", "parameter", "Int32", None),
                          Described("f", "output", "Float32", "m")]

    interface = FmuInterface.of(Description())
    assert interface.variables == {"u": Variable("u", "input", "Real", "rad"),
                                   "n": Variable("n", "parameter", "Integer", None),
                                   "f": Variable("f", "output", "Float32", "m")}  # not a type SSP's Real stands for


@pytest.mark.parametrize("component, identifier", [("controller", "PointingController"), ("table", "StepperTable"),
                                                   ("vehicle", "AirBearingVehicle"), ("sensor", "Autocollimator")])
def test_the_fmi3_twins_interfaces_are_their_fmi2_originals_and_match_the_ssd(ssp_path, fmu_paths, component,
                                                                              identifier):
    from cosim import ssp
    from cosim.replacement import match_component, ssd_units
    from cosim_build import fmi3_twin

    fmi2 = FmuInterface.of(read_model_description(str(fmu_paths[identifier])))
    fmi3 = FmuInterface.of(read_model_description(str(fmi3_twin(fmu_paths[identifier]))))
    assert (fmi2.fmi_version, fmi3.fmi_version) == ("2.0", "3.0")
    assert fmi3.variables.pop("time").causality == "independent"  # FMI 3.0 declares it
    assert fmi3.variables == fmi2.variables
    structure = ssp.load(ssp_path)
    try:
        for interface in (fmi2, fmi3):
            matched = match_component(structure.components[component], {}, interface,
                                      ssd_units(structure.folder / "SystemStructure.ssd"), "x.fmu")
            assert matched == ([], [], structure.components[component].connectors, [])
    finally:
        structure.close()


# the C FMU itself

def test_my_controller_passes_fmpys_validation_and_fmucheck(my_controller, tmp_path):
    assert validate_fmu(str(my_controller)) == []
    checker = outside_tool("fmuCheck")
    completed = subprocess.run([str(checker), "-h", "0.05", "-s", "10", str(my_controller)], capture_output=True,
                               text=True, cwd=tmp_path, timeout=120)
    assert completed.returncode == 0, completed.stderr[-2000:]
    summary = ("\t0 warning(s) and error(s)", "\t0 Warning(s)", "\t0 Error(s)")
    lines = completed.stderr.splitlines()
    assert all(line in lines for line in summary), completed.stderr[-2000:]
    assert [line for line in lines if re.search(r"warning|error|fatal", line, re.I) and line not in summary] == []


def test_the_gains_place_three_poles_and_the_sampled_loop_is_stable(my_controller):
    gains = _example("gains")
    start = {v.name: float(v.start) for v in read_model_description(str(my_controller)).modelVariables
             if v.type == "Real"}
    kp, ki, kd = gains.triple_pole_gains(0.1)
    assert (start["kp"], start["ki"], start["kd"]) == pytest.approx((kp, ki, kd), rel=1e-12)
    # the continuous loop: s^3 + k kd s^2 + k kp s + k ki has the triple root -0.1
    k = gains.PLANT_GAIN
    assert np.allclose(np.roots([1.0, k * kd, k * kp, k * ki]), -0.1, atol=1e-4)
    poles = gains.closed_loop_poles(kp, ki, kd, start["sample_period"])
    assert max(abs(poles)) < 0.97  # stable, the slowest mode decaying in about 1 / 0.075 s
    assert max(abs(gains.closed_loop_poles(kp, ki, 40 * kd, 0.5))) > 1  # the check can fail: too much derivative


def test_gains_py_run_as_a_script_prints_the_gains_and_the_sampled_poles():
    gains = _example("gains")
    printed = subprocess.run([sys.executable, str(EXAMPLE / "gains.py")], capture_output=True, text=True,
                             check=True).stdout.splitlines()
    assert printed[0] == "kp = 0.45 m/rad, ki = 0.015 m/(rad.s), kd = 4.5 m.s/rad"
    largest = max(abs(gains.closed_loop_poles(*gains.triple_pole_gains(0.1), period=0.5)))
    assert printed[2] == f"largest magnitude {largest:.6f}: stable" and largest < 1


# the match, before anything runs

def test_what_the_pid_lacks_is_an_error_naming_the_fmu_one_line_each(ssp_path, my_controller):
    with pytest.raises(ReplacementError) as refused:
        simulate(ssp_path, replace={"controller": my_controller}, stop_time=1.0)
    lines = str(refused.value).splitlines()
    assert len(lines) == len(LEFT_OUT) and refused.value.mismatches == tuple(lines)
    assert all(line.startswith("MyController.fmu: ") and line.endswith("(replace_missing='warn' leaves it out)")
               for line in lines)
    assert {re.search(r"'controller\.(\w+)'", line).group(1) for line in lines} == LEFT_OUT
    assert ("MyController.fmu: parameter 'controller.time_constant' (bound by resources/fine_pointing.ssv) is not a "
            "variable of the FMU") in lines[5]
    assert pickle.loads(pickle.dumps(refused.value)).mismatches == refused.value.mismatches  # campaign workers


def test_mismatched_connectors_are_refused_whatever_replace_missing_says(ssp_path, my_controller, tmp_path):
    bad = _variant(my_controller, tmp_path, "Bad.fmu",
                   _replace('<Real unit="rad" start="0.0"/>', '<Real start="0.0"/>'),
                   _replace('<Real unit="rad.s" start="0.0"/>', '<Real unit="s" start="0.0"/>'),
                   _replace('name="command"', 'name="cmd"'))
    with pytest.raises(ReplacementError) as refused:
        simulate(ssp_path, replace={"controller": bad}, replace_missing="warn", stop_time=1.0)
    # no unit on the measurement is taken as the SSD's rad (test_a_pythonfmu_controller_without_units_...)
    assert str(refused.value).splitlines() == [
        "Bad.fmu: connector 'controller.command' (connected to table.command): the SSD wants an output Real in 'm', "
        "the FMU has no variable 'command' (did you mean 'command_limit', 'cmd'?)",
        "Bad.fmu: connector 'controller.integral': the SSD wants an output Real in 'rad.s', the FMU has an output "
        "Real in 's' (s, not s.rad)"]


ARCSEC_FACTOR = 4.84813681109536e-06  # the rad of an arcsec, as a modelDescription writes it


@pytest.mark.filterwarnings("ignore::cosim.errors.CosimWarning")
def test_a_controller_in_arcsec_and_mm_is_converted_on_its_connections(ssp_path, my_controller, tmp_path):
    # the same PID in other units: y in arcsec, u in mm, the gains rescaled so that it commands the same attach point
    scale = 1000.0 * ARCSEC_FACTOR
    gains = {"kp": 0.45, "ki": 0.015, "kd": 4.5}
    edits = [_replace('<Unit name="m"><BaseUnit m="1"/></Unit>',
                      '<Unit name="m"><BaseUnit m="1"/></Unit><Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>'
                      f'<Unit name="arcsec"><BaseUnit rad="1" factor="{ARCSEC_FACTOR!r}"/></Unit>'
                      f'<Unit name="arcsec.s"><BaseUnit rad="1" s="1" factor="{ARCSEC_FACTOR!r}"/></Unit>'),
             _replace('<Real unit="rad" start="0.0"/>', '<Real unit="arcsec" start="0.0"/>'),
             _replace('<Real unit="m" start="0.0"/>', '<Real unit="mm" start="0.0"/>'),
             _replace('<Real unit="rad.s" start="0.0"/>', '<Real unit="arcsec.s" start="0.0"/>')]
    other = _variant(my_controller, tmp_path, "InArcsec.fmu", *edits)
    options = dict(replace_missing="warn", stop_time=60.0)
    si = simulate(ssp_path, replace={"controller": my_controller}, parameters={"sensor.noise_rms": 0.0}, **options)
    converted = simulate(ssp_path, replace={"controller": other}, **options, parameters={
        "sensor.noise_rms": 0.0, "controller.command_limit": 5.0,
        **{f"controller.{name}": value * scale for name, value in gains.items()}})
    # the loop is the same to round-off of the conversions; the controller's own columns are in its units
    assert np.allclose(converted.data["vehicle.attitude"], si.data["vehicle.attitude"], rtol=0, atol=1e-15)
    assert np.allclose(converted.data["table.position"], si.data["table.position"], rtol=0, atol=1e-15)
    assert np.allclose(converted.data["controller.command"], 1000.0 * si.data["controller.command"], rtol=1e-12)
    assert np.allclose(converted.data["controller.integral"] * ARCSEC_FACTOR, si.data["controller.integral"],
                       rtol=1e-12, atol=1e-20)
    assert np.abs(si.data["vehicle.attitude"]).max() > 1e-4  # not a trivial run


def test_a_parameter_in_another_unit_of_its_quantity_is_converted_else_refused_naming_the_fmu(
        ssp_path, my_controller, tmp_path):
    period = '<Real unit="s" start="0.5" min="0.0"/>'
    in_ms = _variant(my_controller, tmp_path, "InMs.fmu",
                     _replace('<Unit name="s">', '<Unit name="ms"><BaseUnit s="1" factor="0.001"/></Unit>\n'
                                                  '    <Unit name="s">'),
                     _replace(period, period.replace('"s"', '"ms"')))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CosimWarning)
        result = simulate(ssp_path, replace={"controller": in_ms}, replace_missing="warn", stop_time=1.0)
    assert result.parameters["controller.sample_period"] == pytest.approx(500.0, rel=1e-15)  # 0.5 s in ms
    in_m = _variant(my_controller, tmp_path, "InM.fmu", _replace(period, period.replace('"s"', '"m"')))
    no_unit = _variant(my_controller, tmp_path, "NoUnit.fmu", _replace(period, period.replace(' unit="s"', "")))
    for fmu, problem in ((in_m, "is given in 's', which does not convert to the variable's 'm' (s, not m)"),
                         (no_unit, "is given in 's' but the variable has no unit")):
        with pytest.raises(ReplacementError) as refused:
            simulate(ssp_path, replace={"controller": fmu}, replace_missing="warn", stop_time=1.0)
        assert refused.value.mismatches == (f"{fmu.name}: parameter 'controller.sample_period' (bound by "
                                            f"resources/fine_pointing.ssv) {problem}",)


def test_a_unit_of_factor_0_is_refused_naming_the_unit_and_the_file(ssp_path, my_controller, tmp_path):
    zero = _variant(my_controller, tmp_path, "Zero.fmu",
                    _replace('<Unit name="s"><BaseUnit s="1"/>', '<Unit name="s"><BaseUnit s="1" factor="0"/>'))
    with pytest.raises(ReplacementError) as refused:
        simulate(ssp_path, replace={"controller": zero}, replace_missing="warn", stop_time=1.0)
    assert refused.value.mismatches == ("Zero.fmu: unit 's' has BaseUnit factor 0.0 and offset 0.0; a unit's factor "
                                        "must be finite and not 0, its offset finite",)
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text('<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
                   ' xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"><ssd:Units>'
                   '<ssc:Unit name="ms"><ssc:BaseUnit s="1" factor="0"/></ssc:Unit></ssd:Units>'
                   '</ssd:SystemStructureDescription>')
    with pytest.raises(CosimError, match=r"^SystemStructure.ssd: unit 'ms' has BaseUnit factor 0.0 "):
        ssd_units(ssd)


def test_a_wrong_causality_or_type_is_one_line(ssp_path, my_controller, tmp_path):
    bad = _variant(my_controller, tmp_path, "Typed.fmu",
                   _replace('name="integral"', 'name="integral_"'), _replace('name="limited"', 'name="integral"'))
    with pytest.raises(ReplacementError, match=r"^Typed.fmu: connector 'controller.integral': the SSD wants an "
                                               r"output Real in 'rad.s', the FMU has an output Boolean$"):
        simulate(ssp_path, replace={"controller": bad}, replace_missing="warn", stop_time=1.0)


@pytest.mark.parametrize("replace, missing, error, message", [
    ({"controler": "x.fmu"}, "error", CosimError, r"replace: tethered_pointing.ssp has no component 'controler' "
                                                  r"\(did you mean 'controller'\?\)"),
    ({"controller": "nowhere/Missing.fmu"}, "error", ReplacementError,
     r"^nowhere/Missing.fmu: no such file, not an FMU to replace component 'controller' of tethered_pointing.ssp$"),
    (["controller"], "error", CosimTypeError, r"replace must be a mapping of component names to FMU paths"),
    ({"controller": 3}, "error", CosimTypeError, r"replace: controller must be a path"),
    ({}, "ignore", CosimError, r"unknown replace_missing 'ignore' \(choose error, warn\)"),
])
def test_bad_replacements_are_refused_in_one_line(ssp_path, replace, missing, error, message):
    with pytest.raises(error, match=message):
        simulate(ssp_path, replace=replace, replace_missing=missing, stop_time=1.0)


def test_an_invalid_fmu_is_refused_naming_it(ssp_path, my_controller, tmp_path):
    broken = _variant(my_controller, tmp_path, "Broken.fmu", _replace('causality="input"', 'causality="sideways"'))
    with pytest.raises(ReplacementError, match=r"^Broken.fmu: invalid FMU"):
        simulate(ssp_path, replace={"controller": broken}, stop_time=1.0)


def test_the_users_fmus_own_message_is_formatted_as_fmi_says(ssp_path, my_controller):
    # its logger call is logger(env, name, status, category, "%s", message): the printf format with its argument
    with pytest.raises(cosim.FmuError) as failed:
        simulate(ssp_path, replace={"controller": my_controller}, replace_missing="warn",
                 parameters={"controller.sample_period": 0.0}, stop_time=1.0)
    assert ("controller: exitInitializationMode failed at t = 0.0 s: sample_period must "
            "be positive and finite, got 0 s (") in str(failed.value)
    assert "%s" not in str(failed.value)


# the run

@pytest.fixture(scope="module")
def pid_run(ssp_path, my_controller):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = cosim.simulate(ssp_path, replace={"controller": my_controller}, replace_missing="warn",
                                stop_time=60.0)
    return result, [str(w.message) for w in caught if issubclass(w.category, CosimWarning)]


def test_left_out_is_warned_and_logged(pid_run):
    result, warned = pid_run
    assert len(warned) == len(LEFT_OUT) and all(w.endswith("; left out") for w in warned)
    logged = [r.message for r in result.log if r.category == "replacement"]
    assert logged == warned
    assert result.configuration["replace"] == {"controller": str(Path(result.configuration["replace"]["controller"]))}


def test_the_loop_closes_on_the_users_fmu_and_its_law_is_the_pid(pid_run):
    result, _ = pid_run
    names = result.data.dtype.names
    assert {"controller.command", "controller.integral", "controller.limited"} <= set(names)
    assert not any(name.startswith("controller.") and name.split(".")[1] in LEFT_OUT for name in names)
    assert "controller.time_constant" not in result.parameters and result.parameters["controller.sample_period"] == 0.5
    # an independent replay of the PID from the recorded measurement: every 0.5 s (10 steps), on the value held
    measurement, command = result["sensor.measurement"], result["controller.command"]
    kp, ki, kd, period = 0.45, 0.015, 4.5, 0.5
    integral, previous = 0.0, None
    for tick in range(0, len(result.time) - 1, 10):
        y = measurement[tick]
        integral += period * y
        u = -(kp * y + ki * integral + kd * (y - (y if previous is None else previous)) / period)
        previous = y
        assert command[tick + 1] == pytest.approx(u, rel=1e-12, abs=1e-18)  # held from the sample's step on
    assert abs(result["table.position"][-1] - command[-1]) < 2.6e-6  # the table follows, to its resolution


def test_the_cli_runs_with_replace_and_refuses_in_lines_naming_the_fmu(ssp_path, my_controller, tmp_path, capsys):
    arguments = ["run", str(ssp_path), "--stop-time", "2", "--out", str(tmp_path / "out"), "--no-plot",
                 "--replace", f"controller={my_controller}"]
    assert cli.main(arguments) == 2
    error = capsys.readouterr().err.splitlines()
    assert len(error) == len(LEFT_OUT)
    assert all(line.startswith("tethered-pointing: error: MyController.fmu: ") for line in error)
    assert all(line.endswith("(--replace-missing warn leaves it out)") for line in error[1:])  # its words here
    assert cli.main(arguments + ["--replace-missing", "warn"]) == 0
    captured = capsys.readouterr()
    assert "the comparison with the paper and the figure are of the paper's controller; left out" in captured.out
    # each left-out parameter once, as a warning before the run (it was printed again after it, as a log record)
    warned = captured.err.splitlines()
    assert len(warned) == len(set(warned)) == len(LEFT_OUT), captured.err
    assert all(line.startswith("tethered-pointing: warning: MyController.fmu: ") and line.endswith("; left out")
               for line in warned)
    assert "MyController.fmu: " not in captured.out
    assert (tmp_path / "out" / "tethered_pointing-fine_pointing.csv").read_text().splitlines()[0].startswith("time,controller.command")
    assert cli.main(arguments[:-1] + ["controller", "--replace-missing", "warn"]) == 2
    assert "--replace 'controller': expected component=FMU" in capsys.readouterr().err
    assert cli.main(arguments[:-2] + ["--replace-missing", "warn"]) == 2
    assert capsys.readouterr().err == ("tethered-pointing: error: --replace-missing applies to a component replaced "
                                       "with --replace; none is\n")


@pytest.mark.filterwarnings("ignore::cosim.errors.CosimWarning")
def test_a_checkpoint_records_the_replacement_and_refuses_another_fmu(ssp_path, my_controller, tmp_path,
                                                                      kept_checkpoints):
    options = dict(stop_time=4.0, replace_missing="warn")
    whole = simulate(ssp_path, replace={"controller": my_controller}, checkpoint=tmp_path / "run.ckpt",
                     checkpoint_every=1.0, **options)
    (tmp_path / "middle.ckpt").write_bytes(kept_checkpoints[40])
    resumed = simulate(ssp_path, replace={"controller": my_controller}, resume=tmp_path / "middle.ckpt", **options)
    assert _same(whole.data, resumed.data)
    other = _variant(my_controller, tmp_path, "Other.fmu",
                     _replace('<Real unit="m/rad" start="0.45"/>', '<Real unit="m/rad" start="0.5"/>'))
    with pytest.raises(CosimError, match=r"^\S*middle.ckpt: the checkpoint was taken with replace = "
                                         r"controller=MyController.fmu \(sha256 [0-9a-f]{12}\.\.\.\), this run has "
                                         r"controller=Other.fmu \(sha256 [0-9a-f]{12}\.\.\.\)$"):
        simulate(ssp_path, replace={"controller": other}, resume=tmp_path / "middle.ckpt", **options)
    with pytest.raises(CosimError, match=r"middle.ckpt: the checkpoint was taken with replace = controller=.*"
                                         r"this run has no replacement$"):
        simulate(ssp_path, resume=tmp_path / "middle.ckpt", stop_time=4.0)
    # the command line takes --replace-missing from the checkpoint, as every option it is not given
    assert cli.main(["run", str(ssp_path), "--out", str(tmp_path / "out"), "--no-plot", "--resume",
                     str(tmp_path / "middle.ckpt"), "--replace", f"controller={my_controller}"]) == 0
    header, *_, last = (tmp_path / "out" / "tethered_pointing-fine_pointing.csv").read_text().splitlines()
    row = dict(zip(header.split(","), last.split(",")))
    assert float(row["time"]) == whole.data["time"][-1]
    assert float(row["controller.command"]) == pytest.approx(whole.data["controller.command"][-1], rel=1e-12)


@pytest.mark.parametrize("declared, flag", [('canGetAndSetFMUstate="true"', "canGetAndSetFMUstate"),
                                           ('canSerializeFMUstate="true"', "canSerializeFMUstate")])
def test_an_fmu_that_cannot_save_its_state_is_refused_a_checkpoint_before_anything_runs(
        ssp_path, my_controller, tmp_path, capsys, declared, flag):
    stateless = _variant(my_controller, tmp_path, "MyNoState.fmu", _replace(declared, declared.replace("true", "false")))
    message = (f"MyNoState.fmu: controller cannot save its state ({flag} is false), so the run cannot be "
               "checkpointed or resumed")
    with pytest.raises(ReplacementError, match=f"^{re.escape(message)}$"):
        simulate(ssp_path, replace={"controller": stateless}, replace_missing="warn", stop_time=2.0,
                 checkpoint=tmp_path / "run.ckpt")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["MyNoState.fmu"]  # no checkpoint, no .partial
    assert cli.main(["run", str(ssp_path), "--stop-time", "2", "--out", str(tmp_path / "out"), "--no-plot",
                     "--replace", f"controller={stateless}", "--replace-missing", "warn",
                     "--checkpoint", str(tmp_path / "run.ckpt")]) == 2
    assert capsys.readouterr().err.splitlines()[-1] == f"tethered-pointing: error: {message}"
    assert not (tmp_path / "run.ckpt").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CosimWarning)
        simulate(ssp_path, replace={"controller": stateless}, replace_missing="warn", stop_time=1.0)  # no checkpoint


def test_a_session_rebuilds_when_the_replacement_changes_and_matches_fresh_runs(ssp_path, my_controller):
    options = dict(stop_time=3.0, replace_missing="warn")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CosimWarning)
        fresh_pid = simulate(ssp_path, replace={"controller": my_controller}, **options)
        fresh = simulate(ssp_path, stop_time=3.0)
        with Session(ssp_path) as session:
            runs = [session.simulate(replace={"controller": my_controller}, **options),
                    session.simulate(stop_time=3.0),
                    session.simulate(replace={"controller": my_controller}, **options)]
    assert _same(runs[0].data, fresh_pid.data) and _same(runs[2].data, fresh_pid.data)
    assert _same(runs[1].data, fresh.data)


@pytest.mark.slow
def test_the_example_meets_one_requirement_and_fails_the_other_with_the_plugins_message(tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not on the PATH")
    command = [sys.executable, "-m", "pytest", str(ROOT / "examples" / "test_my_controller.py"), "-q",
               "-p", "no:cacheprovider", "--rootdir", str(tmp_path)]
    completed = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert "1 passed, 1 xfailed" in completed.stdout, completed.stdout[-3000:]
    strict = subprocess.run(command + ["--runxfail"], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert "1 failed, 1 passed" in strict.stdout, strict.stdout[-3000:]
    message = re.search(r"RequirementError: \|vehicle.attitude\| reaches (\d+\.?\d*) arcsec at t = (\d+\.?\d*) s, "
                        r"required below 100 arcsec over 0-500 s", strict.stdout)
    assert message, strict.stdout[-3000:]
    assert 150 < float(message.group(1)) < 300 and 5 < float(message.group(2)) < 40  # the offset's overshoot


def test_a_campaign_runs_on_the_replacement_and_checks_it_before_the_first_run(ssp_path, my_controller, tmp_path):
    import cosim_campaign as campaign

    text = (f'[campaign]\nssp = "{ssp_path.as_posix()}"\nstop_time = 20.0\nruns = 2\nseed = 3\n'
            f'seeds = ["sensor.seed"]\nmetrics = ["true_attitude_rms_10_20"]\noutput = "out"\n'
            f'replace = {{ controller = "{my_controller.as_posix()}" }}\nMISSING\n'
            f'[grid]\n"controller.kp" = [0.45, 0.6]\n')
    path = tmp_path / "pid.toml"
    path.write_text(text.replace("MISSING", ""))
    with pytest.raises(ReplacementError, match=r"^MyController.fmu: connector 'controller.attitude_prior'"):
        campaign.run_campaign(campaign.load_campaign(path), ssp_path, campaign.LocalBackend(1), progress=False,
                              plots=False)
    path.write_text(text.replace("MISSING", 'replace_missing = "warn"'))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CosimWarning)
        result = campaign.run_campaign(campaign.load_campaign(path), ssp_path, campaign.LocalBackend(1),
                                       progress=False, plots=False)
        assert [row["status"] for row in result.table] == ["ok"] * 4, [row.get("error") for row in result.table]
        # each run is the run of cosim.simulate with its seed and gain, bit for bit
        from cosim_metrics.pointing import window_metrics
        row = result.table[3]
        alone = simulate(ssp_path, replace={"controller": my_controller}, replace_missing="warn", stop_time=20.0,
                         parameters={"controller.kp": row["controller.kp"], "sensor.seed": row["sensor.seed"]})
    assert row["true_attitude_rms_10_20"] == window_metrics(alone.data, 10.0, 20.0)["true_attitude_rms_10_20"]


@pytest.mark.filterwarnings("ignore::cosim.errors.CosimWarning")
def test_events_are_the_ssds_boolean_connectors_as_for_the_original(ssp_path, my_controller):
    # the PID's first command, -0.18 mm, limited to 0.15 mm, saturates a 0.1 mm table; 'limited' is no connector
    result = cosim.simulate(ssp_path, replace={"controller": my_controller}, replace_missing="warn", stop_time=5.0,
                            parameters={"table.travel_limit": 1e-4, "controller.command_limit": 1.5e-4})
    assert result["controller.limited"].any()
    assert {event.variable for event in result.events} == {"table.saturated"}


# a user's FMU written with pythonfmu, whose Real has no unit

PCONTROLLER = '''
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class PController(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.measurement, self.command, self.kp = 0.0, 0.0, 0.45
        self.register_variable(Real("measurement", causality=Fmi2Causality.input))
        self.register_variable(Real("command", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))
        self.register_variable(Real("kp", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        self.command = -self.kp * self.measurement
        return True
'''

UNITLESS = ["controller.measurement has no unit in PController.fmu; taken as the SSD's rad, unconverted",
            "controller.command has no unit in PController.fmu; taken as the SSD's m, unconverted"]


@pytest.fixture(scope="module")
def pcontroller(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    folder = tmp_path_factory.mktemp("pcontroller")
    (folder / "pcontroller.py").write_text(PCONTROLLER)
    path = Path(FmuBuilder.build_FMU(folder / "pcontroller.py", dest=folder))
    assert all(v.unit is None for v in read_model_description(str(path)).modelVariables)  # what pythonfmu writes
    return path


def test_a_pythonfmu_controller_without_units_runs_closed_loop_in_the_ssds_units_warned_once(ssp_path, pcontroller):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(ssp_path, replace={"controller": pcontroller}, replace_missing="warn", stop_time=20.0)
    warned = [str(w.message) for w in caught if issubclass(w.category, CosimWarning)]
    assert [line for line in warned if "has no unit" in line] == UNITLESS  # one line each, once
    assert [r.message for r in result.log if r.category == "replacement"][:2] == UNITLESS
    # unconverted: the law replayed on the recorded rad gives the recorded m, the command held from the next step
    measurement, command = result.data["sensor.measurement"], result.data["controller.command"]
    assert np.array_equal(command[1:], -0.45 * measurement[:-1])
    assert np.abs(result.data["table.position"][-1] - command[-1]) < 2.6e-6 and np.abs(measurement).max() > 1e-6


def test_a_pythonfmu_controller_with_a_wrong_declared_unit_is_still_refused(ssp_path, pcontroller, tmp_path):
    wrong = tmp_path / "PController.fmu"
    wrong.write_bytes(_fmu_with(pcontroller.read_bytes(), lambda text: _replace(
        "<LogCategories>", '<UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions><LogCategories>')(
        _replace('causality="input">\n\t\t\t<Real start="0"/>', 'causality="input">\n\t\t\t<Real unit="s" start="0"/>')(
            text)), keep_guid=True))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ReplacementError) as refused:
            simulate(ssp_path, replace={"controller": wrong}, replace_missing="warn", stop_time=1.0)
    assert str(refused.value).splitlines() == [
        "PController.fmu: connector 'controller.measurement' (connected to sensor.measurement): the SSD wants an "
        "input Real in 'rad', the FMU has an input Real in 's' (s, not rad)"]
    assert not [w for w in caught if issubclass(w.category, CosimWarning)]  # nothing warned of a refused FMU


def test_the_cli_warns_of_a_unitless_connector_once_in_one_line(ssp_path, pcontroller, tmp_path, capsys):
    assert cli.main(["run", str(ssp_path), "--stop-time", "2", "--out", str(tmp_path / "out"), "--no-plot",
                     "--replace", f"controller={pcontroller}", "--replace-missing", "warn"]) == 0
    error = capsys.readouterr().err.splitlines()
    assert [line for line in error if "has no unit" in line] == [f"tethered-pointing: warning: {line}"
                                                                 for line in UNITLESS]
