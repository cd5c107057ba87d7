"""Fixed-step co-simulation algorithms, Gauss-Seidel and Jacobi, as stepping plans: their schedule as data.

Time is counted in integer ticks of the base step ``h`` (time = ticks * h, no
float accumulation).  A component may have its own step, a whole number
``r`` of base steps; it steps on the ticks that are multiples of it, from
``t = tick * h`` over ``r * h``.

An algorithm is a :class:`StepPlan`: the operations of one tick in order,
each done on the ticks its component is due.  The Python loop
(:meth:`StepPlan.bind`) and the compiled one (:mod:`cosim.compiled`) both
execute that plan, so an algorithm is written once.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

from .errors import CosimError
from .ssp import suggest
from .system import System

__all__ = ["Action", "Operation", "StepPlan", "Algorithm", "GaussSeidel", "Jacobi", "ALGORITHMS", "step_ratios"]


def step_ratios(system: System, base_step: float, component_steps: Dict[str, float]) -> Dict[str, int]:
    """Each component's step as a whole number of base steps."""
    ratios = {}
    for name in system.slaves:
        step = component_steps.get(name, base_step)
        ratio = round(step / base_step)
        if ratio < 1 or abs(ratio * base_step - step) > 1e-9 * step:
            raise CosimError(f"step of {name} ({step!r} s) is not a whole multiple of the base step {base_step!r} s")
        ratios[name] = ratio
    for name in component_steps:
        if name not in system.slaves:
            raise CosimError(f"--component-step names unknown component '{name}'{suggest(name, system.slaves)}")
    return ratios


class Action(IntEnum):
    """What one operation of a plan does to its component; the numbers are ``stepping.c``'s too."""

    SET_INPUTS = 0  # fmi2SetXXX of every input, from the component's input arrays
    DO_STEP = 1  # fmi2DoStep from t = tick * h over its step r * h
    GET_OUTPUTS = 2  # fmi2GetXXX of every output, into its output arrays
    TRANSFER = 3  # copy its outputs along its outgoing connections into the input arrays of their targets


class Operation(NamedTuple):
    """One operation of a tick: ``action`` on ``component``, done only on the ticks that component is due."""

    action: Action
    component: str


class StepPlan(NamedTuple):
    """The schedule of a fixed-step algorithm as data: what one tick does, in order.

    At tick ``n`` every operation whose component is due (``n % r == 0`` for
    its step ratio ``r``) is done, in the order of ``operations``; a
    ``DO_STEP`` steps its component from ``n * base_step`` over
    ``r * base_step``.

    Attributes
    ----------
    base_step : float
        ``h`` [s].
    ratios : tuple of (str, int)
        Each component's step ratio ``r``, in the system's stepping order.
    operations : tuple of Operation
        One tick's operations, in order.
    """

    base_step: float
    ratios: Tuple[Tuple[str, int], ...]
    operations: Tuple[Operation, ...]

    @classmethod
    def of(cls, base_step: float, ratios: Dict[str, int], operations: Sequence[Operation]) -> "StepPlan":
        """The plan, checked: every operation an :class:`Action` on a component of ``ratios``, every ratio >= 1.

        Raises
        ------
        CosimError
            When an operation has no known action or names a component without a ratio, or a ratio is not a
            whole number of at least 1.
        """
        actions = {action.value: action for action in Action}
        for number, (action, component) in enumerate(operations):
            if action not in actions:
                raise CosimError(f"step plan: operation {number} on '{component}' has action {action!r}, "
                                 f"not one of {', '.join(a.name for a in Action)}")
        operations = tuple(Operation(actions[action], component) for action, component in operations)
        for name, ratio in ratios.items():
            if not isinstance(ratio, int) or isinstance(ratio, bool) or ratio < 1:
                raise CosimError(f"step plan: the step ratio of {name} is {ratio!r}, not a whole number >= 1")
        for operation in operations:
            if operation.component not in ratios:
                raise CosimError(f"step plan: {operation.action.name} names '{operation.component}', "
                                 f"which has no step ratio{suggest(operation.component, ratios)}")
        return cls(base_step, tuple(ratios.items()), operations)

    def bind(self, system) -> Callable[[int, int], None]:
        """The plan in Python over ``system``: ``run(first, stop)`` does the operations of ticks ``first .. stop - 1``.

        Each operation calls the slave's ``set_inputs()``, ``do_step(time,
        step)`` or ``get_outputs()``, or the ``transfer()`` of each of its
        outgoing links; the compiled loop (:class:`cosim.compiled.CompiledLoop`,
        whose ``run`` is the same) makes the same FMI calls and copies.
        """
        ratios = dict(self.ratios)
        base_step = self.base_step
        # runs of consecutive operations with the same ratio, due together: (ratio, [(function, step size or 0)]),
        # a transfer one function per link, a step the only one with a size (ratio * h > 0)
        groups: List[Tuple[int, list]] = []
        for action, name in self.operations:
            slave, ratio = system.slaves[name], ratios[name]
            if action == Action.SET_INPUTS:
                calls = [(slave.set_inputs, 0.0)]
            elif action == Action.DO_STEP:
                calls = [(slave.do_step, ratio * base_step)]
            elif action == Action.GET_OUTPUTS:
                calls = [(slave.get_outputs, 0.0)]
            else:
                calls = [(link.transfer, 0.0) for link in system.outgoing[name]]
            if groups and groups[-1][0] == ratio:
                groups[-1][1].extend(calls)
            else:
                groups.append((ratio, calls))

        def run(first_tick: int, stop_tick: int) -> None:
            for tick in range(first_tick, stop_tick):
                time = tick * base_step
                for ratio, calls in groups:
                    if tick % ratio == 0:
                        for function, step_size in calls:
                            if step_size:
                                function(time, step_size)
                            else:
                                function()

        return run


