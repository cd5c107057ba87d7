"""A user's mistake is fmi2Error at the FMI level, in every FMU, and the instance stays usable to free.

pythonfmu answers any Python exception with fmi2Fatal and releases the instance; the slaves log
the mistake with fmi2Error instead and the FMUs' entry library returns fmi2Error for that call.
"""
import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ERROR = 3
CASES = [
    ("StepperTable", "slew_speed", "command"),
    ("AirBearingVehicle", "mass", "attach_point"),
    ("Autocollimator", "noise_rms", "attitude"),
    ("PointingController", "noise_ratio", "measurement"),
]


def _instance(fmu_path, tmp_path, name):
    description = read_model_description(str(fmu_path))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu_path), str(tmp_path / name)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    references = {v.name: v.valueReference for v in description.modelVariables}
    return fmu, references


@pytest.mark.parametrize("identifier, parameter, _", CASES)
def test_a_bad_parameter_is_fmi2_error_and_the_instance_can_be_freed(fmu_paths, tmp_path, identifier, parameter, _):
    fmu, references = _instance(fmu_paths[identifier], tmp_path, "bad_parameter")
    fmu.setReal([references[parameter]], [-1.0])
    fmu.enterInitializationMode()
    assert fmu.dll.fmi2ExitInitializationMode(fmu.component) == ERROR
    assert fmu.dll.fmi2DoStep(fmu.component, 0.0, 0.5, 1) == ERROR  # it stays failed
    assert fmu.dll.fmi2Terminate(fmu.component) == 0
    fmu.dll.fmi2FreeInstance(fmu.component)


@pytest.mark.parametrize("identifier, _, input_name", CASES)
def test_a_nan_input_is_fmi2_error(fmu_paths, tmp_path, identifier, _, input_name):
    fmu, references = _instance(fmu_paths[identifier], tmp_path, "nan_input")
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.dll.fmi2DoStep(fmu.component, 0.0, 0.5, 1) == 0
    fmu.setReal([references[input_name]], [math.nan])
    assert fmu.dll.fmi2DoStep(fmu.component, 0.5, 0.5, 1) == ERROR
    assert fmu.dll.fmi2Terminate(fmu.component) == 0
    fmu.dll.fmi2FreeInstance(fmu.component)
