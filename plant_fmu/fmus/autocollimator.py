"""FMU script of the Autocollimator: the split-detector attitude sensor."""
from fmu_runtime.model_slave import ModelSlave
from fmu_runtime.variables import boolean_output, parameter, real_input, real_output
from plant_fmu import autocollimator


class Autocollimator(ModelSlave):
    description = ("Autocollimator: spot displacement d = 2 q f on a split detector of two phototransistors; "
                   "the normalized difference is linear within +-0.5 deg and saturates beyond; "
                   "white measurement noise of 0.75 arcsec rms from a seeded generator.")

    _defaults = autocollimator.AutocollimatorParameters()
    VARIABLES = (
        parameter("focal_length", _defaults.focal_length, "m", "Focal length f of the objective lens [m]"),
        parameter("dynamic_range", _defaults.dynamic_range, "rad", "Linear range of the sensor on each side [rad]"),
        parameter("noise_rms", _defaults.noise_rms, "rad", "Rms of the white measurement noise [rad]"),
        parameter("seed", _defaults.seed, None, "Seed of the measurement-noise generator", kind="Integer"),
        real_input("attitude", 0.0, "rad", "Vehicle attitude q [rad]"),
        real_output("measurement", "rad", "Measured attitude y [rad]"),
        boolean_output("in_range", "The spot is within the linear range of the split detector"),
        real_output("detector_signal", None, "Normalized difference of the two phototransistors [1]",
                    min=-1.0, max=1.0),
    )
    INPUTS = ("attitude",)

    def make_model(self, parameters):
        return autocollimator.Autocollimator(autocollimator.AutocollimatorParameters(**parameters), self.attitude)
