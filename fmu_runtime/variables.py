"""Declarative FMI 2.0 variables: one tuple per slave, read by the slave, the native layer and the builder.

pythonfmu registers variables without units, display units or structure
information.  Each FMU class of this project declares its interface once, as a
tuple of :class:`Variable`; the slave registers it with pythonfmu
(:func:`declare`), the native layer reads its value references, types,
causalities and variabilities (:func:`native_table`) to check every call, and
the builder writes the modelDescription from it, so the variables a host sees
and the variables the slave serves cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from .units import DISPLAY_UNIT

__all__ = ["Variable", "boolean_output", "calculated_parameter", "integer_output", "native_table", "parameter",
           "real_input", "real_output"]

# the numbering fmi2_python.c uses for kinds, causalities and variabilities
KINDS = ("Real", "Integer", "Boolean")
CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local", "independent")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")


@dataclass(frozen=True)
class Variable:
    """One FMI 2.0 scalar variable of a slave.

    ``kind`` is ``"Real"``, ``"Integer"`` or ``"Boolean"``; ``unit`` is a key of
    :data:`fmu_runtime.units.UNITS` or ``None`` for a dimensionless value.
    ``initial_inputs`` names the inputs an output or calculated parameter is
    computed from in initialization mode (its ``InitialUnknowns``
    dependencies besides the parameters); ``None`` (the default) is every
    input.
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
    initial_inputs: Optional[Tuple[str, ...]] = None

    def __post_init__(self):
        if self.kind not in KINDS or self.causality not in CAUSALITIES or self.variability not in VARIABILITIES:
            raise ValueError(f"variable {self.name}: {self.kind}/{self.causality}/{self.variability} is not "
                             "a combination the native layer knows")

    @property
    def display_unit(self) -> Optional[str]:
        return DISPLAY_UNIT.get(self.unit)


def parameter(name, start, unit, description, kind="Real", min=None, max=None, variability="fixed"):
    """A fixed parameter with an exact start value."""
    return Variable(name, kind, "parameter", variability, description, start, unit, "exact", min, max)


def calculated_parameter(name, unit, description):
    """A Real computed from the parameters during initialization."""
    return Variable(name, "Real", "calculatedParameter", "fixed", description, None, unit, "calculated",
                    initial_inputs=())


def real_input(name, start, unit, description):
    return Variable(name, "Real", "input", "continuous", description, start, unit)


def real_output(name, unit, description, variability="continuous", initial_inputs=None, min=None, max=None):
    """An output computed in ``doStep``; ``min``/``max`` are bounds the model guarantees."""
    return Variable(name, "Real", "output", variability, description, None, unit, "calculated", min, max,
                    initial_inputs=initial_inputs)


def boolean_output(name, description, initial_inputs=None):
    return Variable(name, "Boolean", "output", "discrete", description, None, None, "calculated",
                    initial_inputs=initial_inputs)


def integer_output(name, description, initial_inputs=None):
    return Variable(name, "Integer", "output", "discrete", description, None, None, "calculated",
                    initial_inputs=initial_inputs)


def native_table(variables) -> tuple:
    """``(name, kind, causality, variability)`` numbered for the native layer; row i is value reference i."""
    return tuple((v.name, KINDS.index(v.kind), CAUSALITIES.index(v.causality), VARIABILITIES.index(v.variability))
                 for v in variables)
