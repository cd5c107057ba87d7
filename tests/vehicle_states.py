"""Vehicle states of the vehicle tests: at rest in equilibrium, and displaced from a saved state."""
from dataclasses import replace

from plant_fmu.vehicle import AirBearingVehicle


def equilibrium_vehicle(parameters):
    """Vehicle at rest at q = 0 with the attach point over the actual mass center (r = -c)."""
    return AirBearingVehicle(replace(parameters, initial_attitude=0.0), attach_point=-parameters.cm_offset)


def displaced(vehicle, **offsets):
    """Shift entries of the saved state of ``vehicle`` (e.g. position_x=1e-3) and restore it."""
    state = vehicle.get_state()
    for key, offset in offsets.items():
        state[key] += offset
    vehicle.set_state(state)
    return vehicle
