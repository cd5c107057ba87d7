"""Declarative variables for pythonfmu slaves, with units.

pythonfmu registers variables without units, display units or structure
information.  Each FMU script of this project declares its interface once, as
a tuple of :class:`Variable`, and calls :func:`declare` in ``__init__``; the
FMU builder (:mod:`cosim.build`) writes the modelDescription from the same
declaration, so the variables a host sees and the variables the slave serves
cannot drift apart.

This module ships inside every FMU: it imports only the standard library and
pythonfmu.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Optional, Tuple

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

ARCSEC_PER_RAD = 648000.0 / math.pi


@dataclass(frozen=True)
class UnitDefinition:
    """An SI unit as FMI 2.0 ``BaseUnit`` exponents, with its display units.

    ``display`` holds ``(name, factor)`` pairs: value_display = factor * value.
    """

    name: str
    exponents: Tuple[Tuple[str, int], ...]
    display: Tuple[Tuple[str, float], ...] = ()


UNITS = {u.name: u for u in (
    UnitDefinition("rad", (("rad", 1),), (("arcsec", ARCSEC_PER_RAD), ("deg", 180.0 / math.pi))),
    UnitDefinition("rad/s", (("rad", 1), ("s", -1)), (("arcsec/s", ARCSEC_PER_RAD),)),
    UnitDefinition("rad.s", (("rad", 1), ("s", 1)), (("arcsec.s", ARCSEC_PER_RAD),)),
    UnitDefinition("m", (("m", 1),), (("mm", 1000.0), ("in", 1.0 / 0.0254))),
    UnitDefinition("m/s", (("m", 1), ("s", -1)), (("mm/s", 1000.0),)),
    UnitDefinition("m/s2", (("m", 1), ("s", -2))),
    UnitDefinition("s", (("s", 1),)),
    UnitDefinition("kg", (("kg", 1),)),
    UnitDefinition("kg.m2", (("kg", 1), ("m", 2))),
    UnitDefinition("N", (("kg", 1), ("m", 1), ("s", -2))),
    UnitDefinition("N.m", (("kg", 1), ("m", 2), ("s", -2))),
    UnitDefinition("N/m", (("kg", 1), ("s", -2))),
    UnitDefinition("N.s/m", (("kg", 1), ("s", -1))),
    UnitDefinition("N.m.s/rad", (("kg", 1), ("m", 2), ("s", -1), ("rad", -1))),
    UnitDefinition("N2.m2.s", (("kg", 2), ("m", 4), ("s", -3))),
    UnitDefinition("1/(m.s2)", (("m", -1), ("s", -2))),
    UnitDefinition("m/rad", (("m", 1), ("rad", -1))),
    UnitDefinition("m.s/rad", (("m", 1), ("s", 1), ("rad", -1))),
    UnitDefinition("m/(rad.s)", (("m", 1), ("rad", -1), ("s", -1))),
    UnitDefinition("1/s", (("s", -1),)),
)}

#: The display unit a person reads for each SI unit (the SSD and the CLI use it too).
DISPLAY_UNIT = {"rad": "arcsec", "rad/s": "arcsec/s", "rad.s": "arcsec.s", "m": "mm", "m/s": "mm/s"}


@dataclass(frozen=True)
class Variable:
    """One FMI 2.0 scalar variable of a slave.

    ``kind`` is ``"Real"``, ``"Integer"`` or ``"Boolean"``; ``unit`` is a key of
    :data:`UNITS` or ``None`` for a dimensionless value.
    """

    name: str
    kind: str
    causality: str
    variability: str
    description: str
    start: object = None
    unit: Optional[str] = None
    initial: Optional[str] = None
    min: Optional[float] = None
    max: Optional[float] = None

    @property
    def display_unit(self) -> Optional[str]:
        return DISPLAY_UNIT.get(self.unit)


def parameter(name, start, unit, description, kind="Real", min=None, max=None, variability="fixed"):
    """A fixed parameter with an exact start value."""
    return Variable(name, kind, "parameter", variability, description, start, unit, "exact", min, max)


def calculated_parameter(name, unit, description):
    """A Real computed from the parameters during initialization."""
    return Variable(name, "Real", "calculatedParameter", "fixed", description, None, unit, "calculated")


def real_input(name, start, unit, description):
    return Variable(name, "Real", "input", "continuous", description, start, unit)


def real_output(name, unit, description, variability="continuous"):
    return Variable(name, "Real", "output", variability, description, None, unit, "calculated")


def boolean_output(name, description):
    return Variable(name, "Boolean", "output", "discrete", description, None, None, "calculated")


def integer_output(name, description):
    return Variable(name, "Integer", "output", "discrete", description, None, None, "calculated")


_PYTHONFMU_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {c.name: c for c in Fmi2Causality}
_VARIABILITY = {v.name: v for v in Fmi2Variability}
_INITIAL = {i.name: i for i in Fmi2Initial}
_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False}


def declare(slave, variables) -> None:
    """Give ``slave`` one attribute per variable (its start value) and register them.

    Value references are the positions in ``variables``, which is what the
    builder writes into the modelDescription.
    """
    for variable in variables:
        setattr(slave, variable.name, variable.start if variable.start is not None else _ZERO[variable.kind])
        slave.register_variable(_PYTHONFMU_TYPES[variable.kind](
            variable.name,
            causality=_CAUSALITY[variable.causality],
            variability=_VARIABILITY[variable.variability],
            initial=_INITIAL[variable.initial] if variable.initial else None,
            description=variable.description,
        ))


def parameter_values(slave, variables) -> dict:
    """The current values of the slave's parameters, by name."""
    return {v.name: getattr(slave, v.name) for v in variables if v.causality == "parameter"}


