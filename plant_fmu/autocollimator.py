r"""Split-detector autocollimator measuring the vehicle attitude.

Model
-----
A mirror on the vehicle tilted by :math:`q` returns the collimated beam at
:math:`2q`, so the objective lens (focal length :math:`f`) images the source
at a distance (paper Eq. 8)

.. math::

    d = 2 q f

from the optical axis on the focal plane.  The image is modelled as a spot
of uniform irradiance and half-height :math:`w = 2 f \theta_r`, where
:math:`\theta_r` is the dynamic range, so that the spot just leaves one of
the two phototransistors when :math:`|q| = \theta_r`.  The phototransistors
cover the two halves of the focal plane above and below the axis and are
large compared with the spot.  With the spot power normalized to 1, the
energy on each detector is its overlap with the spot divided by :math:`2w`:

.. math::

    E_{up} = \frac{\mathrm{clip}(w + d, 0, 2w)}{2w}, \qquad
    E_{low} = \frac{\mathrm{clip}(w - d, 0, 2w)}{2w},

and the normalized difference signal is

.. math::

    s = \frac{E_{up} - E_{low}}{E_{up} + E_{low}}
      = \begin{cases} d / w & |d| \le w \\ \mathrm{sign}(d) & |d| > w. \end{cases}

The output is :math:`y = s\,\theta_r + \sigma\, n` with :math:`n` a standard
normal sample drawn at every step, so :math:`y = q + \sigma n` inside the
range and :math:`y = \pm\theta_r + \sigma n` (saturated) beyond it.
"""

import math
from dataclasses import dataclass
from math import isfinite

from fmu_runtime.errors import (
    ParameterError,
    require_finite,
    require_finite_input,
    require_finite_result,
    require_model_tag,
    require_non_negative,
    require_positive,
    require_seed,
    require_step_inputs,
)
from plant_fmu.noise import LARGEST_NORMAL, GaussianNoise
from fmu_runtime.units import ARCSEC

__all__ = ["DEGREE", "Autocollimator", "AutocollimatorParameters"]

DEGREE = math.pi / 180.0


@dataclass(frozen=True)
class AutocollimatorParameters:
    """Parameters of :class:`Autocollimator` (SI units).

    Attributes
    ----------
    focal_length : float
        Objective focal length f [m].
    dynamic_range : float
        Half-width theta_r of the linear range [rad] (paper: +/-0.5 deg).
    noise_rms : float
        Standard deviation of the white measurement noise [rad]
        (paper: 0.75 arcsec rms static output noise).
    seed : int
        Seed of the noise generator, in [0, 2**64).
    """

    focal_length: float = 0.2
    dynamic_range: float = 0.5 * DEGREE
    noise_rms: float = 0.75 * ARCSEC
    seed: int = 1

    def validate(self):
        """Raise ParameterError if any parameter is outside its domain."""
        focal_length = require_positive("focal_length", self.focal_length, "m")
        dynamic_range = require_positive("dynamic_range", self.dynamic_range, "rad")
        noise_rms = require_non_negative("noise_rms", self.noise_rms, "rad")
        require_seed(self.seed)
        # every output of every step is then finite, whatever the (finite) attitude: the signal is in
        # [-1, 1] and no normal variate is larger than LARGEST_NORMAL
        half_height = 2.0 * focal_length * dynamic_range
        if not (0.0 < half_height < math.inf):
            raise ParameterError(f"the spot half-height 2 focal_length dynamic_range must be positive and finite, "
                                 f"got {half_height!r} m")
        if not math.isfinite(dynamic_range + LARGEST_NORMAL * noise_rms):
            raise ParameterError(f"noise_rms {noise_rms!r} rad with dynamic_range {dynamic_range!r} rad could give "
                                 "an infinite measurement")

    @property
    def spot_half_height(self):
        """Half-height w = 2 f theta_r of the spot on the focal plane [m]."""
        return 2.0 * self.focal_length * self.dynamic_range


