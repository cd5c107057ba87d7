"""Reliability (issue 6): bad input gets one clear line, faults lose nothing, runs are reproducible.

Every refusal is checked through the command line (one line on stderr naming
what is wrong, exit status 2), which calls the Python API that raises
:class:`CosimError` with the same message.  tests/README.md lists the cases.
"""
import io
import math
import pickle
import re
import signal
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from cosim.content_guid import GUID_MEMBER, content_guid
from cosim import checkpoint
from cosim_cli import main as cli
from cosim.errors import CosimError, FmuError
from cosim.recorder import partial_path, read_csv
from cosim.simulation import simulate
from cosim.instance import Slave
from cosim_tools.soak import soak

ROOT = Path(__file__).resolve().parents[1]


# helpers: the valid SSP with one thing changed


def _members(path):
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def _write_zip(path, members):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def _fmu_with(data: bytes, edit=None, drop=(), keep_guid=False) -> bytes:
    """An FMU's bytes with its modelDescription edited (the GUID recomputed unless ``keep_guid``)."""
    members = _members(io.BytesIO(data))
    for name in drop:
        members.pop(name)
    if edit is not None:
        members["modelDescription.xml"] = edit(members["modelDescription.xml"].decode()).encode()
    if not keep_guid:
        guid = content_guid(members)
        members["modelDescription.xml"] = re.sub(rb'\bguid="[^"]*"', f'guid="{guid}"'.encode(),
                                                 members["modelDescription.xml"], count=1)
        members[GUID_MEMBER] = guid.encode() + b"\n"
    buffer = io.BytesIO()
    _write_zip(buffer, members)
    return buffer.getvalue()


def _ssp_with(ssp_path, tmp_path, ssd=None, fmus=None, extra=None, drop=()):
    """A copy of the valid SSP: ``ssd`` edits the SSD text, ``fmus`` maps an FMU name to a bytes edit."""
    members = _members(ssp_path)
    if ssd is not None:
        members["SystemStructure.ssd"] = ssd(members["SystemStructure.ssd"].decode()).encode()
    for name, edit in (fmus or {}).items():
        members[f"resources/{name}.fmu"] = edit(members[f"resources/{name}.fmu"])
    for name in drop:
        members.pop(name)
    members.update(extra or {})
    return _write_zip(tmp_path / "case.ssp", members)


def _refused(capsys, path, message, *options):
    """The CLI answers with one line containing ``message`` and status 2, and simulate() raises it."""
    status = cli.main(["run", str(path), "--stop-time", "1", "--out", str(Path(path).parent / "out")] + list(options))
    error = capsys.readouterr().err
    assert status == 2, error
    assert error.startswith("cosim: error: ") and error.count("\n") == 1, error
    assert message in error, error
    return error


# SSP / SSD


def _replace(old, new, count=1):
    def edit(text):
        assert old in text
        return text.replace(old, new, count)
    return edit


