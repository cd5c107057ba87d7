"""FMU script of the Autocollimator: the split-detector attitude sensor."""
import math

from fmu_runtime.model_slave import ModelSlave
from fmu_runtime.state_format import Real, Record, Tag
from fmu_runtime.variables import boolean_output, parameters_of, real_input, real_output
from plant_fmu import autocollimator
from plant_fmu.fmus import NOISE_STATE


_parameter = parameters_of(autocollimator.AutocollimatorParameters())  # each parameter starts at the model's default


class Autocollimator(ModelSlave):
    """Autocollimator: spot displacement d = 2 q f on a split detector of two phototransistors; the normalized
    difference is linear within +-0.5 deg and saturates beyond; white measurement noise of 0.75 arcsec rms from a
    seeded generator."""

    # Domains (min, max): an objective from 1 mm to 10 m; a linear range from 0.2 arcsec to 45 degrees (the
    # reflected beam turns by twice the attitude: beyond it, no longer toward the detector); noise up to a
    # radian, a sensor that measures nothing.  The attitude it reads is any finite angle: it saturates.
    VARIABLES = (
        _parameter("focal_length", "m", "Focal length f of the objective lens [m]",
                   min=1e-3, max=10.0),
        _parameter("dynamic_range", "rad", "Linear range of the sensor on each side [rad]",
                   min=1e-6, max=math.pi / 4),
        _parameter("noise_rms", "rad", "Rms of the white measurement noise [rad]",
                   min=0.0, max=1.0),
        _parameter("seed", None, "Seed of the measurement-noise generator", kind="Integer",
                   min=0, max=2**31 - 1),
        real_input("attitude", 0.0, "rad", "Vehicle attitude q [rad]"),
        real_output("measurement", "rad", "Measured attitude y [rad]"),
        boolean_output("in_range", "The spot is within the linear range of the split detector"),
        real_output("detector_signal", None, "Normalized difference of the two phototransistors [1]",
                    min=-1.0, max=1.0),
    )
    INPUTS = ("attitude",)
    MODEL_STATE = Record({
        "model": Tag(autocollimator.Autocollimator.MODEL_NAME), "time": Real("s"), "attitude": Real("rad"),
        "measurement": Real("rad"), "noise": NOISE_STATE,
    })

    def make_model(self, parameters):
        return autocollimator.Autocollimator(autocollimator.AutocollimatorParameters(**parameters), self.attitude)
