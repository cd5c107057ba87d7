"""The plugin's assert_settles fails on a run that ends before its settling time, and assert_never on a number says
so (issue 22).

``assert_settles(result, column, band, within=100.0)`` passed on a 20 s run inside its band: the window
``[within, end]`` it requires lies wholly after the run, and nothing shows the column stays settled then.
``assert_never`` on a Real column asked which unit its bound was in (``say which unit the bound is in:
unit='arcsec'``): it has neither a unit nor a bound.
"""
import pytest

from cosim import simulate
from cosim_pytest.requirements import RequirementError, assert_never, assert_settles
from test_requirement_windows import data  # noqa: F401  (the fixture: a 0-10 s run whose attitude decays from 1e-6)


def test_a_run_that_ends_before_the_settling_time_fails_as_too_short(data):
    with pytest.raises(RequirementError, match=r"^vehicle.attitude settling inside ±1e-06 by 20 s: the run ends at "
                                               r"10 s, too short to show it$"):
        assert_settles(data, "vehicle.attitude", band=1e-6, within=20.0)
    # a run to the settling time shows it (the window is its last point), and one past it too
    assert assert_settles(data, "vehicle.attitude", band=1e-6, within=10.0) == 0.0
    assert assert_settles(data, "vehicle.attitude", band=1e-6, within=5.0) == 0.0


def test_assert_settles_too_short_in_the_unit_of_the_bound(ssp_path):
    result = simulate(ssp_path, stop_time=2.0)
    with pytest.raises(RequirementError, match=r"inside ±1e\+06 arcsec by 100 s: the run ends at 2 s, too short"):
        assert_settles(result, "vehicle.attitude", band=1e6, within=100.0, unit="arcsec")


def test_assert_never_on_a_number_says_it_takes_a_boolean_not_a_unit(ssp_path, data):
    result = simulate(ssp_path, stop_time=1.0)
    message = (r"^vehicle.attitude is a number, not a Boolean: assert_never requires a true/false output to stay "
               r"false; bound a number with assert_below$")
    for run in (result, data):
        with pytest.raises(ValueError, match=message):
            assert_never(run, "vehicle.attitude")
    assert_never(result, "vehicle.slack")  # a Boolean: no unit asked for