SSD_CASES = {
    "not XML": (lambda text: text[:200], "not well-formed XML"),
    "external entity": (lambda text: text.replace(
        "<ssd:SystemStructureDescription", '<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>'
        "<ssd:SystemStructureDescription", 1), "DOCTYPE or entities is refused"),
    "entity expansion": (lambda text: text.replace(
        "<ssd:SystemStructureDescription", '<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
        "<ssd:SystemStructureDescription", 1), "DOCTYPE or entities is refused"),
    "UTF-16 entity": (lambda text: None, "DOCTYPE or entities is refused"),  # built in the test
    "wrong namespace": (_replace("http://ssp-standard.org/SSP1/SystemStructureDescription",
                                 "http://example.org/SSD", 1), "expected ssd:SystemStructureDescription"),
    "wrong version": (_replace('version="1.0" name=', 'version="2.0" name='), "SSP version '2.0'"),
    "missing FMU": (_replace("resources/Autocollimator.fmu", "resources/Nothing.fmu"),
                    "component 'sensor' refers to 'resources/Nothing.fmu', which is not in the archive"),
    "FMU outside the archive": (_replace("resources/Autocollimator.fmu", "/etc/passwd"),
                                "source of component 'sensor' '/etc/passwd' is not a path inside the archive"),
    "binding outside the archive": (_replace("resources/fine_pointing.ssv", "../fine_pointing.ssv"),
                                    "is not a path inside the archive"),
    "unknown component": (_replace('startElement="vehicle"', 'startElement="truck"'),
                          "names unknown component 'truck'"),
    "unknown connector": (_replace('startConnector="attitude"', 'startConnector="heading"'),
                          "names unknown connector 'vehicle.heading'"),
    "type mismatch": (_replace('<ssd:Connector name="attitude" kind="input"><ssc:Real unit="rad"/>',
                               '<ssd:Connector name="attitude" kind="input"><ssc:Integer/>'),
                      "connector 'sensor.attitude' is Integer but the FMU variable is Real"),
    "unit mismatch": (_replace('<ssd:Connector name="attach_point" kind="input"><ssc:Real unit="m"/>',
                               '<ssd:Connector name="attach_point" kind="input"><ssc:Real unit="rad"/>'),
                      "connector 'vehicle.attach_point' has unit 'rad'"),
    "connection type mismatch": (_replace(
        'startElement="table" startConnector="position" endElement="vehicle"',
        'startElement="table" startConnector="saturated" endElement="vehicle"'), "joins a Boolean to a Real"),
    "input connected twice": (_replace(
        "</ssd:Connections>",
        '<ssd:Connection startElement="controller" startConnector="command" endElement="vehicle" '
        'endConnector="attach_point"/></ssd:Connections>'), "input vehicle.attach_point is connected twice"),
    "duplicate component": (_replace('<ssd:Component name="sensor"', '<ssd:Component name="vehicle"'),
                            "duplicate component name 'vehicle'"),
    "output into an output": (_replace('endElement="table" endConnector="command"',
                                       'endElement="table" endConnector="position"'),
                              "'table.position' is not an input of the FMU"),
}


@pytest.mark.parametrize("case", sorted(SSD_CASES))
def test_a_bad_ssd_is_refused_in_one_line(ssp_path, tmp_path, capsys, case):
    edit, message = SSD_CASES[case]
    if case == "UTF-16 entity":
        text = SSD_CASES["entity expansion"][0](_members(ssp_path)["SystemStructure.ssd"].decode())
        text = text.replace('encoding="UTF-8"', 'encoding="UTF-16"')
        path = _ssp_with(ssp_path, tmp_path, extra={"SystemStructure.ssd": text.encode("utf-16")})
    else:
        path = _ssp_with(ssp_path, tmp_path, ssd=edit)
    _refused(capsys, path, message)


def test_not_a_zip_is_refused(tmp_path, capsys):
    path = tmp_path / "x.ssp"
    path.write_bytes(b"PK\x03\x04 not really")
    _refused(capsys, path, "x.ssp: not a zip archive")


@pytest.mark.parametrize("member", ["../evil.txt", "/tmp/evil.txt", "a/../../evil.txt", "C:evil.txt"])
def test_members_outside_the_folder_are_refused_and_never_written(ssp_path, tmp_path, capsys, member):
    path = _ssp_with(ssp_path, tmp_path, extra={member: b"x"})
    _refused(capsys, path, f"member '{member}' would be extracted outside the archive folder")
    assert not (tmp_path.parent / "evil.txt").exists() and not Path("/tmp/evil.txt").exists()


def test_an_archive_that_inflates_far_beyond_its_size_is_refused_before_extracting(ssp_path, tmp_path, capsys,
                                                                                   monkeypatch):
    members = {"SystemStructure.ssd": _members(ssp_path)["SystemStructure.ssd"],
               "resources/zeros.bin": bytes(64 * 1024 * 1024)}  # 64 MB that deflate to 64 kB
    path = _write_zip(tmp_path / "bomb.ssp", members)
    extracted = []
    monkeypatch.setattr(zipfile.ZipFile, "extractall", lambda *a, **k: extracted.append(a))
    _refused(capsys, path, "far more than the archive; refused")
    assert not extracted


