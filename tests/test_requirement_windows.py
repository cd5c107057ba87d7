"""The pytest plugin's requirement assertions fail, never pass, on what they cannot check (issue 22, item 2)."""
import math

import numpy as np
import pytest

from cosim_pytest.requirements import (RequirementError, assert_below, assert_bias_below, assert_never,
                                       assert_rms_below, assert_settles)


@pytest.fixture
def data():
    """A run's structured array, 0-10 s: a decaying attitude and a tether never slack."""
    time = np.arange(201) * 0.05
    array = np.zeros(len(time), dtype=[("time", float), ("vehicle.slack", bool), ("vehicle.attitude", float)])
    array["time"], array["vehicle.attitude"] = time, 1e-6 * np.exp(-time)
    return array


@pytest.mark.parametrize("start, stop, message", [
    (-10.0, -1.0, "the run covers 0-10 s"), (5.0, 20.0, "the run covers 0-10 s"), (8.0, 4.0, "the run covers 0-10 s"),
    (5.01, 5.02, "no recorded point in the window")])
def test_a_window_the_run_does_not_cover_fails_every_assertion(data, start, stop, message):
    for check in (lambda: assert_never(data, "vehicle.slack", start=start, stop=stop),
                  lambda: assert_rms_below(data, "vehicle.attitude", 1.0, start=start, stop=stop),
                  lambda: assert_bias_below(data, "vehicle.attitude", 1.0, start=start, stop=stop),
                  lambda: assert_below(data, "vehicle.attitude", 1.0, start=start, stop=stop)):
        with pytest.raises(RequirementError, match=message):
            check()


def test_nan_data_and_nan_bounds_fail(data):
    with pytest.raises(RequirementError, match="band is NaN"):
        assert_settles(data, "vehicle.attitude", band=math.nan, within=5.0)
    with pytest.raises(RequirementError, match="limit is NaN"):
        assert_rms_below(data, "vehicle.attitude", math.nan)
    data["vehicle.attitude"][100:] = math.nan
    with pytest.raises(RequirementError, match=r"vehicle.attitude over 0-10 s is NaN at t = 5 s"):
        assert_settles(data, "vehicle.attitude", band=1e9, within=5.0)


def test_a_bool_bound_is_a_type_error_and_the_raw_array_is_accepted(data):
    with pytest.raises(TypeError, match="limit must be a number, got True"):
        assert_rms_below(data, "vehicle.attitude", True)
    with pytest.raises(TypeError, match="takes a cosim.Result or its structured data array, got list"):
        assert_never([1, 2], "vehicle.slack")
    # the structured array the docstring names (its own .data is a memoryview), with known answers
    assert assert_rms_below(data, "vehicle.attitude", 1.0, start=9.0) == pytest.approx(
        np.sqrt(np.mean((1e-6 * np.exp(-np.arange(180, 201) * 0.05)) ** 2)))
    # |x| = 1e-6 exp(-t) meets the band exactly at t = 2 s, and is inside it from there on
    assert assert_settles(data, "vehicle.attitude", band=1e-6 * math.exp(-2.0), within=3.0) == pytest.approx(2.0)
    assert_never(data, "vehicle.slack", start=0.0, stop=10.0)
