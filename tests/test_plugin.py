"""The pytest plugin as a test author meets it: loaded everywhere but importing nothing heavy, and failures that
show the test's line and the requirement in the run's units, not the plugin's internals (issue 23, items 4-5)."""
import json
import subprocess
import sys
import time

import numpy as np
import pytest

import cosim
from cosim import ssp
from cosim_pytest.requirements import RequirementError, assert_below, assert_rms_below
from cosim_pytest.units import column_units

pytest_plugins = ["pytester"]

HEAVY = ("numpy", "fmpy", "scipy", "matplotlib", "cosim", "cosim_pytest.requirements")


def _session(folder, *options):
    """A pytest session of one trivial test in a fresh interpreter: (the heavy modules it loaded, seconds)."""
    (folder / "test_trivial.py").write_text("def test_trivial():\n    assert 1 + 1 == 2\n")
    (folder / "conftest.py").write_text(
        "import json, sys\n\n"
        "def pytest_sessionfinish(session):\n"
        f"    heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
        "    plugin = 'cosim_pytest.plugin' in sys.modules\n"
        "    open('modules.json', 'w').write(json.dumps([heavy, plugin]))\n")
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *options],
                          cwd=folder, capture_output=True, text=True)
    elapsed = time.perf_counter() - began
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads((folder / "modules.json").read_text()), elapsed


@pytest.mark.slow
def test_the_plugin_loads_in_every_session_and_imports_nothing_heavy(tmp_path):
    (tmp_path / "with").mkdir(), (tmp_path / "without").mkdir()
    timings = {"with": [], "without": []}
    for _ in range(3):  # interleaved, for the measurement printed below
        (heavy, plugin), seconds = _session(tmp_path / "with")
        assert plugin and heavy == []
        timings["with"].append(seconds)
        (heavy, plugin), seconds = _session(tmp_path / "without", "-p", "no:tethered_pointing")
        assert not plugin
        timings["without"].append(seconds)
    print(f"one-test session: {min(timings['with']):.2f} s with the plugin, "
          f"{min(timings['without']):.2f} s with -p no:tethered_pointing (best of 3)")


def test_a_column_accepts_every_unit_its_fmu_declares(ssp_path):
    """The units come from the modelDescriptions: an angle in rad, arcsec, deg, mrad; a length in m, mm, um, in."""
    units = column_units(ssp_path)
    assert set(units["vehicle.attitude"].conversions) == {"rad", "arcsec", "deg", "mrad"}
    assert set(units["table.position"].conversions) == {"m", "mm", "um", "in"}
    assert units["vehicle.attitude"].display == "arcsec" and units["table.saturated"].unit is None
    # known answers: 1 mrad = 206.26480624709636 arcsec = 0.057295779513082 deg, 1 um = 1e-3 mm
    attitude, position = 1e-3, 2.5e-6
    result = _result(ssp_path, **{"vehicle.attitude": attitude, "table.position": position})
    for unit, expected in (("rad", 1e-3), ("mrad", 1.0), ("arcsec", 206.26480624709636),
                           ("deg", 0.057295779513082323)):
        assert assert_below(result, "vehicle.attitude", 1e9, unit=unit) == pytest.approx(expected, rel=1e-15)
    for unit in ("um", "\u00b5m", "\u03bcm"):  # µm with the micro sign and with the Greek mu
        assert assert_rms_below(result, "table.position", 1e9, unit=unit) == pytest.approx(2.5, rel=1e-15)


def _result(ssp_path, **columns) -> cosim.Result:
    """A result of the system at ``ssp_path`` holding the given constant columns, 0-10 s."""
    time = np.arange(11.0)
    names = ["vehicle.attitude", "table.position", "table.saturated", *columns]
    data = np.zeros(len(time), dtype=[("time", float)] + [(name, bool if name == "table.saturated" else float)
                                                           for name in dict.fromkeys(names)])
    data["time"] = time
    for name, value in columns.items():
        data[name] = value
    return cosim.Result(data, {}, {}, {"ssp": str(ssp_path), "parameter_set": None})


@pytest.mark.parametrize("call, message", [
    ("assert_rms_below(result, 'vehicle.attitude', 2.0)",
     "vehicle.attitude is in rad; say which unit the bound is in: unit='arcsec' (or 'rad', 'deg', 'mrad')"),
    ("assert_rms_below(result, 'vehicle.attitude', 2.0, unit='arcsecs')",
     "unit='arcsecs': vehicle.attitude is in rad, given in 'rad', 'arcsec', 'deg', 'mrad' (did you mean 'arcsec'"),
    ("assert_never(result, 'table.saturatd')", "the run has no column 'table.saturatd' (did you mean 'table.saturated'"),
    ("assert_rms_below(result.data, 'vehicle.attitude', 2.0, unit='arcsec')",
     "a bare data array carries no units; pass the cosim.Result"),
    ("assert_rms_below(result, 'table.saturated', 2.0)",  # it passed: the rms of 0/1
     "table.saturated is a Boolean: its rms, bias or bound means nothing; require it with assert_never"),
    ("assert_below(result, 'table.saturated', 2.0)", "table.saturated is a Boolean"),
])
def test_a_wrong_call_says_what_to_write(ssp_path, call, message):
    result = _result(ssp_path)
    from cosim_pytest import assert_never  # noqa: F401  (the call's names)
    with pytest.raises(ValueError) as raised:  # the test's mistake: never a RequirementError, a requirement unmet
        eval(call)
    assert message in str(raised.value) and "--set" not in str(raised.value)
    assert not isinstance(raised.value, AssertionError)


