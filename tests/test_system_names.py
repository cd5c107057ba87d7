"""A built system is named without a path, by every command and the API (issue 23, item 2): one lookup,
``cosim.api.system_path``, over ``cosim.systems`` (a search path of folders, which knows no tethers)."""
import pytest

import cosim
from cosim import api, systems
from cosim.errors import CosimError
from cosim_campaign.spec import load_campaign
from cosim_cli import main as cli


@pytest.mark.parametrize("text, name", [("kite_orbit", True), ("tethered_pointing", True), ("kite_orbit.ssp", False),
                                        ("./kite_orbit", False), ("build/ssp/kite_orbit.ssp", False),
                                        ("KITE.SSP", False), ("..", False), ("", False),
                                        ("MyController.fmu", False), ("c1.toml", False), ("kite.v2", False)])
def test_a_name_has_no_folder_and_no_suffix(text, name):
    assert systems.is_name(text) is name


def test_a_file_in_the_current_folder_is_a_path_whatever_its_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "kite_orbit").write_text("a file\n")
    assert not systems.is_name("kite_orbit")
    (tmp_path / "c1.toml").write_text("not = [a campaign\n")
    assert cli.main(["validate", "c1.toml"]) == 2
    assert capsys.readouterr().err.startswith("tethered-pointing: error: c1.toml: not valid TOML")
    assert cli.main(["info", "MyController.fmu"]) == 2
    assert capsys.readouterr().err.strip() == "tethered-pointing: error: MyController.fmu: no such file"


def test_a_name_is_found_in_the_first_folder_that_has_it_and_a_missing_one_is_refused_with_the_names(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    for folder, names in ((first, ["lab"]), (second, ["lab", "orbit"])):
        folder.mkdir()
        for name in names:
            (folder / f"{name}.ssp").write_bytes(b"PK")
    (second / "notes.txt").write_text("not a system\n")
    assert systems.find("lab", [first, second]) == first / "lab.ssp"
    assert systems.find("orbit", [first, second]) == second / "orbit.ssp"
    assert systems.known([first, second, tmp_path / "missing"]) == ["lab", "orbit"]
    with pytest.raises(CosimError) as raised:
        systems.find("orbt", [first, second])
    assert str(raised.value) == (f"no system named 'orbt' in {first}, {second} (did you mean 'orbit'?); "
                                 "or give the path of an .ssp file")
    with pytest.raises(CosimError, match=r"in .*empty \(there are none\); or give the path of an \.ssp file$"):
        systems.find("lab", [tmp_path / "empty"])


@pytest.fixture
def built_here(monkeypatch, built):
    """The lookup pointed at the session's build (the default system's folder), not the checkout's."""
    fmus, ssp = built
    monkeypatch.setattr(api, "_build", lambda out=None, announce=None: api.Built(list(fmus), ssp))
    return ssp


def test_the_api_and_every_command_take_a_systems_name(built_here, tmp_path, capsys):
    kite = built_here.with_name("kite_orbit.ssp")
    assert api.system_path("kite_orbit") == kite and api.system_path(None) == built_here
    assert api.system_path("elsewhere/kite_orbit.ssp") == api.Path("elsewhere/kite_orbit.ssp")  # a path as it is
    result = cosim.simulate("kite_orbit", stop_time=1.0, outputs=["vehicle.attitude"])
    assert result.configuration["ssp"] == str(kite)
    assert cli.main(["info", "kite_orbit"]) == 0
    assert capsys.readouterr().out.startswith("kite_orbit.ssp: SSP 1.0 system 'KiteOrbit'")
    assert cli.main(["validate", "tethered_pointing"]) == 0
    assert "tethered_pointing.ssp: valid SSP 1.0" in capsys.readouterr().out
    assert cli.main(["run", "kite_orbit", "--stop-time", "1", "--no-plot", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "kite_orbit-local_vertical.csv").is_file()


def test_an_unknown_name_is_one_line_with_the_known_ones(built_here, tmp_path, capsys):
    assert cli.main(["run", "kite_orbt", "--stop-time", "1", "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error == (f"tethered-pointing: error: no system named 'kite_orbt' in {built_here.parent} (did you mean "
                     "'kite_orbit', 'kite_orbit_fmi3'?); or give the path of an .ssp file\n")
    with pytest.raises(CosimError, match="no system named 'lab'"):
        cosim.simulate("lab", stop_time=1.0)


def test_a_campaign_file_names_a_system(built_here, tmp_path, capsys):
    plan = load_campaign(api.Path(__file__).resolve().parent.parent / "examples" / "kite_robustness.toml")
    assert plan.ssp_path == api.Path("kite_orbit") and api.system_path(plan.ssp_path) == \
        built_here.with_name("kite_orbit.ssp")
    path = tmp_path / "c.toml"
    path.write_text("[campaign]\nssp = 'kite_orbit'\nseed = 1\nstop_time = 2.0\nmetrics = ['qbar_rms_0_2']\n")
    assert cli.main(["validate", str(path)]) == 0
    assert capsys.readouterr().out == "c.toml: valid campaign, 1 run (1 grid point x 1); every value checked by the FMUs\n"


def test_a_campaign_files_misspelt_system_is_refused_naming_the_file(built_here, tmp_path, capsys):
    # `ssp = "kite_orbt"` said `no system named 'kite_orbt' ...` without saying which file names it
    path = tmp_path / "t4.toml"
    path.write_text("[campaign]\nssp = 'kite_orbt'\nseed = 1\nstop_time = 2.0\nmetrics = ['qbar_rms_0_2']\n")
    assert cli.main(["campaign", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert capsys.readouterr().err.startswith(f"tethered-pointing: error: {path}: ssp: no system named 'kite_orbt' "
                                              f"in {built_here.parent} (did you mean 'kite_orbit'")
    from dataclasses import replace

    from cosim_campaign import campaign_system

    named = replace(load_campaign(path), ssp_path=api.Path("kite_orbit"))  # a name it finds: the built file
    assert campaign_system(named, api.system_path) == built_here.with_name("kite_orbit.ssp")