class Algorithm:
    """A fixed-step algorithm over ``system``: its :attr:`plan`, and :meth:`step`, one tick of it in Python.

    A subclass gives :meth:`operations`, the order of one tick, and its
    ``name``; the plan follows.  :class:`cosim.execution.Execution` executes
    the plan itself, in C when it can (:mod:`cosim.compiled`), else through
    :meth:`StepPlan.bind`.  An algorithm whose tick is no plan of this clock
    sets :attr:`plan` to None and overrides :meth:`step`, which the Python
    loop then calls.
    """

    name = ""

    def __init__(self, system: System, base_step: float, ratios: Dict[str, int]):
        self.base_step = base_step
        self.plan: Optional[StepPlan] = StepPlan.of(base_step, {name: ratios[name] for name in system.slaves},
                                                    self.operations(list(system.slaves)))
        self._run = self.plan.bind(system)

    @staticmethod
    def operations(components: List[str]) -> List[Operation]:
        """One tick's operations on ``components`` (in stepping order), in the order they are done."""
        raise NotImplementedError

    def step(self, tick: int) -> None:
        """Do the operations of ``tick`` (outside a run: :class:`cosim.execution.Execution` executes the plan)."""
        self._run(tick, tick + 1)


class GaussSeidel(Algorithm):
    """Step the components one after another; each sees the newest outputs of the ones before it.

    Per due component, in stepping order: set inputs, do step, get outputs, transfer.
    """

    name = "gauss-seidel"

    @staticmethod
    def operations(components: List[str]) -> List[Operation]:
        return [Operation(action, name) for name in components
                for action in (Action.SET_INPUTS, Action.DO_STEP, Action.GET_OUTPUTS, Action.TRANSFER)]


class Jacobi(Algorithm):
    """Step every due component from the same outputs, then exchange.

    Per due component: set inputs, do step, get outputs; then the transfers of every due component.
    """

    name = "jacobi"

    @staticmethod
    def operations(components: List[str]) -> List[Operation]:
        return ([Operation(action, name) for name in components
                 for action in (Action.SET_INPUTS, Action.DO_STEP, Action.GET_OUTPUTS)]
                + [Operation(Action.TRANSFER, name) for name in components])


ALGORITHMS = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}
