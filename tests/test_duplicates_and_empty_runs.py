"""No silent pass, no silent drop (issue 22, item 2): duplicates refused naming both places, no run of zero steps."""
import pytest

import cosim_campaign as campaign
from cosim.errors import CosimError
from cosim.simulation import simulate
from cosim_cli import main as cli
from archive_edits import _members, _write_zip

VEHICLE_SSV = "resources/fine_pointing/vehicle.ssv"
CM_OFFSET = b'<ssv:Parameter name="cm_offset"><ssv:Real value="0.0006" unit="m"/></ssv:Parameter>'


def _one_line(capsys, argv, expected):
    assert cli.main(argv) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and expected in error, error


def test_a_parameter_given_twice_in_an_ssv_is_refused_naming_both_elements(ssp_path, tmp_path, capsys):
    members = _members(ssp_path)
    assert CM_OFFSET in members[VEHICLE_SSV]
    members[VEHICLE_SSV] = members[VEHICLE_SSV].replace(
        CM_OFFSET, CM_OFFSET + CM_OFFSET.replace(b"0.0006", b"0.0009"))
    path = _write_zip(tmp_path / "twice.ssp", members)
    _one_line(capsys, ["run", str(path), "--stop-time", "1", "--out", str(tmp_path / "out")],
              "vehicle.ssv: parameter 'cm_offset' is given twice, by its Parameter elements 2 and 3; keep one")


def test_a_parameter_bound_twice_in_the_ssd_is_refused_naming_both_bindings(ssp_path, tmp_path, capsys):
    members = _members(ssp_path)
    members["resources/fine_pointing/vehicle2.ssv"] = members[VEHICLE_SSV].replace(b"0.0006", b"0.0009")
    binding = b'<ssd:ParameterBinding source="resources/fine_pointing/vehicle.ssv"/>'
    assert binding in members["SystemStructure.ssd"]
    members["SystemStructure.ssd"] = members["SystemStructure.ssd"].replace(
        binding, binding + binding.replace(b"vehicle.ssv", b"vehicle2.ssv"))
    path = _write_zip(tmp_path / "bound.ssp", members)
    _one_line(capsys, ["run", str(path), "--stop-time", "1", "--out", str(tmp_path / "out")],
              "SystemStructure.ssd: parameter 'vehicle.initial_attitude' is bound twice, by "
              "resources/fine_pointing/vehicle.ssv and by resources/fine_pointing/vehicle2.ssv; keep one")


def test_the_shipped_component_and_system_bindings_of_one_parameter_are_two_levels_not_a_duplicate(ssp_path):
    # vehicle.ssv (component level) and fine_pointing.ssv (system level) both name vehicle.cm_offset, on purpose
    assert simulate(ssp_path, stop_time=0.5).data.shape[0] > 1


@pytest.mark.parametrize("stop", [1e-12, 4e-11])  # within the tolerance of a whole step: zero steps
def test_a_run_shorter_than_one_communication_step_is_refused(ssp_path, stop):
    with pytest.raises(CosimError, match=rf"^tethered_pointing.ssp: stop time {stop!r} s is less than one "
                                         r"communication step of 0.05 s after the start time 0.0 s$"):
        simulate(ssp_path, stop_time=stop)


def test_one_step_still_runs(ssp_path):
    assert list(simulate(ssp_path, stop_time=0.05).data["time"]) == [0.0, 0.05]


def _grid_refused(tmp_path, ssp_path, file_name, grid_line, message):
    """A campaign whose [grid] is ``grid_line`` is refused with ``message`` before any run."""
    path = tmp_path / file_name
    path.write_text(f"""
[campaign]
ssp = "{ssp_path.as_posix()}"
stop_time = 30.0
seed = 1
metrics = ["qbar_rms_20_30"]
output = "out"
[grid]
{grid_line}
""", encoding="utf-8")
    plan = campaign.load_campaign(path)
    with pytest.raises(CosimError, match=message):
        campaign.run_campaign(plan, ssp_path, progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("values", ["[0.2, 0.2]", "[0.2, 0.5, 2e-1]"])
def test_two_equal_grid_points_are_refused_not_journalled_as_a_retry(tmp_path, ssp_path, values):
    last = values.count(",") + 1
    _grid_refused(tmp_path, ssp_path, "twice.toml", f'"controller.time_constant" = {values}',
                  rf"^twice.toml \[grid\]: 'controller.time_constant' lists 0.2 twice \(values 1 and {last}\), "
                  "which would be one run counted twice")


def test_zero_and_negative_zero_are_one_grid_point_refused_as_a_duplicate(tmp_path, ssp_path):
    # -0.0 and 0.0 are the same parameter value; their texts differ, so they were two journal keys and two runs
    _grid_refused(tmp_path, ssp_path, "zeros.toml", '"vehicle.cm_offset" = [0.0, 1e-3, -0.0]',
                  r"^zeros.toml \[grid\]: 'vehicle.cm_offset' lists 0.0 twice \(values 1 and 3: 0.0 and -0.0\), "
                  r"which would be one run counted twice; list it once$")
