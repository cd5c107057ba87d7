"""Tests of the split-detector autocollimator (plant_fmu.autocollimator)."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant_fmu.autocollimator import ARCSEC, DEGREE, Autocollimator, AutocollimatorParameters
from fmu_runtime.errors import InputError, ParameterError

DEFAULTS = AutocollimatorParameters()
NOISELESS = replace(DEFAULTS, noise_rms=0.0)
RANGE = DEFAULTS.dynamic_range


def measure(sensor, attitude):
    sensor.step(0.0, 0.5, attitude)
    return sensor.measurement


def test_defaults_are_the_papers_instrument():
    assert DEFAULTS.dynamic_range == pytest.approx(0.5 * math.pi / 180.0, rel=1e-15)
    assert DEFAULTS.noise_rms == pytest.approx(0.75 * math.pi / 648000.0, rel=1e-15)
    assert DEFAULTS.focal_length == 0.2


@pytest.mark.parametrize(
    "attitude", [0.0, 1e-12, 0.01 * ARCSEC, 0.6 * ARCSEC, 80 * ARCSEC, -0.3 * DEGREE, 0.5 * DEGREE, -0.5 * DEGREE]
)
def test_noiseless_measurement_equals_attitude_within_range(attitude):
    sensor = Autocollimator(NOISELESS)
    assert measure(sensor, attitude) == pytest.approx(attitude, rel=1e-15, abs=0)
    assert sensor.in_range
    assert sensor.spot_displacement == pytest.approx(2.0 * attitude * 0.2, rel=1e-15, abs=0)
    assert sensor.detector_signal == pytest.approx(attitude / RANGE, rel=1e-15, abs=0)


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=-RANGE, max_value=RANGE, allow_subnormal=False))
def test_noiseless_measurement_is_linear_over_the_whole_range(attitude):
    sensor = Autocollimator(NOISELESS)
    assert measure(sensor, attitude) == pytest.approx(attitude, rel=1e-15, abs=0)
    assert sensor.in_range


@pytest.mark.parametrize("attitude", [0.5000001 * DEGREE, 0.6 * DEGREE, 5 * DEGREE, 1.0, -0.51 * DEGREE, -3.0])
def test_beyond_the_range_the_output_saturates_and_is_flagged(attitude):
    sensor = Autocollimator(NOISELESS)
    assert measure(sensor, attitude) == math.copysign(RANGE, attitude)
    assert not sensor.in_range
    assert sensor.detector_signal == math.copysign(1.0, attitude)
    # The spot has left one detector entirely.
    assert min(sensor.upper_energy, sensor.lower_energy) == 0.0
    assert max(sensor.upper_energy, sensor.lower_energy) == 1.0


@pytest.mark.parametrize("attitude", [-0.4 * DEGREE, 0.0, 10 * ARCSEC, 0.25 * DEGREE])
def test_detector_energies_are_the_spot_overlaps(attitude):
    sensor = Autocollimator(NOISELESS)
    measure(sensor, attitude)
    half_height = 2.0 * 0.2 * RANGE
    displacement = 2.0 * attitude * 0.2
    assert sensor.upper_energy == pytest.approx((half_height + displacement) / (2 * half_height), rel=1e-14)
    assert sensor.lower_energy == pytest.approx((half_height - displacement) / (2 * half_height), rel=1e-14)
    assert sensor.upper_energy + sensor.lower_energy == pytest.approx(1.0, rel=1e-15)


def test_focal_length_scales_the_spot_but_not_the_measurement():
    long_focus = Autocollimator(replace(NOISELESS, focal_length=1.0))
    assert measure(long_focus, 0.2 * DEGREE) == pytest.approx(0.2 * DEGREE, rel=1e-15)
    assert long_focus.spot_displacement == pytest.approx(2.0 * 0.2 * DEGREE, rel=1e-15)


def test_noise_rms_and_mean_over_1e5_samples():
    sensor = Autocollimator(replace(DEFAULTS, seed=9))
    count = 100_000
    attitude = 30 * ARCSEC
    errors = np.array([measure(sensor, attitude) - attitude for _ in range(count)])
    sigma = DEFAULTS.noise_rms
    # Standard errors: mean sigma/sqrt(N) = 0.0032 sigma, rms 0.0022 sigma.
    assert abs(errors.mean()) < 5.0 * sigma / math.sqrt(count)
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(sigma, rel=0.012)


def test_same_seed_gives_the_same_sequence_bit_for_bit():
    def sequence(seed):
        sensor = Autocollimator(replace(DEFAULTS, seed=seed))
        return np.array([measure(sensor, 1e-4) for _ in range(500)])

    assert sequence(21).tobytes() == sequence(21).tobytes()
    assert not np.any(sequence(21) == sequence(22))


def test_state_round_trip_is_bit_for_bit():
    def drive(sensor, start, count):
        history = []
        for index in range(count):
            sensor.step(0.5 * (start + index), 0.5, 1e-3 * math.sin(start + index))
            history.append((sensor.get_state(), sensor.in_range, sensor.detector_signal))
        return history

    sensor = Autocollimator()
    drive(sensor, 0, 5)  # leaves a cached Box-Muller value in the generator
    saved = json.dumps(sensor.get_state())
    first = drive(sensor, 5, 10)
    restored = Autocollimator()
    restored.set_state(json.loads(saved))
    assert json.dumps(drive(restored, 5, 10)) == json.dumps(first)
    sensor.set_state(json.loads(saved))
    assert json.dumps(drive(sensor, 5, 10)) == json.dumps(first)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dynamic_range", 0.0),
        ("dynamic_range", -0.01),
        ("dynamic_range", math.inf),
        ("noise_rms", -1e-6),
        ("noise_rms", math.nan),
        ("focal_length", 0.0),
        ("seed", -3),
    ],
)
def test_invalid_parameters_are_refused(field, value):
    with pytest.raises(ParameterError, match=field):
        Autocollimator(replace(DEFAULTS, **{field: value}))


@pytest.mark.parametrize(("changes", "message"), [
    (dict(focal_length=1e-200, dynamic_range=1e-200), "spot half-height"),  # underflows to 0: a division by zero
    (dict(focal_length=1e200, dynamic_range=1e200), "spot half-height"),
    (dict(noise_rms=1e308), "could give an infinite measurement"),
])
def test_parameters_whose_outputs_could_overflow_are_refused(changes, message):
    with pytest.raises(ParameterError, match=message):
        Autocollimator(replace(DEFAULTS, **changes))


@pytest.mark.parametrize("attitude", [1e308, -1e308, 1e200, 5e-324])
def test_every_finite_attitude_gives_finite_outputs(attitude):
    sensor = Autocollimator(replace(DEFAULTS, noise_rms=1e306, dynamic_range=1.0))
    sensor.step(0.0, 0.5, attitude)
    assert all(math.isfinite(v) for v in (sensor.measurement, sensor.detector_signal))
    assert -1.0 <= sensor.detector_signal <= 1.0


def test_zero_range_message():
    with pytest.raises(ParameterError) as caught:
        replace(DEFAULTS, dynamic_range=0.0).validate()
    assert str(caught.value) == "dynamic_range must be positive and finite, got 0.0 rad"


@pytest.mark.parametrize(
    ("arguments", "name"),
    [((0.0, 0.5, math.nan), "attitude"), ((0.0, 0.5, -math.inf), "attitude"), ((0.0, -1.0, 0.0), "step_size")],
)
def test_invalid_inputs_are_refused(arguments, name):
    with pytest.raises(InputError, match=name):
        Autocollimator().step(*arguments)