def test_an_input_never_connected_without_a_start_value_is_refused(ssp_path, tmp_path, capsys):
    def no_start(text):
        # the sensor's attitude input loses its connection and its start value
        return text.replace('<Real unit="rad" displayUnit="arcsec" start="0.0" />', '<Real unit="rad" />', 1)
    path = _ssp_with(ssp_path, tmp_path, fmus={"Autocollimator": lambda data: _fmu_with(data, no_start)},
                     ssd=_replace('<ssd:Connection startElement="vehicle" startConnector="attitude" '
                                  'endElement="sensor" endConnector="attitude"/>', ""))
    # FMI 2.0 requires a start value on every input, so the modelDescription validation refuses it
    _refused(capsys, path, 'Autocollimator.fmu: invalid FMU (Variable "attitude" (line 37) has no start value.)')


def _depends_on_inputs(text):
    """Every output of the FMU depends directly on every input (direct feedthrough)."""
    inputs = [str(i + 1) for i, causality in enumerate(re.findall(r'<ScalarVariable [^>]*causality="(\w+)"', text))
              if causality == "input"]
    return text.replace('dependencies=""', f'dependencies="{" ".join(inputs)}"')


def test_an_algebraic_loop_between_direct_feedthrough_outputs_is_refused(ssp_path, tmp_path, capsys):
    path = _ssp_with(ssp_path, tmp_path, fmus={name: (lambda data: _fmu_with(data, _depends_on_inputs)) for name in
                                               ("PointingController", "StepperTable", "AirBearingVehicle",
                                                "Autocollimator")})
    _refused(capsys, path, "algebraic loop through direct-feedthrough outputs: ")


def test_direct_feedthrough_without_a_loop_is_accepted(ssp_path, tmp_path):
    path = _ssp_with(ssp_path, tmp_path, fmus={"Autocollimator": lambda data: _fmu_with(data, _depends_on_inputs)})
    assert len(simulate(path, stop_time=0.1).data) == 3


# FMUs


FMU_CASES = {
    "GUID": (dict(edit=lambda t: re.sub(r'guid="[^"]*"', 'guid="{00000000-0000-0000-0000-000000000000}"', t, 1),
                  keep_guid=True), "GUID {00000000-0000-0000-0000-000000000000} does not match"),
    "binary swapped": (dict(edit=lambda t: t, keep_guid=True, drop=()), "does not match the FMU's binary"),
    "invalid modelDescription": (dict(edit=lambda t: t.replace('name="focal_length"', 'name="dynamic_range"', 1)),
                                 "Autocollimator.fmu: invalid FMU (The variable name \"dynamic_range\" (line 28) is not unique"),
    "no linux64 binary": (dict(drop=("binaries/linux64/Autocollimator.so",)), "no linux64 binary"),
    "model exchange only": (dict(edit=lambda t: re.sub(r"<CoSimulation [^>]*/>",
                                                       '<ModelExchange modelIdentifier="Autocollimator" />', t)),
                            "not a co-simulation FMU"),
}


@pytest.mark.parametrize("case", sorted(FMU_CASES))
def test_a_bad_fmu_is_refused_in_one_line(ssp_path, tmp_path, capsys, case):
    options, message = FMU_CASES[case]
    if case == "binary swapped":
        def edit(data):  # a resource changed after the build: the content GUID no longer matches
            members = _members(io.BytesIO(data))
            noise = next(name for name in members if name.endswith("/plant_fmu/noise.py"))
            members[noise] += b"\n# changed\n"
            buffer = io.BytesIO()
            _write_zip(buffer, members)
            return buffer.getvalue()
    else:
        def edit(data):
            return _fmu_with(data, **options)
    _refused(capsys, _ssp_with(ssp_path, tmp_path, fmus={"Autocollimator": edit}), message)


# parameters and --set


