"""FMU class of the BoundaryProbe on this project's runtime."""
from fmu_runtime.model_slave import ModelSlave
from fmu_runtime.variables import real_input, real_output
from probe_fmu.model import OUTPUTS, NullModel


class BoundaryProbe(ModelSlave):
    """A model that does nothing, behind eight Real inputs and eight Real outputs (tethered-pointing bench)."""

    VARIABLES = tuple(real_input(f"u{i}", 0.0, None, f"Input {i}, unused") for i in range(8)) + tuple(
        real_output(name, None, f"Output {name[1]}, always 0") for name in OUTPUTS)
    INPUTS = tuple(f"u{i}" for i in range(8))

    def make_model(self, parameters):
        return NullModel()
