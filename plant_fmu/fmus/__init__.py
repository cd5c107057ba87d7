"""The plant models' FMU classes, the bound on lengths they share and the declarations of their saved states."""
from fmu_runtime.state_format import Array, Boolean, Integer, Real, Record, Tag
from plant_fmu.noise import LARGEST_NORMAL

__all__ = ["ANGLE", "LENGTH_ON_THE_VEHICLE", "NOISE_STATE", "POSITION", "RATE", "SPEED", "planar_body_state"]

#: Lengths on the vehicle (its attach point, the mass-center offset, the attach arm, the table's travel) lie
#: within +-LENGTH_ON_THE_VEHICLE m: no air-bearing vehicle or tethered subsatellite is 20 m across.
LENGTH_ON_THE_VEHICLE = 10.0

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
