"""Tests of the seeded Gaussian noise generator (plant_fmu.noise)."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from fmu_runtime.errors import ParameterError
from plant_fmu.noise import LARGEST_NORMAL, GaussianNoise, splitmix64


def draw(generator, count):
    return np.array([generator.normal() for _ in range(count)])


def test_splitmix64_matches_published_reference_outputs():
    # Reference outputs of Vigna's splitmix64.c seeded with 0.
    expected = [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F, 0xF88BB8A8724C81EC]
    state = 0
    outputs = []
    for _ in expected:
        state, output = splitmix64(state)
        outputs.append(output)
    assert outputs == expected


def test_xoshiro256starstar_matches_reference_sequence_for_state_1_2_3_4():
    # Reference sequence of xoshiro256** started from the raw state {1, 2, 3, 4}.
    expected = [
        11520,
        0,
        1509978240,
        1215971899390074240,
        1216172134540287360,
        607988272756665600,
        16172922978634559625,
        8476171486693032832,
        10595114339597558777,
        2904607092377533576,
    ]
    generator = GaussianNoise(0)
    generator.set_state({"model": "GaussianNoise", "words": [1, 2, 3, 4], "spare": 0.0, "has_spare": False})
    assert [generator.next_uint64() for _ in expected] == expected


def test_same_seed_gives_the_same_sequence_bit_for_bit():
    assert draw(GaussianNoise(42), 1000).tobytes() == draw(GaussianNoise(42), 1000).tobytes()


def test_different_seeds_give_different_sequences():
    first = draw(GaussianNoise(1), 100)
    second = draw(GaussianNoise(2), 100)
    assert not np.any(first == second)


def test_uniform_lies_in_unit_interval():
    generator = GaussianNoise(3)
    samples = np.array([generator.uniform() for _ in range(10000)])
    assert samples.min() >= 0.0 and samples.max() < 1.0
    assert stats.kstest(samples, "uniform").pvalue > 1e-3


def test_normal_moments_and_distribution_over_1e5_draws():
    count = 100_000
    samples = draw(GaussianNoise(7), count)
    # Standard errors: mean 1/sqrt(N) = 0.0032, std 1/sqrt(2N) = 0.0022;
    # the bounds are about 5 standard errors.
    assert abs(samples.mean()) < 0.016
    assert abs(samples.std() - 1.0) < 0.011
    assert abs(stats.skew(samples)) < 0.04
    assert abs(stats.kurtosis(samples)) < 0.08
    assert stats.kstest(samples, "norm").pvalue > 1e-3


def test_pairs_from_one_box_muller_draw_are_uncorrelated():
    samples = draw(GaussianNoise(11), 20000)
    first, second = samples[0::2], samples[1::2]
    assert abs(np.corrcoef(first, second)[0, 1]) < 0.04


@pytest.mark.parametrize("consumed", [0, 1, 2, 5])
def test_state_round_trip_through_json_continues_identically(consumed):
    generator = GaussianNoise(5)
    draw(generator, consumed)
    saved = json.loads(json.dumps(generator.get_state()))
    continued = draw(generator, 50)
    generator.set_state(saved)
    assert draw(generator, 50).tobytes() == continued.tobytes()
    fresh = GaussianNoise(999)
    fresh.set_state(saved)
    generator.set_state(saved)
    assert draw(fresh, 50).tobytes() == draw(generator, 50).tobytes()


@pytest.mark.parametrize("seed", [-1, 2**64, 1.5, "1", True, None])
def test_invalid_seed_is_refused(seed):
    with pytest.raises(ParameterError, match="seed"):
        GaussianNoise(seed)


@pytest.mark.parametrize(
    "words",
    [[0, 0, 0, 0], [1, 2, 3], [1, 2, 3, -4], [1, 2, 3, 2**64], [1, 2, 3, 4.0]],
)
def test_invalid_state_words_are_refused(words):
    generator = GaussianNoise(1)
    with pytest.raises(ParameterError, match="words"):
        generator.set_state({"model": "GaussianNoise", "words": words, "spare": 0.0, "has_spare": False})


def test_state_of_another_model_is_refused():
    with pytest.raises(ParameterError, match="GaussianNoise"):
        GaussianNoise(1).set_state({"model": "StepperTable"})


@pytest.mark.parametrize("spare", [math.nan, math.inf, -1e308, 9.0])
def test_a_spare_no_normal_draw_can_give_is_refused(spare):
    """|z| <= sqrt(-2 ln 2**-53) = 8.57 for every Box-Muller pair of 53-bit uniforms (LARGEST_NORMAL is 9)."""
    generator = GaussianNoise(1)
    with pytest.raises(ParameterError, match="spare"):
        generator.set_state({"model": "GaussianNoise", "words": [1, 2, 3, 4], "spare": spare, "has_spare": True})
    assert math.sqrt(-2.0 * math.log(2.0**-53)) < LARGEST_NORMAL


@pytest.mark.parametrize("consumed", [0, 1, 2, 5])
def test_rewind_to_a_mark_draws_the_same_numbers_again(consumed):
    generator = GaussianNoise(11)
    for _ in range(consumed):
        generator.normal()
    mark = generator.mark()
    first = [generator.normal() for _ in range(5)]
    generator.rewind(mark)
    assert [generator.normal() for _ in range(5)] == first
