"""The stepping loop: an algorithm over a built system, from tick to tick, with its observers.

Setup (:func:`cosim.system.build_system`) is kept apart from execution:
an :class:`Execution` only steps what it is given and tells its observers.
"""
from __future__ import annotations

import time
from typing import Sequence

from .compiled import compiled_loop
from .observers import Observer

__all__ = ["Execution"]


class Execution:
    """Step ``algorithm`` over ``system`` and call ``observers`` (see :mod:`cosim.observers`).

    Call order of :meth:`run`, the one place it is written down:

    1. ``observer.initialized(system, first_tick)`` for each observer, in order;
    2. for ``tick`` in ``first_tick .. stop_tick - 1``: the algorithm's plan
       for the tick (:class:`cosim.algorithm.StepPlan`: its operations in
       order, set inputs, do step, get outputs, transfer, each on the ticks
       its component is due), then ``observer.step_complete(system, tick + 1)``
       for each observer, in order, at the ticks its ``next_call`` names
       (every tick unless it says otherwise).  The plan runs in C when the
       compiled loop is there (:mod:`cosim.compiled`), else in Python
       (:meth:`StepPlan.bind <cosim.algorithm.StepPlan.bind>`; an algorithm
       without a plan, through its ``step``).  In C the rows of the first
       observer that offers its ``row_layout`` (a recorder of every tick)
       are made there too, the Boolean outputs of the observers that offer
       ``watches`` are followed there (those observers then get no
       ``step_complete``), and C runs on between the ticks the others name;
    3. ``observer.finished(system, stop_tick)`` for each observer;
    4. if anything above raised (an FMU error, an observer's, Ctrl-C):
       ``observer.abandoned(system)`` for each observer, then the exception
       propagates.  The caller terminates the FMUs in every case.

    Examples
    --------
    >>> Execution(system, GaussSeidel(system, 0.05, ratios), [recorder]).run(0, 200)  # doctest: +SKIP
    """

    def __init__(self, system, algorithm, observers: Sequence[Observer] = ()):
        self.system = system
        self.algorithm = algorithm
        self.observers = list(observers)
        self.step_time = 0.0  # wall time of the steps and the observers' step_complete calls, once run

    def run(self, first_tick: int, stop_tick: int) -> None:
        system, observers = self.system, self.observers
        try:
            for observer in observers:
                observer.initialized(system, first_tick)
            recorded = next((observer for observer in observers if observer.row_layout() is not None), None)
            # each observer asked once; a list, not a dict: an observer need not be hashable
            watched = [(observer, observer.watches()) for observer in observers if observer is not recorded]
            watching = [observer for observer, watches in watched if watches]
            plan = self.algorithm.plan  # None: an algorithm that is no plan, stepped in Python by its step
            loop = compiled_loop(plan, system, recorded, [watch for _, watches in watched for watch in watches]) \
                if plan is not None else None
            started = time.perf_counter()
            if loop is not None:
                self._stepped(loop.run, [o for o in observers if o is not recorded and o not in watching],
                              first_tick, stop_tick)
            else:
                run = plan.bind(system) if plan is not None else _in_python(self.algorithm.step)
                self._stepped(run, observers, first_tick, stop_tick)
            self.step_time = time.perf_counter() - started
            for observer in observers:
                observer.finished(system, stop_tick)
        except BaseException:
            for observer in observers:
                observer.abandoned(system)
            raise

    def _stepped(self, run, observers, first_tick: int, stop_tick: int) -> None:
        """``run(first, stop)`` steps ticks ``first .. stop - 1``, up to the next tick an observer names."""
        wanted = [[observer, observer.next_call(first_tick)] for observer in observers]
        tick = first_tick
        while tick < stop_tick:
            until = stop_tick
            for _, when in wanted:
                if when is not None and when < until:
                    until = when
            run(tick, until)
            tick = until
            for entry in wanted:
                if entry[1] == tick:
                    entry[0].step_complete(self.system, tick)
                    entry[1] = entry[0].next_call(tick)


def _in_python(step):
    """``run(first, stop)`` of an algorithm's ``step(tick)``."""
    def run(first_tick: int, stop_tick: int) -> None:
        for tick in range(first_tick, stop_tick):
            step(tick)

    return run