PARAMETER_CASES = [
    ("nothing.mass=1", "parameter 'nothing.mass' names unknown component 'nothing'"),
    ("vehicle.colour=1", "'vehicle' has no variable 'colour'"),
    ("vehicle.attitude=1", "'vehicle.attitude' is an output, not a parameter"),
    ("vehicle.seed=1.5", "'1.5' is not an integer"),
    ("controller.estimate_cm=maybe", "'maybe' is not a Boolean"),
    ("vehicle.mass=nan", "'nan' is not finite"),
    ("vehicle.inertia=inf", "'inf' is not finite"),
    ("vehicle.mass=-1", "vehicle: exitInitializationMode failed at t = 0.0 s: mass must be positive"),
    ("vehicle.inertia=0", "inertia must be positive"),
    ("vehicle.spring_stiffness=-5", "spring_stiffness must be positive"),
    ("vehicle.disturbance_torque_psd=-1e-9", "disturbance_torque_psd must be non-negative"),
    ("table.time_constant=-0.2", "time_constant must be positive"),
    ("controller.time_constant=-0.2", "time_constant"),
    ("sensor.noise_rms=-1e-6", "noise_rms must be non-negative"),
    ("sensor.dynamic_range=0", "dynamic_range must be positive"),
    ("controller.sample_period=0", "sample_period"),
]


@pytest.mark.parametrize("override, message", PARAMETER_CASES, ids=[c[0] for c in PARAMETER_CASES])
def test_a_bad_parameter_is_refused_in_one_line(ssp_path, tmp_path, capsys, override, message):
    error = _refused(capsys, ssp_path, message, "--set", override)
    if "failed at" in error:
        assert "(" in error  # the FMI call's status follows the FMU's own message


def _slave(fmu_path, tmp_path, name="unit"):
    description = read_model_description(str(fmu_path))
    return Slave(name, description, extract(str(fmu_path), str(tmp_path / name)), [])


@pytest.mark.parametrize("fmu, parameter, value, message", [
    ("AirBearingVehicle", "mass", -5.0, "mass must be positive and finite, got -5.0 kg"),
    ("AirBearingVehicle", "spring_stiffness", -1.0, "spring_stiffness must be positive"),
    ("StepperTable", "resolution", 0.0, "resolution must be positive"),
    ("Autocollimator", "noise_rms", -1.0, "noise_rms must be non-negative and finite"),
    ("PointingController", "sample_period", -0.5, "sample_period"),
    ("OrbitalSubsatellite", "tether_length", 3e5, "tether_length must be shorter than the altitude"),
])
def test_the_fmu_itself_refuses_a_bad_parameter_in_initialization(fmu_paths, tmp_path, fmu, parameter, value,
                                                                   message):
    # straight through FMI, bypassing the master's own checks: every host gets the same protection
    slave = _slave(fmu_paths[fmu], tmp_path)
    slave.set_start_value(parameter, value)
    with pytest.raises(CosimError, match=re.escape(message)) as raised:
        slave.initialize(0.0, 1.0)
    assert "exitInitializationMode failed" in str(raised.value)
    statuses = [record.status for record in slave._log]
    assert "ERROR" in statuses and "FATAL" not in statuses  # the FMU's own message, with fmi2Error
    slave.terminate()


@pytest.mark.parametrize("fmu, parameter", [("AirBearingVehicle", "mass"), ("Autocollimator", "noise_rms")])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_the_fmu_refuses_a_parameter_that_is_not_finite_when_it_is_set(fmu_paths, tmp_path, fmu, parameter, value):
    slave = _slave(fmu_paths[fmu], tmp_path)
    with pytest.raises(CosimError, match=rf"fmi2SetReal: {parameter} = {value} is not a finite number"):
        slave.set_start_value(parameter, value)
    slave.initialize(0.0, 1.0)  # nothing changed: the instance goes on with its start value
    slave.terminate()


@pytest.mark.parametrize("fmu, value", [(f, v) for f in ("AirBearingVehicle", "StepperTable", "Autocollimator",
                                                          "PointingController", "OrbitalSubsatellite")
                                        for v in (float("nan"), float("inf"))])
def test_a_nan_or_infinite_input_is_refused_where_it_is_set_and_changes_nothing(fmu_paths, tmp_path, fmu, value):
    slave = _slave(fmu_paths[fmu], tmp_path)
    slave.initialize(0.0, 10.0)
    slave.do_step(0.0, 0.05)  # a sample for the controller: the NaN arrives between samples
    slave.get_outputs()
    before = list(slave.outputs.values["Real"])
    slave.inputs.values["Real"][0] = value
    with pytest.raises(CosimError, match=rf"fmi2SetReal failed at t = 0.0 s: fmi2SetReal: \w+ = {value} is not a "
                                         "finite number"):
        slave.set_inputs()
    assert slave.failed
    slave.get_outputs()
    assert list(slave.outputs.values["Real"]) == before
    slave.terminate()


