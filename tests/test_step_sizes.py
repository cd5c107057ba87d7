"""Any communication step: each plant FMU takes any positive step, and a long step is the short steps it covers.

The planar bodies plan a step in substeps of max_step (1000 of them, or 20000 per second of a longer
step: a 1000 s step is 20000 substeps of 0.05 s), the table's motion is exact over any interval and the
sensor is static.  Through fmpy's raw functions, logging off and on (tests/test_fmi_semantics.py).
"""
import math

import pytest

from test_fmi_semantics import OK, Instance
from test_model_results import PLANTS, real_outputs

INPUTS = {"AirBearingVehicle": 3e-4, "OrbitalSubsatellite": 3e-4, "StepperTable": 2e-3, "Autocollimator": 1e-4}


@pytest.fixture(params=[False, True], ids=["logging off", "logging on"])
def logging_on(request):
    return request.param


def started(fmu_paths, folder, logging_on, name):
    instance = Instance(fmu_paths[name], folder, logging_on)
    assert instance.initialize() == OK
    assert instance.set_real(PLANTS[name][0], INPUTS[name]) == OK
    return instance


@pytest.mark.parametrize("step_size", [1e-9, 1.0, 10.0, 1000.0])
@pytest.mark.parametrize("name", PLANTS)
def test_each_plant_fmu_takes_any_positive_step(fmu_paths, tmp_path, logging_on, name, step_size):
    instance = started(fmu_paths, tmp_path / name, logging_on, name)
    try:
        for index in range(2):
            assert instance.step(index * step_size, step_size) == OK, instance.errors()
        assert all(math.isfinite(instance.get_real(output)) for output in real_outputs(name))
        assert instance.errors() == []
    finally:
        instance.free()


@pytest.mark.parametrize("name", ["AirBearingVehicle", "OrbitalSubsatellite", "StepperTable"])
def test_a_one_second_step_is_the_twenty_steps_of_0_05_s_it_covers(fmu_paths, tmp_path, logging_on, name):
    """Bit for bit for the planar bodies (the same 20 RK4 substeps of 0.05 s, the local vertical needs no
    time inside them); to round-off for the table, whose position adds one reach per step."""
    long, short = (started(fmu_paths, tmp_path / f"{name}{i}", logging_on, name) for i in range(2))
    try:
        assert long.step(0.0, 1.0) == OK
        for index in range(20):
            assert short.step(index * 0.05, 0.05) == OK
        for output in real_outputs(name):
            if name == "StepperTable":
                if output != "velocity":  # the average over the last step: 1 s against 0.05 s
                    assert long.get_real(output) == pytest.approx(short.get_real(output), rel=1e-12), output
            else:
                assert long.get_real(output).hex() == short.get_real(output).hex(), output
    finally:
        long.free()
        short.free()
