"""Observers of the stepping loop: they read the system at fixed points of a run and never change it.

:class:`cosim.execution.Execution` calls every observer, in the order given,
at three points of a run (and a fourth when it fails):

1. ``initialized(system, tick)`` once, after the FMUs are initialized (or
   restored from a checkpoint), before the first step;
2. ``step_complete(system, tick)`` after each step of the algorithm, with the
   tick the system has reached, or only at the ticks its ``next_call`` names;
3. ``finished(system, tick)`` once after the last step, before the FMUs are
   terminated;
4. ``abandoned(system)`` instead of ``finished`` when a step or an observer
   raised; the exception then propagates.

The recorder (:class:`cosim.recorder.Recorder`) is one; this module has the
others the master uses: checkpoints, events and a progress bar.
"""
from __future__ import annotations

import ctypes
import sys
import time as wallclock
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, List, NamedTuple, Optional, Sequence

import numpy as np

from . import checkpoint as checkpoints

if TYPE_CHECKING:  # the recorder is an observer itself
    from .recorder import Recorder

__all__ = ["Observer", "RowLayout", "Watch", "Checkpointer", "Event", "EventDetector", "ProgressBar", "find_events"]


class RowLayout(NamedTuple):
    """Where a recorder keeps its rows, for the compiled loop (:meth:`Observer.row_layout`)."""

    # (address of a slave's output array or of one of its values, address of its place in row 0 of a block,
    # bytes copied per row, bytes from a row of the block to the next)
    sources: List[tuple]
    columns: List[tuple]  # (block, column index, FMI type), in CSV order after the time
    ticks: np.ndarray  # the tick of each row, int64
    kept: tuple  # (start, every, stop): the ticks recorded are start + k every, and stop


class Watch:
    """One Boolean output followed after every tick: its value and its changes so far (ticks of the first and last).

    ``address`` and ``size`` locate it in its slave's output array (an FMI 2.0
    Boolean is an int, an FMI 3.0 one a byte).  :meth:`follow` updates it in
    Python; the compiled loop updates it in C, the same way (:mod:`cosim.compiled`).
    """

    __slots__ = ("name", "values", "index", "address", "size", "initial", "value", "changes", "first_tick",
                 "last_tick")

    def __init__(self, name: str, values, index: int):
        self.name, self.values, self.index = name, values, index
        self.size = ctypes.sizeof(values._type_)
        self.address = ctypes.addressof(values) + index * self.size
        self.initial = self.value = bool(values[index])
        self.changes = self.first_tick = self.last_tick = 0

    def follow(self, tick: int) -> None:
        """The system has stepped to ``tick``: count a change of the value."""
        value = bool(self.values[self.index])
        if value != self.value:
            if not self.changes:
                self.first_tick = tick
            self.changes, self.last_tick, self.value = self.changes + 1, tick, value


class Observer:
    """The observer interface; every method does nothing unless overridden."""

    def initialized(self, system, tick: int) -> None:
        """The system is initialized at ``tick``; nothing has stepped yet."""

    def step_complete(self, system, tick: int) -> None:
        """The system has stepped to ``tick``."""

    def next_call(self, tick: int) -> Optional[int]:
        """The tick after ``tick`` at which :meth:`step_complete` is to be called next, None for never.

        ``tick + 1`` unless the observer acts only at some ticks, or at none
        (an observer that does nothing after steps says None); the compiled
        loop (:mod:`cosim.compiled`) steps without stopping until the nearest
        such tick of all observers.
        """
        return tick + 1

    def row_layout(self) -> Optional[RowLayout]:
        """The arrays a compiled loop may fill in place of :meth:`step_complete`; None (the default).

        An observer that offers them is a recorder
        (:class:`cosim.recorder.Recorder`): at each tick it keeps, the compiled
        loop copies each source into its block row after row, writes the tick, streams
        the row to ``stream_fileno()`` when it is not -1, and counts the rows
        with ``extend(rows)`` from ``row_count``.
        """
        return None

    def watches(self) -> List[Watch]:
        """The Boolean outputs a compiled loop may follow at every tick in place of :meth:`step_complete`; none.

        Read after :meth:`initialized`.  An observer whose watches a compiled
        loop takes gets no :meth:`step_complete` calls: it reads its
        :class:`Watch` objects, updated in place, when the run ends.  Without
        a compiled loop it is called as any other and follows them itself.
        """
        return []

    def finished(self, system, tick: int) -> None:
        """The run ended normally at ``tick``; the FMUs are not terminated yet."""

    def abandoned(self, system) -> None:
        """The run failed or was interrupted; release what the observer holds."""