def test_slack_tether_range_and_travel_limit_are_reported_as_events_and_the_run_goes_on(ssp_path, tmp_path,
                                                                                        capsys):
    assert cli.main(["run", str(ssp_path), "--stop-time", "30", "--set", "vehicle.initial_rate=0.05",
                     "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    result = simulate(ssp_path, stop_time=30, parameters={"vehicle.initial_rate": 0.05})
    events = {event.variable: event for event in result.events}
    assert set(events) == {"vehicle.slack", "sensor.in_range", "table.saturated"}
    assert events["sensor.in_range"].initial is True and events["vehicle.slack"].initial is False
    for event in events.values():
        first = np.flatnonzero(result.data[event.variable] != result.data[event.variable][0])[0]
        assert event.first_time == result.data["time"][first]
        assert f"[EVENT] {event.variable.split('.')[0]}: event: {event.variable} became" in printed
    assert result.data["time"][-1] == 30.0


def test_a_nominal_run_has_no_events(ssp_path):
    assert simulate(ssp_path, stop_time=20).events == []


# faults lose nothing


def _child_run(ssp_path, out, *options):
    return subprocess.Popen([sys.executable, "-m", "cosim_cli", "run", str(ssp_path), "--out", str(out)]
                            + list(options), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)


def _wait_for(condition, process, timeout=60.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline, "the child never got there"
        time.sleep(0.05)


def _csv_rows(path):
    return path.read_text().count("\n") - 1 if path.exists() else 0


def _same(a, b):
    return a.dtype.names == b.dtype.names and all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


@pytest.mark.slow
def test_a_killed_run_leaves_every_completed_step_and_never_a_half_file_under_the_final_name(ssp_path, tmp_path):
    final = tmp_path / "fine_pointing.csv"
    child = _child_run(ssp_path, tmp_path, "--stop-time", "100000")
    _wait_for(lambda: _csv_rows(partial_path(final)) > 1000, child)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert not final.exists()
    partial = read_csv(partial_path(final))
    rows = len(partial)
    assert rows > 1000
    assert np.array_equal(partial["time"], np.arange(rows) * 0.05)
    reference = simulate(ssp_path, stop_time=(rows - 1) * 0.05).data
    assert _same(partial, reference)


def test_a_finished_run_replaces_its_output_atomically(ssp_path, tmp_path, monkeypatch):
    final = tmp_path / "run.csv"
    final.write_text("old results\n")
    renames = []
    original = Path.replace
    monkeypatch.setattr(Path, "replace", lambda self, target: renames.append((self, target)) or original(self,
                                                                                                          target))
    result = simulate(ssp_path, stop_time=2, output=final)
    assert renames == [(partial_path(final), final)]
    assert not partial_path(final).exists()
    assert _same(read_csv(final), result.data)


def test_a_failed_run_keeps_its_partial_file_and_the_previous_output(ssp_path, tmp_path):
    final = tmp_path / "run.csv"
    final.write_text("old results\n")
    with pytest.raises(CosimError, match="vehicle: doStep failed"):
        simulate(ssp_path, stop_time=2, output=final, parameters={"vehicle.max_step": 1e-9})
    assert final.read_text() == "old results\n"
    assert len(read_csv(partial_path(final))) >= 1


def test_a_resumed_run_gives_the_same_results_bit_for_bit(ssp_path, tmp_path, kept_checkpoints):
    kept = kept_checkpoints
    options = dict(stop_time=30, parameters={"vehicle.disturbance_torque_psd": 1e-9})
    whole = simulate(ssp_path, checkpoint=tmp_path / "run.ckpt", checkpoint_every=7.5,
                     output=tmp_path / "whole.csv", **options)
    assert sorted(kept) == [150, 300, 450, 600]
    (tmp_path / "middle.ckpt").write_bytes(kept[300])
    resumed = simulate(ssp_path, resume=tmp_path / "middle.ckpt", output=tmp_path / "resumed.csv", **options)
    assert _same(whole.data, resumed.data)
    assert (tmp_path / "whole.csv").read_bytes() == (tmp_path / "resumed.csv").read_bytes()


def test_a_resume_with_another_configuration_or_a_foreign_file_is_refused(ssp_path, tmp_path, capsys):
    simulate(ssp_path, stop_time=2, checkpoint=tmp_path / "run.ckpt")
    with pytest.raises(CosimError, match=r"run.ckpt: the checkpoint was taken with overrides = \[\]"):
        simulate(ssp_path, stop_time=2, resume=tmp_path / "run.ckpt", parameters={"sensor.seed": 2})
    (tmp_path / "junk.ckpt").write_bytes(b"junk")
    _refused(capsys, ssp_path, "junk.ckpt: not a readable checkpoint", "--resume", str(tmp_path / "junk.ckpt"))


@pytest.mark.slow
def test_a_killed_run_resumed_from_its_checkpoint_by_the_cli_matches_an_uninterrupted_run(ssp_path, tmp_path):
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    options = ["--stop-time", "300", "--checkpoint-every", "10", "--set", "sensor.seed=7"]
    child = _child_run(ssp_path, killed, "--checkpoint", str(killed / "run.ckpt"), *options)
    _wait_for(lambda: (killed / "run.ckpt").exists(), child)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert checkpoint.load(killed / "run.ckpt").tick < 6000
    assert cli.main(["run", str(ssp_path), "--out", str(killed), "--resume", str(killed / "run.ckpt")]) == 0
    assert cli.main(["run", str(ssp_path), "--out", str(whole)] + options) == 0
    assert (killed / "fine_pointing.csv").read_bytes() == (whole / "fine_pointing.csv").read_bytes()


# reproducible


def _run_in_worker(ssp_path):
    return simulate(ssp_path, stop_time=10, parameters={"vehicle.disturbance_torque_psd": 1e-9}).data


def test_same_ssp_parameters_and_seeds_give_identical_results_across_runs_processes_and_workers(ssp_path, tmp_path):
    here = _run_in_worker(ssp_path)
    assert _same(here, _run_in_worker(ssp_path))
    for workers in (1, 2):
        with ProcessPoolExecutor(workers) as pool:
            for there in pool.map(_run_in_worker, [ssp_path] * 2):
                assert _same(here, there)
    changed = simulate(ssp_path, stop_time=10, parameters={"vehicle.disturbance_torque_psd": 1e-9, "vehicle.seed": 2})
    assert not np.array_equal(here["vehicle.attitude"], changed.data["vehicle.attitude"])


# soak


def test_a_shortened_soak_keeps_memory_time_and_attitude_in_bounds(ssp_path):
    report = soak(ssp_path, hours=0.1, segments=6)
    assert report.final_time == 360.0
    assert report.samples_missed == 0
    assert [s.controller_samples for s in report.segments] == [120] * 6
    assert report.rss_growth_bytes < 2 * 1024 * 1024
    assert all(s.log_records == 0 for s in report.segments)
    arcsec = math.pi / 648000.0
    assert all(s.attitude_max < 5 * arcsec and 0 < s.attitude_rms < 2 * arcsec for s in report.segments)


def test_an_fmu_failure_carries_its_component_call_time_and_status_as_data(ssp_path, fmu_paths, tmp_path):
    with pytest.raises(FmuError) as refused:
        simulate(ssp_path, parameters={"vehicle.mass": -1}, stop_time=1.0)
    assert isinstance(refused.value, RuntimeError)
    assert refused.value.fields() == {"component": "vehicle", "function": "fmi2ExitInitializationMode", "time": 0.0,
                                      "status": "error", "model_message": refused.value.model_message}
    assert "mass must be positive" in refused.value.model_message
    slave = _slave(fmu_paths["StepperTable"], tmp_path)
    slave.initialize(0.0, 10.0)
    slave.inputs.values["Real"][0] = float("nan")
    with pytest.raises(FmuError) as refused:
        slave.set_inputs()
    assert (refused.value.component, refused.value.function, refused.value.time, refused.value.status) == (
        "unit", "fmi2SetReal", 0.0, "error")
    assert pickle.loads(pickle.dumps(refused.value)).fields() == refused.value.fields()
    slave.terminate()
