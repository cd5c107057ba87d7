"""Requirement assertions on a run's recorded outputs, with failure messages a reviewer can read.

Each takes a :class:`cosim.Result` (or its structured ``data``), a column
``component.variable`` and a time window ``[start, stop]`` in seconds, and
raises :class:`RequirementError` (an ``AssertionError``) naming the
requirement, the value found and where.  Angles are given and reported in
arcsec (``unit="arcsec"``), lengths in mm (``unit="mm"``); SI otherwise.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from fmu_runtime.units import ARCSEC

__all__ = ["RequirementError", "assert_below", "assert_bias_below", "assert_never", "assert_rms_below",
           "assert_settles"]

#: Display units a requirement may be stated in: the factor from SI.
SCALES = {None: 1.0, "arcsec": 1.0 / ARCSEC, "mm": 1000.0}


class RequirementError(AssertionError):
    """A requirement on a run that the run does not meet."""


def _data(result) -> np.ndarray:
    """The structured array of a :class:`cosim.Result` or the array itself (whose own ``.data`` is a buffer)."""
    data = result if isinstance(result, np.ndarray) else getattr(result, "data", None)
    if not isinstance(data, np.ndarray) or data.dtype.names is None or "time" not in data.dtype.names:
        raise TypeError(f"a requirement takes a cosim.Result or its structured data array, got "
                        f"{type(result).__name__}")
    return data


def _number(name: str, value) -> float:
    """A limit, band or time: a real number, not a bool, not NaN (a NaN bound would pass every comparison)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if math.isnan(value):
        raise RequirementError(f"{name} is NaN: no requirement can be checked against it")
    return float(value)


def _window(result, column: str, start: float, stop: Optional[float], unit: Optional[str]):
    """The column's values over ``[start, stop]``, in ``unit``; a window the run does not cover, an empty
    window or NaN data fail the requirement instead of passing it."""
    data = _data(result)
    if column not in data.dtype.names:
        raise RequirementError(f"the run has no column '{column}'")
    if unit not in SCALES:
        raise ValueError(f"unit {unit!r}: choose from {', '.join(repr(u) for u in SCALES)}")
    time = data["time"]
    start = _number("start", start)
    stop = float(time[-1]) if stop is None else _number("stop", stop)
    if len(time) == 0:
        raise RequirementError(f"{column}: the run recorded no point")
    if stop > time[-1] + 1e-9 or start < time[0] - 1e-9 or stop < start:
        raise RequirementError(f"{column} over {start:g}-{stop:g} s: the run covers {time[0]:g}-{time[-1]:g} s")
    inside = (time >= start - 1e-9) & (time <= stop + 1e-9)
    values = np.asarray(data[column][inside], dtype=float) * SCALES[unit]
    if len(values) == 0:
        raise RequirementError(f"{column} over {start:g}-{stop:g} s: no recorded point in the window")
    if np.isnan(values).any():
        first = float(time[inside][np.isnan(values)][0])
        raise RequirementError(f"{column} over {start:g}-{stop:g} s is NaN at t = {first:g} s")
    return values, stop


def _unit(unit: Optional[str]) -> str:
    return f" {unit}" if unit else ""


def _require(result, column, start, stop, unit, statistic, name, ok, requirement) -> float:
    values, stop = _window(result, column, start, stop, unit)
    value = float(statistic(values))
    if not ok(value):
        raise RequirementError(f"{column} {name} over {start:g}-{stop:g} s is {value:.4g}{_unit(unit)}, "
                               f"required {requirement}{_unit(unit)}")
    return value


def assert_rms_below(result, column: str, limit: float, start: float = 0.0, stop: Optional[float] = None,
                     unit: Optional[str] = None) -> float:
    """Require ``sqrt(mean(x²)) < limit`` over the window; return the rms.

    Examples
    --------
    >>> assert_rms_below(result, "vehicle.attitude", 2.0, start=100.0, unit="arcsec")  # doctest: +SKIP
    """
    limit = _number("limit", limit)
    return _require(result, column, start, stop, unit, lambda x: np.sqrt(np.mean(x ** 2)), "rms",
                    lambda value: value < limit, f"below {limit:g}")


def assert_bias_below(result, column: str, limit: float, start: float = 0.0, stop: Optional[float] = None,
                      unit: Optional[str] = None) -> float:
    """Require ``|mean(x)| < limit`` over the window; return the mean."""
    limit = _number("limit", limit)
    return _require(result, column, start, stop, unit, np.mean, "mean", lambda value: abs(value) < limit,
                    f"within ±{limit:g}")


def assert_below(result, column: str, limit: float, start: float = 0.0, stop: Optional[float] = None,
                 unit: Optional[str] = None) -> float:
    """Require ``max |x| < limit`` over the window; return the largest magnitude."""
    limit = _number("limit", limit)
    values, stop = _window(result, column, start, stop, unit)
    largest = float(np.max(np.abs(values)))
    if not largest < limit:
        at = float(_data(result)["time"][(_data(result)["time"] >= start - 1e-9)][int(np.argmax(np.abs(values)))])
        raise RequirementError(f"|{column}| reaches {largest:.4g}{_unit(unit)} at t = {at:g} s, "
                               f"required below {limit:g}{_unit(unit)} over {start:g}-{stop:g} s")
    return largest


def assert_settles(result, column: str, band: float, within: float, unit: Optional[str] = None) -> float:
    """Require ``|x| <= band`` from ``t = within`` to the end of the run; return the settling time.

    The settling time is the first time after which ``|x|`` stays inside the band.
    """
    data = _data(result)
    band, within = _number("band", band), _number("within", within)
    values, _ = _window(result, column, float(data["time"][0]) if len(data) else 0.0, None, unit)
    outside = np.nonzero(np.abs(values) > band)[0]
    time = data["time"]
    settled = 0.0 if len(outside) == 0 else (float(time[outside[-1] + 1]) if outside[-1] + 1 < len(time)
                                              else math.inf)
    if not settled <= within:
        when = "never" if math.isinf(settled) else f"at {settled:g} s"
        raise RequirementError(f"{column} settles inside ±{band:g}{_unit(unit)} {when}, required by {within:g} s")
    return settled


def assert_never(result, column: str, start: float = 0.0, stop: Optional[float] = None) -> None:
    """Require a Boolean output to stay false over the window (never saturated, never slack)."""
    values, stop = _window(result, column, start, stop, None)
    true = np.nonzero(values)[0]
    if len(true):
        time = _data(result)["time"]
        first = float(time[time >= start - 1e-9][true[0]])
        raise RequirementError(f"{column} is true at t = {first:g} s ({len(true)} communication points in "
                               f"{start:g}-{stop:g} s), required never")
