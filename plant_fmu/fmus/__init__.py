"""The plant models' FMU classes: what the two tethered bodies' interfaces share, the bound on lengths and the
declarations of their saved states."""
import math
from typing import Callable, Dict

from fmu_runtime.state_format import Array, Boolean, Integer, Real, Record, Tag
from fmu_runtime.variables import Variable, boolean_output, real_input, real_output
from plant_fmu.noise import LARGEST_NORMAL

__all__ = ["ANGLE", "LENGTH_ON_THE_VEHICLE", "NOISE_STATE", "POSITION", "RATE", "SPEED", "planar_body_state",
           "tethered_body"]

#: Lengths on the vehicle (its attach point, the mass-center offset, the attach arm, the table's travel) lie
#: within +-LENGTH_ON_THE_VEHICLE m: no air-bearing vehicle or tethered subsatellite is 20 m across.
LENGTH_ON_THE_VEHICLE = 10.0


def tethered_body(parameter: Callable[..., Variable], attitude: str, rate: str) -> Dict[str, Variable]:
    """The variables the air-bearing vehicle and the orbiting subsatellite declare alike, by name.

    The two have one interface (the SSDs connect the table, the sensor and the controller to either the same
    way); each FMU class lists its variables in its own order and takes these from here.  ``parameter`` is
    the class's :func:`fmu_runtime.variables.parameters_of`, so each parameter starts at its own model's default;
    ``attitude`` and ``rate`` are what the body calls its attitude and its rate, in the initial values' descriptions.
    """
    variables = (
        parameter("cm_offset", "m", "Offset c of the actual mass center from the assumed one, Eq. (6) [m]",
                  min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        parameter("disturbance_torque_psd", "N2.m2.s",
                  "Spectral density of a white disturbance torque (0: none) [N2.m2.s]", min=0.0, max=1e3),
        parameter("seed", None, "Seed of the disturbance-torque generator", kind="Integer", min=0, max=2**31 - 1),
        # an attitude is an angle; no body on air pads or on a tether turns at 16 revolutions per second
        parameter("initial_attitude", "rad", f"{attitude} at the start [rad]", min=-math.pi, max=math.pi),
        parameter("initial_rate", "rad/s", f"{rate} at the start [rad/s]", min=-100.0, max=100.0),
        parameter("max_step", "s", "Largest internal RK4 step [s]", min=1e-6, max=1e3),
        real_input("attach_point", 0.0, "m", "Attach point r with respect to the assumed mass center [m]",
                   min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        real_output("tension", "N", "Tether tension [N]", min=0.0),
        real_output("torque", "N.m", "Torque of the tether force about the mass center [N.m]"),
        boolean_output("slack", "The tether is slack (zero tension)"),
    )
    return {variable.name: variable for variable in variables}


# The domains of the planar bodies' saved states: ten times what a run of either reaches (a tether of up to
# 1e6 m, the orbit's relative speeds of n L, the rates of the initial_rate parameter) and far inside what the
# models' arithmetic carries (a rate of 1e308 rad/s turned the next step's attitude infinite, and cos(inf) is
# "math domain error"; an angle of 1e308 rad doubled to infinity).  Beyond 1e12 rad an angle has no digit left
# below a tenth of a milliradian.
POSITION = 1e7  # m, from the tether's anchor (the wall, the station)
SPEED = 1e4  # m/s
RATE = 100.0  # rad/s
ANGLE = 1e12  # rad

#: The saved state of a :class:`plant_fmu.noise.GaussianNoise` (its ``get_state``).
NOISE_STATE = Record({
    "model": Tag("GaussianNoise"),
    "words": Array(Integer(0, 2**64 - 1), 4),
    "spare": Real(None, -LARGEST_NORMAL, LARGEST_NORMAL),
    "has_spare": Boolean(),
})


def planar_body_state(model, variables) -> dict:
    """The fields of a :class:`plant_fmu.planar_body.PlanarBody`'s saved state (``model``, a subclass), in the
    order of its ``get_state``; the attach point's domain is the one of the FMU's input (in ``variables``)."""
    attach_point = next(variable for variable in variables if variable.name == "attach_point")
    position, speed = Real("m", -POSITION, POSITION), Real("m/s", -SPEED, SPEED)
    return {
        "model": Tag(model.MODEL_NAME), "time": Real("s"), "position_x": position, "position_y": position,
        model.ANGLE: Real("rad", -ANGLE, ANGLE), "velocity_x": speed, "velocity_y": speed,
        "rate": Real("rad/s", -RATE, RATE), "attach_point": Real("m", *attach_point.bounds),
        "reference_x": position, "disturbance_torque": Real("N.m"), "noise": NOISE_STATE,
    }
