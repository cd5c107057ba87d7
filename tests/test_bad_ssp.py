"""Bad SSP input: every broken SSD, archive or system is refused in one line naming what is wrong (tests/README.md lists the cases)."""
import re
import warnings
import zipfile
from pathlib import Path

import pytest

from cosim.errors import CosimWarning
from cosim.simulation import simulate
from cosim_cli import main as cli

from archive_edits import _fmu_with, _members, _replace, _ssp_with, _write_zip
from cli_checks import _refused, _run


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
    "wrong version": (_replace('version="1.0" name=', 'version="3.0" name='), "SSP version '3.0'"),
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


def test_an_fmu_given_to_run_is_named_as_an_fmu_with_the_commands_that_take_one(tmp_path, capsys):
    """A newcomer's ``run X.fmu``: what run takes, and which commands check an FMU (not 'no SystemStructure.ssd')."""
    path = _write_zip(tmp_path / "X.fmu", {"modelDescription.xml": b"<fmiModelDescription/>"})
    error = _refused(capsys, path, "X.fmu: an FMU, not an SSP: a run takes an SSP file or a built system's name")
    assert "`tethered-pointing validate` or `tethered-pointing info`" in error


def test_a_zip_with_neither_an_ssd_nor_a_model_description_is_refused(tmp_path, capsys):
    _refused(capsys, _write_zip(tmp_path / "x.ssp", {"readme.txt": b"x"}), "x.ssp: no SystemStructure.ssd in the archive")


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
    _refused(capsys, path, 'Autocollimator.fmu: invalid FMU (Variable "attitude" (line 39) has no start value.)')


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


def test_an_open_feedback_loop_draws_a_warning_naming_the_input(ssp_path, here, capsys):
    path = _ssp_with(ssp_path, here, ssd=_replace('<ssd:Connection startElement="vehicle" startConnector="attitude" '
                                                   'endElement="sensor" endConnector="attitude"/>', ""))
    assert cli.main(_run(path)) == 0
    captured = capsys.readouterr()
    assert captured.err == ("tethered-pointing: warning: input sensor.attitude has no connection in the SSD: it stays at its "
                            "start value 0.0 (an open loop?)\n")
    assert "[WARNING] sensor: input sensor.attitude has no connection" in captured.out
    with pytest.warns(CosimWarning, match="input sensor.attitude has no connection"):
        simulate(path, stop_time=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CosimWarning)
        simulate(ssp_path, stop_time=0.1)  # the default system has every input connected
