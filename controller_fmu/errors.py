"""Typed errors of the controller: a bad design parameter or a bad input.

Messages are one line and name the parameter or input, its value, its unit and
what is wrong with it, e.g. ``sample_period = -0.5 s: must be positive``.
"""


class ParameterError(ValueError):
    """A design parameter is outside its valid range."""


class InputError(ValueError):
    """A value passed at run time (a measurement, a state, a matrix) is invalid."""
