"""FMU script of the StepperTable: the positioning table that moves the tether attach point."""
from fmu_runtime.model_slave import ModelSlave
from fmu_runtime.state_format import Boolean, Real, Record, Tag
from fmu_runtime.variables import boolean_output, parameters_of, real_input, real_output
from plant_fmu import stepper
from plant_fmu.fmus import LENGTH_ON_THE_VEHICLE


_parameter = parameters_of(stepper.StepperTableParameters())  # each parameter starts at the model's default


class StepperTable(ModelSlave):
    """Stepper-motor positioning table: moves the tether attach point at constant slew speed toward the command
    (optionally with an acceleration limit), in steps of the resolution, within the travel limits; optionally the
    first-order lag tau*dr/dt + r = r_d of the paper's Eq. (2)."""

    # Domains (min, max): what a positioning table on the vehicle can be, each bound an order of magnitude or
    # more beyond any stage; a resolution of 5e-324 m or a travel of 1e200 m overflow the count of its steps.
    # Its travel is within the +-LENGTH_ON_THE_VEHICLE the vehicles' attach_point takes, so every position it reaches is one
    # they accept; its command is any finite length, since the table clips it to the travel (an event).
    VARIABLES = (
        _parameter("slew_speed", "m/s", "Constant speed of the table while it moves [m/s]",
                   min=1e-6, max=10.0),
        # a ramp from none to a quarter of an hour: past it the table would not finish a move in a run
        _parameter("acceleration_time", "s",
                   "Time to reach the slew speed from rest, the acceleration limit slew_speed/acceleration_time "
                   "(0: unlimited) [s]", min=0.0, max=1e3),
        _parameter("resolution", "m", "Step size of the table (0.0001 in) [m]",
                   min=1e-9, max=10.0),
        _parameter("travel_limit", "m", "Travel limit on each side of the assumed mass center [m]",
                   min=1e-6, max=LENGTH_ON_THE_VEHICLE),
        _parameter("lag_model", None, "Replace the stepper by the first-order lag of Eq. (2)", kind="Boolean"),
        _parameter("time_constant", "s", "Time constant tau of the lag model [s]",
                   min=1e-6, max=1e3),
        _parameter("initial_position", "m", "Attach point at the start [m]",
                   min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        real_input("command", 0.0, "m", "Commanded attach point r_d, held over the step [m]"),
        # initial_inputs=(): make_model builds the table from its parameters alone, so no output reads the command
        # before the first step
        real_output("position", "m", "Attach point r with respect to the assumed mass center [m]", initial_inputs=()),
        real_output("velocity", "m/s", "Average table velocity over the last step [m/s]", initial_inputs=()),
        real_output("target", "m", "Commanded position after clipping and quantization [m]", initial_inputs=()),
        boolean_output("saturated", "The command was beyond the travel limit", initial_inputs=()),
        boolean_output("moving", "The table has not reached its target", initial_inputs=()),
    )
    INPUTS = ("command",)
    # the table's travel is within +-LENGTH_ON_THE_VEHICLE, its speed within the slew speed's domain
    _length = Real("m", -LENGTH_ON_THE_VEHICLE, LENGTH_ON_THE_VEHICLE)
    _speed = next(variable.bounds[1] for variable in VARIABLES if variable.name == "slew_speed")
    MODEL_STATE = Record({
        "model": Tag(stepper.StepperTable.MODEL_NAME), "time": Real("s"), "position": _length,
        "velocity": Real("m/s"), "rate": Real("m/s", -_speed, _speed), "target": _length,
        "saturated": Boolean(), "moving": Boolean(),
    })

    def make_model(self, parameters):
        return stepper.StepperTable(stepper.StepperTableParameters(**parameters))
