"""The pointing controller on a sample clock, for hosts that step it more finely.

The controller samples every ``T`` seconds whatever the communication step of
the host, as long as ``T`` is a whole multiple of it: a step that starts on a
sample instant takes the measurement set for that instant and computes the
command, which is then held until the next sample.
"""
from __future__ import annotations

import math

from controller_fmu.controller import PointingController
from controller_fmu.design import ControllerDesign
from fmu_runtime.errors import InputError, ParameterError

# relative tolerance for "this time is a sample instant" (host times are n*h in floating point)
_CLOCK_TOLERANCE = 1e-9

OUTPUTS = ("command", "attitude_prior", "attitude_estimate", "rate_estimate",
           "cm_estimate", "innovation", "integral")


class SampledController:
    """Run a :class:`PointingController` on the sample instants ``n*T``.

    Parameters
    ----------
    parameters : ControllerDesign
        The design parameters; ``sample_period`` is ``T``.

    Attributes
    ----------
    command, attitude_prior, ... : float
        The outputs of the last sample (zero before the first one).
    K1..K4, L1..L3 : float
        The feedback and current-estimator gains of the design.
    """

    def __init__(self, parameters: ControllerDesign):
        parameters.validate()
        self.parameters = parameters
        self.controller = PointingController(parameters)
        self.K1, self.K2, self.K3, self.K4 = self.controller.gains.K
        self.L1, self.L2, self.L3 = self.controller.gains.L
        self.last_sample = -1
        for name in OUTPUTS:
            setattr(self, name, 0.0)

    def step(self, time: float, step_size: float, measurement: float) -> None:
        """Advance from ``time`` to ``time + step_size``, sampling at ``n*T``."""
        # checked at every step, not only at samples: a NaN between samples is a fault upstream
        # that must be reported where it appears
        if not math.isfinite(measurement):
            raise InputError(f"measurement must be finite, got {measurement!r} rad at t = {time!r} s")
        period = self.parameters.sample_period
        tolerance = _CLOCK_TOLERANCE * period
        index = round(time / period)
        on_sample = abs(time - index * period) <= tolerance
        next_sample = index + 1 if (on_sample or index * period < time) else index
        if time + step_size > next_sample * period + tolerance:
            raise ParameterError(
                f"the communication step {step_size!r} s from t = {time!r} s passes over the sample instant "
                f"{next_sample * period!r} s: sample_period {period!r} s must be a whole multiple of the step")
        if on_sample and index != self.last_sample:
            self.controller.sample(measurement)
            self.last_sample = index
            for name in OUTPUTS:
                setattr(self, name, getattr(self.controller, name))

    def get_state(self) -> dict:
        return {"controller": self.controller.get_state(), "last_sample": self.last_sample,
                "outputs": {name: getattr(self, name) for name in OUTPUTS}}

    def set_state(self, state: dict) -> None:
        self.controller.set_state(state["controller"])
        self.last_sample = state["last_sample"]
        for name, value in state["outputs"].items():
            setattr(self, name, value)

