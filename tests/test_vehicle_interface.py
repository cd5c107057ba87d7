"""The air-bearing vehicle's interface (plant_fmu.vehicle): its outputs, substeps, refused parameters and inputs, and its state."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from fmu_runtime.errors import InputError, ParameterError
from plant_fmu.vehicle import AirBearingVehicle, AirBearingVehicleParameters

from vehicle_states import displaced, equilibrium_vehicle

DEFAULTS = AirBearingVehicleParameters()


# --- outputs --------------------------------------------------------------


def test_outputs_describe_the_geometry():
    vehicle = displaced(equilibrium_vehicle(DEFAULTS), position_y=0.02, position_x=3e-4)
    span = DEFAULTS.equilibrium_tether_span
    assert vehicle.y == 0.02
    assert vehicle.x == pytest.approx(3e-4, rel=1e-9)
    # P is at +Y, so the tether, seen from the vehicle toward the wall, is
    # rotated counterclockwise from -X.
    assert vehicle.tether_angle == pytest.approx(math.atan2(0.02, span + 3e-4), rel=1e-12)
    stretched = math.hypot(span + 3e-4, 0.02) - DEFAULTS.tether_length - DEFAULTS.spring_free_length
    assert vehicle.tension == pytest.approx(DEFAULTS.spring_stiffness * stretched, rel=1e-9)


@pytest.mark.parametrize(
    ("step_size", "expected"),
    [(0.01, 1), (0.05, 1), (0.0500001, 2), (0.15, 3), (0.5, 10), (0.1 + 0.2, 6)],
)
def test_substep_count_tolerates_round_off(step_size, expected):
    assert AirBearingVehicle().substep_count(step_size) == expected


def test_one_long_step_equals_the_same_substeps_taken_one_by_one():
    long_step = AirBearingVehicle(attach_point=1e-3)
    long_step.step(0.0, 0.5, 1e-3)
    short_steps = AirBearingVehicle(attach_point=1e-3)
    for index in range(10):
        short_steps.step(index * 0.05, 0.05, 1e-3)
    assert np.allclose(long_step.state_vector(), short_steps.state_vector(), rtol=1e-13, atol=1e-18)


# --- (6) validation -------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass", -1.0),
        ("mass", 0.0),
        ("mass", math.nan),
        ("table_tilt", 0.0),
        ("table_tilt", math.pi / 2),
        ("gravity", math.inf),
        ("inertia", 0.0),
        ("tether_length", -2.0),
        ("spring_free_length", 0.0),
        ("spring_stiffness", -1.0),
        ("cm_offset", math.nan),
        ("attach_arm", -math.inf),
        ("translational_damping", -1e-3),
        ("rotational_damping", math.nan),
        ("disturbance_torque_psd", -1.0),
        ("seed", -1),
        ("seed", 1.5),
        ("initial_attitude", math.inf),
        ("initial_rate", math.nan),
        ("max_step", 0.0),
        ("mass", "50"),
    ],
)
def test_invalid_parameters_are_refused_with_a_message_naming_them(field, value):
    parameters = replace(DEFAULTS, **{field: value})
    with pytest.raises(ParameterError, match=field):
        parameters.validate()
    with pytest.raises(ParameterError, match=field):
        AirBearingVehicle(parameters)


def test_parameter_error_message_has_value_and_unit():
    with pytest.raises(ParameterError) as caught:
        replace(DEFAULTS, mass=-1.0).validate()
    assert str(caught.value) == "mass must be positive and finite, got -1.0 kg"


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        ((0.0, 0.05, math.nan), "attach_point"),
        ((0.0, 0.05, math.inf), "attach_point"),
        ((math.nan, 0.05, 0.0), "time"),
        ((0.0, math.nan, 0.0), "step_size"),
        ((0.0, 0.0, 0.0), "step_size"),
        ((0.0, -0.05, 0.0), "step_size"),
    ],
)
def test_invalid_inputs_are_refused(arguments, name):
    vehicle = AirBearingVehicle()
    before = vehicle.get_state()
    with pytest.raises(InputError, match=name):
        vehicle.step(*arguments)
    assert vehicle.get_state() == before
    with pytest.raises(InputError, match="attach_point"):
        vehicle.initialize(math.nan)


def test_state_of_another_model_or_with_nan_is_refused():
    vehicle = AirBearingVehicle()
    with pytest.raises(ParameterError):
        vehicle.set_state({"model": "StepperTable"})
    state = vehicle.get_state()
    state["rate"] = math.nan
    with pytest.raises(ParameterError, match="rate"):
        vehicle.set_state(state)


# --- (7) state round trip -------------------------------------------------


def run(vehicle, start_time, count, step=0.5):
    history = []
    for index in range(count):
        attach_point = 1e-3 * math.sin(0.3 * (start_time + index * step))
        vehicle.step(start_time + index * step, step, attach_point)
        history.append(vehicle.get_state())
    return history


def test_save_continue_restore_continue_is_bit_for_bit_identical():
    parameters = replace(DEFAULTS, disturbance_torque_psd=1e-9, seed=77)
    vehicle = AirBearingVehicle(parameters, attach_point=0.0)
    run(vehicle, 0.0, 10)
    saved_json = json.dumps(vehicle.get_state())
    first = run(vehicle, 5.0, 10)

    vehicle.set_state(json.loads(saved_json))
    second = run(vehicle, 5.0, 10)
    fresh = AirBearingVehicle(parameters, attach_point=0.0)
    fresh.set_state(json.loads(saved_json))
    third = run(fresh, 5.0, 10)
    assert json.dumps(first) == json.dumps(second) == json.dumps(third)
    outputs = ("attitude", "rate", "tension", "torque", "x", "y", "tether_angle", "slack", "disturbance_torque")
    assert [getattr(vehicle, name) for name in outputs] == [getattr(fresh, name) for name in outputs]


def test_state_is_plain_json():
    state = AirBearingVehicle().get_state()
    assert json.loads(json.dumps(state)) == state