class Checkpointer(Observer):
    """Write a checkpoint every ``every`` ticks after ``start_tick``, and at the end.

    A checkpoint holds the FMU states and the recorder's rows, so it reads
    both; :func:`cosim.checkpoint.save` replaces the file atomically.
    """

    def __init__(self, path, configuration: dict, every: int, start_tick: int, stop_tick: int,
                 recorder: "Recorder", state_of: Callable):
        self.path, self.configuration, self.every = path, configuration, every
        self.start_tick, self.stop_tick = start_tick, stop_tick
        self.recorder, self.state_of = recorder, state_of

    def _save(self, system, tick: int) -> None:
        checkpoints.save(self.path, checkpoints.Checkpoint(self.configuration, tick, self.state_of(system),
                                                           self.recorder.rows()))

    def step_complete(self, system, tick: int) -> None:
        if (tick - self.start_tick) % self.every == 0 and tick < self.stop_tick:
            self._save(system, tick)

    def next_call(self, tick: int) -> int:
        return tick + self.every - (tick - self.start_tick) % self.every

    def finished(self, system, tick: int) -> None:
        self._save(system, tick)


@dataclass(frozen=True)
class Event:
    """The changes of one Boolean output over a run."""

    variable: str  # component.variable
    initial: bool
    first_time: float  # of the first change
    changes: int
    last_time: float

    def __str__(self):
        return (f"event: {self.variable} became {str(not self.initial).lower()} at t = {self.first_time:g} s "
                f"({self.changes} change{'s' if self.changes != 1 else ''}, last at t = {self.last_time:g} s)")


def find_events(result: np.ndarray, variables) -> List[Event]:
    """The Boolean outputs among ``variables`` that change during the run, in column order."""
    events = []
    for name in variables:
        values = result[name]
        changed = np.flatnonzero(values[1:] != values[:-1]) + 1
        if len(changed):
            events.append(Event(name, bool(values[0]), float(result["time"][changed[0]]), len(changed),
                                float(result["time"][changed[-1]])))
    return events


class EventDetector(Observer):
    """The changes of the named Boolean outputs over a run.

    From the recorder's rows when it records every output at every tick (the
    default, and a resumed run then reports the events before the checkpoint
    too); otherwise it follows the outputs themselves after every step (its
    :meth:`watches`, in C when the compiled loop runs), so that
    ``--output-variables`` and ``--output-interval`` lose no event (a resumed
    run reports those after its checkpoint).
    """

    def __init__(self, recorder: "Recorder", columns: Sequence[str]):
        self.recorder = recorder
        self.columns = [name for name in recorder.boolean_columns if name in set(columns)]
        self._wanted = list(columns)
        self._live: List[Watch] = []
        self.events: List[Event] = []

    def initialized(self, system, tick: int) -> None:
        if self.recorder.complete:
            return
        for name in self._wanted:
            component, _, variable = name.partition(".")
            slave = system.slaves.get(component)
            port = slave.outputs.ports.get(variable) if slave is not None else None
            if port is not None and port.type == "Boolean":
                self._live.append(Watch(name, slave.outputs.values["Boolean"], port.index))

    def watches(self) -> List[Watch]:
        return self._live

    def next_call(self, tick: int) -> Optional[int]:
        return tick + 1 if self._live else None  # from the recorder's rows when it has them all

    def step_complete(self, system, tick: int) -> None:
        for watch in self._live:
            watch.follow(tick)

    def finished(self, system, tick: int) -> None:
        if self.recorder.complete:
            self.events = find_events(self.recorder.result(), self.columns)
        else:
            step = self.recorder.base_step
            self.events = [Event(watch.name, watch.initial, watch.first_tick * step, watch.changes,
                                 watch.last_tick * step) for watch in self._live if watch.changes]


class ProgressBar(Observer):
    """A progress bar on stderr, shown only when stderr is a terminal and the run lasts long enough.

    It appears after ``delay`` seconds of wall time, so that short runs stay
    silent, and is updated at most ten times a second.
    """

    def __init__(self, start_tick: int, stop_tick: int, delay: float = 2.0, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self.start_tick, self.total = start_tick, stop_tick - start_tick
        self.delay = delay
        self._started = self._shown = 0.0
        self._bar = None

    def initialized(self, system, tick: int) -> None:
        self._started = wallclock.monotonic()

    def next_call(self, tick: int) -> int:
        return tick + 64 - tick % 64

    def step_complete(self, system, tick: int) -> None:
        if not self.enabled or tick % 64:
            return
        now = wallclock.monotonic()
        if now - self._shown < 0.1 or now - self._started < self.delay:
            return
        self._shown = now
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit="step", file=self.stream, desc="tethered-pointing run", leave=False,
                             dynamic_ncols=True)
        self._bar.update(tick - self.start_tick - self._bar.n)

    def _close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def finished(self, system, tick: int) -> None:
        self._close()

    def abandoned(self, system) -> None:
        self._close()