class Autocollimator:
    """Autocollimator with a two-element split detector and white output noise.

    Parameters
    ----------
    parameters : AutocollimatorParameters, optional
        Validated on construction; defaults to the paper's instrument.

    Attributes
    ----------
    time : float
        Model time at the end of the last step [s].
    measurement : float
        Measured attitude [rad]: ``detector_signal * dynamic_range + noise``.
    in_range : bool
        True when the spot lies on both detectors, ``|d| <= w``.
    detector_signal : float
        Normalized difference s = (E_up - E_low) / (E_up + E_low), in [-1, 1].
    spot_displacement : float
        Spot displacement d = 2 q f on the focal plane [m].
    upper_energy, lower_energy : float
        Fractions of the spot power on the upper and lower detector.
    """

    MODEL_NAME = "Autocollimator"

    def __init__(self, parameters=None, attitude=0.0):
        self.parameters = AutocollimatorParameters() if parameters is None else parameters
        self.parameters.validate()
        p = self.parameters
        # read at every step: the parameters are frozen, so the optics' constants are taken once
        self._half_height, self._focal_length = p.spot_half_height, p.focal_length
        self._dynamic_range, self._noise_rms = p.dynamic_range, p.noise_rms
        self._noise = GaussianNoise(p.seed)
        self.time = 0.0
        # the output at the start is already a measurement of the initial attitude
        self._measure(require_finite_input("attitude", attitude, "rad"))

    def _set_optics(self, attitude):
        """Compute the detector signal and the in_range flag (the spot's position and energies on demand).

        The two energies share the part of the spot that straddles the axis
        symmetrically, which cancels in E_up - E_low.  Subtracting the two
        rounded energies would lose most digits for small angles, so the
        difference is formed from the asymmetric remainder only: with
        ``d_c = clip(d, -w, w)``, E_up = (w + d_c) / 2w, E_low = (w - d_c) / 2w
        and E_up - E_low = d_c / w exactly in exact arithmetic.
        """
        self._attitude = attitude
        half_height = self._half_height
        displacement = 2.0 * attitude * self._focal_length
        # (E_up - E_low) / (E_up + E_low) = d_c / w with E_up + E_low = 1 (whole spot on the detectors): -1, 1
        # or d / w, since +-w / w is exactly +-1
        self.detector_signal = (-1.0 if displacement < -half_height else
                                (1.0 if displacement > half_height else displacement / half_height))
        self.in_range = abs(displacement) <= half_height

    def _clipped(self, displacement):
        """``clip(d, -w, w)``, as ``min(max(d, -w), w)`` picks it."""
        half_height = self._half_height
        return -half_height if displacement < -half_height else (half_height if displacement > half_height
                                                                 else displacement)

    @property
    def spot_displacement(self):
        """Spot displacement d = 2 q f on the focal plane [m]."""
        return 2.0 * self._attitude * self._focal_length

    @property
    def upper_energy(self):
        """Fraction E_up = (w + d_c) / 2w of the spot power on the upper detector."""
        return (self._half_height + self._clipped(self.spot_displacement)) / (2.0 * self._half_height)

    @property
    def lower_energy(self):
        """Fraction E_low = (w - d_c) / 2w of the spot power on the lower detector."""
        return (self._half_height - self._clipped(self.spot_displacement)) / (2.0 * self._half_height)

    def step(self, time, step_size, attitude):
        """Measure ``attitude`` [rad] and add a fresh noise sample.

        Parameters
        ----------
        time : float
            Communication time at the start of the step [s].
        step_size : float
            Step length h > 0 [s]; the sensor is static, h only advances time.
        attitude : float
            True mirror (vehicle) attitude q [rad].

        Raises
        ------
        InputError
            If an input is not finite or ``step_size`` is not positive.
        ResultError
            If the time at the end of the step would not be finite (every other output is, see
            :meth:`AutocollimatorParameters.validate`).
        """
        time, step_size, attitude = require_step_inputs(time, step_size, "attitude", attitude, "rad")
        end = time + step_size
        if not isfinite(end):  # checked before the draw: a refused step leaves the generator where it was
            require_finite_result("time", end, "s")
        self._measure(attitude)
        self.time = end

    def _measure(self, attitude):
        self._set_optics(attitude)
        # A sample is drawn even with zero noise so the generator sequence
        # does not depend on noise_rms.
        noise = self._noise.normal()
        self.measurement = self.detector_signal * self._dynamic_range + self._noise_rms * noise

    def get_state(self):
        """Return the complete model state as a JSON-serializable dict."""
        return {
            "model": self.MODEL_NAME,
            "time": self.time,
            "attitude": self._attitude,
            "measurement": self.measurement,
            "noise": self._noise.get_state(),
        }

    def set_state(self, state):
        """Restore a state produced by :meth:`get_state` of a sensor with the same parameters.

        Raises
        ------
        ParameterError
            If the state comes from another model or holds non-finite numbers.
        """
        require_model_tag(state, self.MODEL_NAME)
        time = require_finite("state time", state["time"], "s")
        attitude = require_finite("state attitude", state["attitude"], "rad")
        measurement = require_finite("state measurement", state["measurement"], "rad")
        noise = GaussianNoise(self.parameters.seed)
        noise.set_state(state["noise"])
        self.time = time
        self.measurement = measurement
        self._noise = noise
        self._set_optics(attitude)