class ModelSlave(Fmi2Slave):
    """A pythonfmu slave that wraps one plain-Python model object.

    Subclasses set ``VARIABLES`` (their interface), ``INPUTS`` (the names
    passed to ``model.step`` after time and step size) and implement
    :meth:`make_model` (parameters by name -> model).  The slave copies inputs
    in, calls the model and copies outputs out; nothing else.

    The FMU state holds the variables *and* the model's own complete state
    (estimator, integrator, stepper motion, noise generator), so that
    ``fmi2GetFMUstate``/``fmi2SetFMUstate`` and their serialized form restore a
    run bit for bit.
    """

    VARIABLES: Tuple[Variable, ...] = ()
    INPUTS: Tuple[str, ...] = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu puts the resources folder at the front of sys.path for every instance; in a
        # long campaign the host's sys.path would grow by one entry per run, so keep one
        resources = kwargs.get("resources")
        while resources is not None and sys.path.count(resources) > 1:
            sys.path.remove(resources)
        declare(self, self.VARIABLES)
        self._outputs = tuple(v.name for v in self.VARIABLES if v.causality == "output")
        self._calculated = tuple(v.name for v in self.VARIABLES if v.causality == "calculatedParameter")
        # value reference -> attribute name, by type: the getters and setters below run on every step
        self._readable = {kind: {vr: v.name for vr, v in enumerate(self.VARIABLES) if v.kind == kind}
                          for kind in ("Real", "Integer", "Boolean")}
        self._writable = {kind: {vr: v.name for vr, v in enumerate(self.VARIABLES)
                                 if v.kind == kind and v.causality in ("input", "parameter")}
                          for kind in ("Real", "Integer", "Boolean")}
        self.model = None
        self._initializing = False
        self._error = None  # the message of a failed initialization or step

    def make_model(self, parameters: dict):
        raise NotImplementedError

    def enter_initialization_mode(self):
        self._initializing = True

    def exit_initialization_mode(self):
        self._initializing = False
        self._run(self._initialize, sticky=True)

    # FMI 2.0: in initialization mode the outputs and calculated parameters (initial="calculated")
    # follow the parameters and inputs set so far; hosts such as libcosim read them there to pass
    # initial values between FMUs, so answer from a model built on the current values
    def get_real(self, vrs):
        return self._get("Real", float, vrs)

    def get_integer(self, vrs):
        return self._get("Integer", int, vrs)

    def get_boolean(self, vrs):
        return self._get("Boolean", bool, vrs)

    def set_real(self, vrs, values):
        self._set("Real", vrs, values)

    def set_integer(self, vrs, values):
        self._set("Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._set("Boolean", vrs, values)

    def _get(self, kind, convert, vrs):
        self._update_initial_outputs()
        names = self._readable[kind]
        try:
            return [convert(getattr(self, names[vr])) for vr in vrs]
        except KeyError as error:
            raise TypeError(f"value reference {error.args[0]} is not a {kind} variable") from None

    def _set(self, kind, vrs, values):
        names = self._writable[kind]
        try:
            for vr, value in zip(vrs, values):
                setattr(self, names[vr], value)
        except KeyError as error:
            raise TypeError(f"value reference {error.args[0]} is not a {kind} input or parameter") from None

    def _update_initial_outputs(self):
        if self._initializing:
            self._run(self._initialize, sticky=False)

    def do_step(self, current_time, step_size):
        return self._run(self._step, current_time, step_size, sticky=True)

    def _initialize(self):
        self.model = self.make_model(parameter_values(self, self.VARIABLES))
        self._copy_outputs()
        for name in self._calculated:
            setattr(self, name, getattr(self.model, name))

    def _step(self, current_time, step_size):
        self.model.step(current_time, step_size, *[getattr(self, name) for name in self.INPUTS])
        self._copy_outputs()

    def _copy_outputs(self):
        for name in self._outputs:
            setattr(self, name, getattr(self.model, name))

    def _run(self, action, *args, sticky: bool) -> bool:
        # A user's mistake (a ValueError from the model: a bad parameter, a NaN input) is logged
        # with fmi2Error and the call returns normally. Raising would make pythonfmu answer
        # fmi2Fatal and release this instance; the FMU's entry library (cosim/fmu_loader.c)
        # instead returns fmi2Error from every call during which the instance logged an error.
        # After a failed initialization or step the instance stays failed.
        if self._error is not None:
            self.log(f"the instance failed earlier: {self._error}", Fmi2Status.error)
            return False
        try:
            action(*args)
        except ValueError as error:
            if sticky:
                self._error = str(error)
            self.log(str(error), Fmi2Status.error)
            return False
        return True

    def _get_fmu_state(self):
        return {
            "variables": {v.name: getattr(self, v.name) for v in self.VARIABLES},
            "model": None if self.model is None else self.model.get_state(),
            "error": self._error,
        }

    def _set_fmu_state(self, state):
        self._error = state["error"]
        for name, value in state["variables"].items():
            setattr(self, name, value)
        if state["model"] is None:
            self.model = None
        else:
            self.model = self.make_model(parameter_values(self, self.VARIABLES))
            self.model.set_state(state["model"])
