"""Every refusal of an ``.ssv`` names the ``.ssp`` the user gave, then the file inside it (issue 22).

The parameter files are the user's only inside their archive, but their refusals named the ``.ssv`` alone
(``vehicle.ssv: parameter 'mass': 'abc' is not a number``) wherever they were read outside ``simulate``: the
command line's run (which reads the sets to name the run), ``validate``, a campaign's check.  Now the archive's
reader names both, once, from every entry point.
"""
import pytest

from cosim.errors import CosimError
from cosim.simulation import simulate
from cosim_campaign import load_campaign, run_campaign
from cosim_cli import main as cli

from archive_edits import _members, _write_zip

BROKEN = {  # the archive member, and what an edit of it is refused with
    "resources/fine_pointing/vehicle.ssv": ("<ssv:Real value=\"", "<ssv:Real value=\"abc"),
    "resources/no_cm_estimation.ssv": ("</ssv:Parameters>", "<ssv:Parameter name=\"x\"/></ssv:Parameters>"),
}


@pytest.fixture(params=list(BROKEN))
def broken(request, ssp_path, tmp_path):
    """(an SSP whose ``member`` is broken, the member, the parameter set that reads it: None for the default)"""
    member = request.param
    members = _members(ssp_path)
    old, new = BROKEN[member]
    assert old.encode() in members[member]
    members[member] = members[member].replace(old.encode(), new.encode(), 1)
    path = _write_zip(tmp_path / "mine.ssp", members)
    return path, member, None if "/fine_pointing/" in member else "no_cm_estimation"


def _named(message, member, first="mine.ssp"):
    """One line that starts with the user's file (after the command line's prefix) and names the .ssp once, then
    the member."""
    assert "\n" not in message.strip()
    assert message.removeprefix("tethered-pointing: error: ").startswith(f"{first}: "), message
    assert f" {member}: " in message and message.count("mine.ssp") == 1, message


def test_the_api_names_the_ssp_and_the_ssv(broken):
    path, member, parameter_set = broken
    with pytest.raises(CosimError) as refused:
        simulate(path, stop_time=1, parameter_set=parameter_set)
    _named(str(refused.value), member)


def test_the_command_line_run_and_validate_name_the_ssp_and_the_ssv(broken, capsys):
    path, member, parameter_set = broken
    options = ["--params", parameter_set] if parameter_set else []
    assert cli.main(["run", str(path), "--stop-time", "1", "--out", str(path.parent / "out"), *options]) == 2
    _named(capsys.readouterr().err, member)
    assert cli.main(["validate", str(path)]) == 2
    _named(capsys.readouterr().err, member)


def test_a_campaign_names_the_ssp_and_the_ssv(broken):
    path, member, parameter_set = broken
    chosen = f'parameter_set = "{parameter_set}"\n' if parameter_set else ""
    (path.parent / "c.toml").write_text(f'[campaign]\nname = "c"\nssp = "{path}"\nstop_time = 2.0\nseed = 1\n'
                                        f'{chosen}metrics = ["qbar_rms_0_2"]\noutput = "out"\n')
    with pytest.raises(CosimError) as refused:
        run_campaign(load_campaign(path.parent / "c.toml"), path)
    _named(str(refused.value), member, first="c.toml")
    assert f"mine.ssp: {member}: " in str(refused.value)