def _failing(pytester, ssp_path, body: str):
    """Run one failing test that uses ``body`` on a result of the system; its output lines."""
    pytester.makepyfile(test_user=(
        "import numpy as np\nimport cosim\n"
        "from cosim_pytest import assert_below, assert_rms_below, assert_never\n\n"
        "def run():\n"
        "    data = np.zeros(11, dtype=[('time', float), ('vehicle.attitude', float), ('table.saturated', bool)])\n"
        "    data['time'] = np.arange(11.0)\n"
        "    data['vehicle.attitude'] = 1e-5\n"
        "    data['table.saturated'][7:] = True\n"
        f"    return cosim.Result(data, {{}}, {{}}, {{'ssp': {str(ssp_path)!r}, 'parameter_set': 'fine_pointing'}})\n\n"
        "def test_requirement():\n"
        "    result = run()\n"
        f"    {body}\n"))
    outcome = pytester.runpytest_subprocess("-l")  # -l: the locals too, as a test author may ask for
    outcome.assert_outcomes(failed=1)
    return outcome.stdout.lines


@pytest.mark.slow
@pytest.mark.parametrize("body, message", [
    ("assert_rms_below(result, 'vehicle.attitude', 1.0, start=2.0, unit='arcsec')",
     "RequirementError: vehicle.attitude rms over 2-10 s is 2.063 arcsec, required below 1 arcsec"),
    ("assert_below(result, 'vehicle.attitude', 0.005, unit='mrad')",
     "RequirementError: |vehicle.attitude| reaches 0.01 mrad at t = 0 s, required below 0.005 mrad over 0-10 s"),
    ("assert_never(result, 'table.saturated', start=1.0)",
     "RequirementError: table.saturated is true at t = 7 s (4 communication points in 1-10 s), required never"),
    ("assert_rms_below(result, 'vehicle.attitude', 1.0)", "ValueError: vehicle.attitude is in rad; say which unit"),
])
def test_a_failure_shows_the_test_line_and_the_message_not_the_plugin(pytester, ssp_path, body, message):
    lines = _failing(pytester, ssp_path, body)
    text = "\n".join(lines)
    assert any(message in line for line in lines), text
    assert body in text  # the test's own line, where the requirement is stated
    assert "requirements.py" not in text and "def _window" not in text and "__tracebackhide__" not in text
    assert "array(" not in text and "<cosim.Result of tethered_pointing.ssp, parameter set fine_pointing: 11 rows " \
                                    "0-10 s, 2 columns>" in text
    assert len(lines) < 40, text


def test_a_result_whose_ssp_is_gone_says_so(ssp_path, tmp_path):
    result = _result(ssp_path)
    result.configuration["ssp"] = str(tmp_path / "gone.ssp")
    with pytest.raises(ValueError, match=r"gone.ssp: the run's SSP cannot be read for its units \(No such file"):
        assert_rms_below(result, "vehicle.attitude", 1.0, unit="arcsec")


def _failed_user_test(pytester, ssp_path, test_text: str) -> str:
    """The output of a user's suite of one test (``test_text``) on ``ssp_path``'s system, which must fail."""
    pytester.makeconftest("import types\nimport pytest\n\n@pytest.fixture(scope='session')\n"
                          f"def cosim_system():\n    return types.SimpleNamespace(ssp={str(ssp_path)!r})\n")
    pytester.makepyfile(test_user=test_text)
    outcome = pytester.runpytest_subprocess()
    outcome.assert_outcomes(failed=1)
    return "\n".join(outcome.stdout.lines)


def test_a_refused_replacement_in_cosim_run_shows_the_test_line_and_the_message_not_the_master(pytester, ssp_path):
    text = _failed_user_test(pytester, ssp_path, "def test_mine(cosim_run):\n"
                                                 "    cosim_run(replace={'controller': 'nowhere/Missing.fmu'}, stop_time=1.0)\n")
    assert "ReplacementError: nowhere/Missing.fmu: no such file, not an FMU to replace component 'controller'" in text
    assert "cosim_run(replace=" in text  # the test's own line
    assert "replacement.py" not in text and "simulation.py" not in text and "api.py" not in text, text


def test_a_results_repr_names_the_default_set_it_ran(ssp_path):
    # `parameter set None` read as a run of no parameters at all, then `(the default)` hid which set that was
    result = cosim.simulate(ssp_path, stop_time=0.5, outputs=["vehicle.attitude"])
    assert result.configuration["parameter_set"] == ssp.load(ssp_path).default_set == "fine_pointing"
    assert repr(result) == "<cosim.Result of tethered_pointing.ssp, parameter set fine_pointing: 11 rows 0-0.5 s, 1 column>"
    chosen = cosim.simulate(ssp_path, parameter_set="no_cm_estimation", stop_time=0.5, outputs=["vehicle.attitude"])
    assert "parameter set no_cm_estimation: 11 rows" in repr(chosen)
    result.configuration["parameter_set"] = None  # a Result made by hand that does not say: no clause, no "None"
    assert repr(result) == "<cosim.Result of tethered_pointing.ssp: 11 rows 0-0.5 s, 1 column>"


def test_a_refused_argument_of_cosim_run_is_the_tests_line_and_one_message(pytester, ssp_path):
    # it printed ~53 lines of the master's internals (simulation.py, options.py, the chained exception)
    text = _failed_user_test(pytester, ssp_path, "def test_run(cosim_run):\n"
                                                 "    cosim_run(parameters={'vehicle.masss': 1.0}, stop_time=1.0)\n")
    assert "cosim_run(parameters={'vehicle.masss': 1.0}, stop_time=1.0)" in text and "vehicle.masss" in text
    assert "simulation.py" not in text and "options.py" not in text and "plugin.py" not in text, text
    assert "During handling" not in text and "direct cause" not in text
    assert len(text.splitlines()) < 30, text
