"""Deterministic Gaussian noise for the plant models (standard library only).

The generator is xoshiro256** (Blackman & Vigna, "Scrambled linear
pseudorandom number generators", ACM TOMS 47, 2021), whose whole state is four
64-bit words, so it can be saved in a JSON document and restored exactly.
The four words are filled from the integer seed with splitmix64, as its
authors recommend, which guarantees a non-zero state for every seed.

Standard normal variates come from the Box-Muller transform: two independent
uniforms ``u1`` in (0, 1] and ``u2`` in [0, 1) give two independent standard
normals

.. math::

    z_0 = \\sqrt{-2 \\ln u_1} \\cos(2 \\pi u_2), \\qquad
    z_1 = \\sqrt{-2 \\ln u_1} \\sin(2 \\pi u_2).

``z_0`` is returned at once and ``z_1`` is kept for the next call; the kept
value is part of the saved state.
"""

import math
from math import cos as _cos, log as _log, sin as _sin, sqrt as _sqrt

from fmu_runtime.errors import ParameterError, require_model_tag, require_seed

__all__ = ["LARGEST_NORMAL", "GaussianNoise", "splitmix64"]

UINT64_MASK = 0xFFFFFFFFFFFFFFFF
TWO_PI = 2.0 * math.pi
# 2**-53 turns the top 53 bits of a 64-bit word into a float in [0, 1)
# with every value exactly representable.
UNIT_INTERVAL_SCALE = 2.0**-53
# No normal variate is larger in size: 1 - u >= 2**-53, so sqrt(-2 ln(1 - u)) <= sqrt(106 ln 2) = 8.57.
LARGEST_NORMAL = 9.0


def splitmix64(state):
    """Advance a splitmix64 generator by one step.

    Parameters
    ----------
    state : int
        Current 64-bit state.

    Returns
    -------
    tuple of int
        ``(new_state, output)``; with ``state = 0`` the first output is
        ``0xE220A8397B1DCDAF`` (the published reference value).
    """
    state = (state + 0x9E3779B97F4A7C15) & UINT64_MASK
    mixed = state
    mixed = ((mixed ^ (mixed >> 30)) * 0xBF58476D1CE4E5B9) & UINT64_MASK
    mixed = ((mixed ^ (mixed >> 27)) * 0x94D049BB133111EB) & UINT64_MASK
    return state, mixed ^ (mixed >> 31)


def _xoshiro256(s0, s1, s2, s3):
    """``(output, s0, s1, s2, s3)``: one step of xoshiro256** from the state words, as the reference C code.

    The output is ``rotl(s1 * 5, 7) * 9`` (mod 2**64); the state update is the
    xorshift/rotate linear map.  One function serves :meth:`GaussianNoise.next_uint64`
    and the two draws of :meth:`GaussianNoise.normal` (a rotation needs the
    product reduced mod 2**64, the multiplication by 9 does not: only the low
    64 bits of a factor reach the low 64 bits of a product).
    """
    product = (s1 * 5) & UINT64_MASK
    shifted = (s1 << 17) & UINT64_MASK
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    return (((product << 7) | (product >> 57)) * 9) & UINT64_MASK, s0, s1, s2 ^ shifted, \
        ((s3 << 45) | (s3 >> 19)) & UINT64_MASK


class GaussianNoise:
    """Seeded source of standard normal variates with a JSON-serializable state.

    Parameters
    ----------
    seed : int
        Integer in [0, 2**64). Equal seeds give bit-for-bit equal sequences.

    Examples
    --------
    >>> noise = GaussianNoise(seed=1)
    >>> sample = noise.normal()
    >>> saved = noise.get_state()
    >>> after = noise.normal()
    >>> noise.set_state(saved)
    >>> noise.normal() == after
    True
    """

    def __init__(self, seed):
        splitmix_state = require_seed(seed)
        words = []
        for _ in range(4):
            splitmix_state, word = splitmix64(splitmix_state)
            words.append(word)
        self._words = tuple(words)
        self._spare = 0.0
        self._has_spare = False

    def next_uint64(self):
        """Return the next 64-bit output of xoshiro256** and advance the state."""
        result, *words = _xoshiro256(*self._words)
        self._words = tuple(words)
        return result

    def uniform(self):
        """Return a uniform variate in [0, 1) with 53 random bits."""
        return (self.next_uint64() >> 11) * UNIT_INTERVAL_SCALE

    def normal(self):
        """Return a standard normal variate (mean 0, variance 1) by Box-Muller.

        The two uniforms of a pair are the next two outputs, drawn here without
        going through :meth:`uniform` (the same operations on the same words).
        """
        if self._has_spare:
            self._has_spare = False
            return self._spare
        first, s0, s1, s2, s3 = _xoshiro256(*self._words)
        second, s0, s1, s2, s3 = _xoshiro256(s0, s1, s2, s3)
        self._words = s0, s1, s2, s3
        # 1 - u lies in (0, 1], so the logarithm is always finite.
        radius = _sqrt(-2.0 * _log(1.0 - (first >> 11) * UNIT_INTERVAL_SCALE))
        angle = TWO_PI * ((second >> 11) * UNIT_INTERVAL_SCALE)
        self._spare = radius * _sin(angle)
        self._has_spare = True
        return radius * _cos(angle)

    def mark(self):
        """Return the generator's position, for :meth:`rewind` (cheaper than :meth:`get_state`)."""
        return self._words, self._spare, self._has_spare

    def rewind(self, mark):
        """Go back to a position of :meth:`mark`: the draws since are made again, bit for bit."""
        self._words, self._spare, self._has_spare = mark

    def get_state(self):
        """Return the complete generator state as a JSON-serializable dict."""
        return {
            "model": "GaussianNoise",
            "words": list(self._words),
            "spare": self._spare,
            "has_spare": self._has_spare,
        }

    def set_state(self, state):
        """Restore a state produced by :meth:`get_state`.

        Raises
        ------
        ParameterError
            If the state does not come from a GaussianNoise, its words are
            not four integers in [0, 2**64) that are not all zero (the
            all-zero state is a fixed point of xoshiro256**), or its spare is
            not finite and below :data:`LARGEST_NORMAL` in size.
        """
        require_model_tag(state, "GaussianNoise")
        words = state["words"]
        if (
            not isinstance(words, list)
            or len(words) != 4
            or not all(
                isinstance(w, int) and not isinstance(w, bool) and 0 <= w <= UINT64_MASK
                for w in words
            )
            or not any(words)
        ):
            raise ParameterError(
                f"state words must be four 64-bit unsigned integers, not all zero, got {words!r}"
            )
        spare = float(state["spare"])
        if not abs(spare) < LARGEST_NORMAL:  # also refuses NaN
            raise ParameterError(f"state spare must be a normal variate, below {LARGEST_NORMAL} in size, got {spare!r}")
        self._words = tuple(words)
        self._spare = spare
        self._has_spare = bool(state["has_spare"])
