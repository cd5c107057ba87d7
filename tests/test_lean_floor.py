"""The benchmark's lean floor (the four models in a plain loop) gives the co-simulation's attitude bit for bit."""
import numpy as np
import pytest

from cosim.simulation import simulate
from cosim_experiments.monolithic import laboratory_models, lean_attitude


@pytest.mark.parametrize("parameters", [{}, {"vehicle.cm_offset": 3e-3, "sensor.seed": 7,
                                             "controller.estimate_cm": False}], ids=["default", "other"])
def test_every_point_of_the_lean_floor_is_the_cosimulation_attitude(ssp_path, parameters):
    result = simulate(ssp_path, stop_time=20.0, step_size=0.05, parameters=parameters)
    attitude = lean_attitude(laboratory_models(result.parameters), 20.0, 0.05)
    assert len(attitude) == len(result.data) == 401
    np.testing.assert_array_equal(attitude, result.data["vehicle.attitude"])

