"""The Recorder observer: every output of every component at every communication point.

It only reads: it copies the slaves' output arrays into preallocated NumPy
blocks and returns a structured array whose first column is ``time`` and
whose other columns are named ``component.variable``.  It can also stream
each row to a CSV as it is recorded (``NAME.partial`` while the run goes on,
renamed to ``NAME`` when it ends), so that a killed run leaves every completed
step on disk, with each column's unit in ``NAME.units.csv`` beside it (the CSV's
own header stays one line of names, as fmpy's ``read_csv`` and NumPy read it).
The units go to ``NAME.units.csv.partial`` beside the ``.partial`` and are renamed
with it: a failed run leaves the previous pair as it was, never the new units
beside the old CSV.
"""
from __future__ import annotations

import csv
import io

from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from .errors import CosimError, CosimOSError
from .observers import Observer, RowLayout
from .system import System

__all__ = ["UNITS_HEADER", "Recorder", "partial_path", "read_csv", "units_path"]

_DTYPE = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}

#: The header of a results CSV's units file (:func:`units_path`): one row per column of the CSV, in its order;
#: a value ``x`` of the CSV shows as ``display_factor * x + display_offset`` in ``display_unit``.
UNITS_HEADER = ("column", "unit", "display_unit", "display_factor", "display_offset")


class Recorder(Observer):
    """Record the outputs of ``system`` on ticks ``start_tick .. start_tick + n_ticks``; an observer of the loop.

    ``columns`` (``component.variable`` names, default all) and ``every``
    (record every k-th tick from the start, and the last one) choose what is
    kept: only that is stored, streamed and returned.  ``written`` is the CSV
    the run streamed to, once the run has finished.
    """

    def __init__(self, system: System, n_ticks: int, base_step: float, columns: Optional[Sequence[str]] = None,
                 every: int = 1, start_tick: int = 0):
        self.base_step = base_step
        self.written: Optional[Path] = None
        self.every, self.start_tick, self.stop_tick = every, start_tick, start_tick + n_ticks
        self._rows = 0
        self._columns: List[tuple] = []  # (column name, dtype, block, column index)
        self._sources = []  # (numpy view of a slave's output array, block): the whole array, every row
        self._picks = []  # (view, block, indices): the chosen part of an array
        self._units = [("s", "", "", "")]  # per column: unit, display unit, its factor and offset (FMI 2.0)
        rows = n_ticks // every + 1 + (n_ticks % every != 0)
        chosen = None if columns is None else set(columns)
        for name, slave in system.slaves.items():
            for kind, values in slave.outputs.values.items():
                view = np.ctypeslib.as_array(values)
                ports = sorted((p for p in slave.outputs.ports.values() if p.type == kind), key=lambda p: p.index)
                ports = [p for p in ports if chosen is None or f"{name}.{p.name}" in chosen]
                if not ports:
                    continue
                block = np.empty((rows, len(ports)), dtype=view.dtype)
                if len(ports) == len(view):
                    self._sources.append((view, block))
                else:
                    self._picks.append((view, block, np.array([p.index for p in ports])))
                for column, port in enumerate(ports):
                    dtype = np.bool_ if kind == "Boolean" else _DTYPE[kind]
                    self._columns.append((f"{name}.{port.name}", dtype, block, column))
                    self._units.append(_unit_row(slave, port))
        self._blocks = [block for _, block in self._sources] + [block for _, block, _ in self._picks]
        self._ticks = np.empty(rows, dtype=np.int64)
        self._stream = None
        self._stream_path: Optional[Path] = None
        # a Real as repr writes it: the shortest decimal that reads back to the same double (stepping.c's too)
        self._row_format = ",".join(["%r"] + ["%d" if dtype != np.float64 else "%r"
                                              for _, dtype, _, _ in self._columns]) + "\n"
        self._row_cells = [(block, index, dtype == np.bool_) for _, dtype, block, index in self._columns]

    @property
    def complete(self) -> bool:
        """Every output at every tick is recorded (the default)."""
        return not self._picks and self.every == 1

    def due(self, tick: int) -> bool:
        """Whether ``tick`` is one the recorder keeps."""
        return (tick - self.start_tick) % self.every == 0 or tick == self.stop_tick

    def expected_ticks(self, last: int) -> np.ndarray:
        """The ticks a run records from its start up to ``last``."""
        ticks = np.arange(self.start_tick, last + 1, self.every, dtype=np.int64)
        return ticks if ticks[-1] == last or last != self.stop_tick else np.append(ticks, last)

    # the observer interface

    def initialized(self, system, tick: int) -> None:
        if self.due(tick) and not (self._rows and self._ticks[self._rows - 1] == tick):  # a resumed run has it
            self.sample(tick)

    def step_complete(self, system, tick: int) -> None:
        if self.every == 1 or self.due(tick):
            self.sample(tick)

    def next_call(self, tick: int) -> int:
        """The next tick it keeps."""
        following = tick + self.every - (tick - self.start_tick) % self.every
        return min(following, self.stop_tick) if tick < self.stop_tick else following

    def finished(self, system, tick: int) -> None:
        self.written = self.finish()

    def abandoned(self, system) -> None:
        self.abandon()

    # the compiled loop (cosim.compiled) records and streams rows itself, into the same arrays and file

    def row_layout(self) -> Optional[RowLayout]:
        """What the compiled loop copies into the rows at the ticks the recorder keeps (:meth:`due`)."""
        # a whole output array in one copy, a chosen value of one in a copy of its own
        sources = [(view.ctypes.data, block.ctypes.data, block.strides[0], block.strides[0])
                   for view, block in self._sources]
        sources += [(view.ctypes.data + index * view.itemsize, block.ctypes.data + column * block.itemsize,
                     block.itemsize, block.strides[0])
                    for view, block, indices in self._picks for column, index in enumerate(indices.tolist())]
        kinds = {np.dtype(np.float64): "Real", np.dtype(np.int32): "Integer"}
        columns = [(block, index, "Boolean" if boolean else kinds[block.dtype])
                   for block, index, boolean in self._row_cells]
        return RowLayout(sources, columns, self._ticks, (self.start_tick, self.every, self.stop_tick))

    @property
    def row_count(self) -> int:
        return self._rows

    def extend(self, rows: int) -> None:
        """Count ``rows`` more rows, recorded (and streamed) by the compiled loop."""
        self._rows += rows

    def stream_fileno(self) -> int:
        """The streamed CSV's file descriptor, its buffer flushed, or -1 when the run does not stream."""
        if self._stream is None:
            return -1
        self._stream.flush()
        return self._stream.fileno()

    @property
    def stream_path(self) -> Optional[Path]:
        return self._stream_path

    def sample(self, tick: int) -> None:
        row = self._rows
        self._ticks[row] = tick
        for view, block in self._sources:
            block[row] = view
        for view, block, indices in self._picks:
            block[row] = view[indices]
        self._rows += 1
        if self._stream is not None:
            self._write_row(row)

    # streaming

    def stream_to(self, path) -> Path:
        """Write the rows recorded so far, then every new row, to ``path`` + ``.partial``.

        The file is line-buffered: every completed row reaches the operating
        system before the next step, so it survives the process being killed.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._stream_path = path
        # beside the stream, renamed with it: the previous NAME.csv keeps its own units until this run ends
        with open(partial_path(units_path(path)), "w", encoding="utf-8", newline="\n") as units:
            writer = csv.writer(units, lineterminator="\n")
            writer.writerow(UNITS_HEADER)
            writer.writerows([name, *row] for name, row in zip(self.column_names, self._units))
        self._stream = open(partial_path(path), "w", buffering=1, encoding="utf-8", newline="\n")
        self._stream.write(_header_line(self.column_names))
        for row in range(self._rows):
            self._write_row(row)
        return partial_path(path)

    def _write_row(self, row: int) -> None:
        cells = [float(self._ticks[row]) * self.base_step]  # Python numbers: NumPy's repr names its type
        cells += [bool(block[row, index]) if boolean else block[row, index].item()
                  for block, index, boolean in self._row_cells]
        self._stream.write(self._row_format % tuple(cells))

    def finish(self) -> Optional[Path]:
        """Close the stream and move it and its units to their final names, one atomic rename each (the units
        first: a results file is never left beside another run's units, but for the instant between the two)."""
        if self._stream is None:
            return None
        self._stream.close()
        self._stream = None
        for final in (units_path(self._stream_path), self._stream_path):
            try:
                partial_path(final).replace(final)
            except OSError as error:  # it names the .partial, which was written; what could not be made is final
                raise CosimOSError(error.errno, error.strerror or str(error), final, "writing") from None
        return self._stream_path

    def abandon(self) -> None:
        """Close the stream after a failure, leaving the ``.partial`` file with every completed row (and its units in
        ``NAME.units.csv.partial``); the previous ``NAME.csv`` and ``NAME.units.csv`` stay as they were."""
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    # checkpoints

    def rows(self) -> List[np.ndarray]:
        """The recorded ticks and raw blocks, for a checkpoint."""
        return [self._ticks[:self._rows].copy()] + [block[:self._rows].copy() for block in self._blocks]

    def restore_rows(self, arrays: List[np.ndarray], last: int) -> None:
        """Put back the rows saved by :meth:`rows` at tick ``last``, checking that they are this run's rows.

        Raises
        ------
        CosimError
            When the ticks are not the ones this run records up to ``last`` (in
            order, none missing), or a block has another shape or type.
        """
        expected = 1 + len(self._blocks)
        if len(arrays) != expected:
            raise CosimError(f"checkpoint holds {len(arrays) - 1} result blocks, the system records {expected - 1}")
        ticks, blocks = arrays[0], arrays[1:]
        wanted = self.expected_ticks(last)
        if ticks.dtype != np.int64 or ticks.shape != wanted.shape or not np.array_equal(ticks, wanted):
            raise CosimError(f"checkpoint rows are not ticks {wanted[0]}..{wanted[-1]} in order "
                             f"(found {len(ticks)} ticks {ticks[:3].tolist()}...)")
        rows = len(ticks)
        for block, saved in zip(self._blocks, blocks):
            if saved.shape != (rows, block.shape[1]) or saved.dtype != block.dtype:
                raise CosimError(f"checkpoint result block {saved.shape} {saved.dtype} does not fit the "
                                 f"system's {(rows, block.shape[1])} {block.dtype}")
            block[:rows] = saved
        self._ticks[:rows] = ticks
        self._rows = rows

    @property
    def boolean_columns(self) -> List[str]:
        return [name for name, dtype, _, _ in self._columns if dtype == np.bool_]

    @property
    def column_names(self) -> List[str]:
        return ["time"] + [column[0] for column in self._columns]

    def result(self) -> np.ndarray:
        """The recorded rows as a structured array (``time`` first)."""
        rows = self._rows
        dtype = [("time", np.float64)] + [(name, dtype) for name, dtype, _, _ in self._columns]
        result = np.empty(rows, dtype=dtype)
        result["time"] = self._ticks[:rows] * self.base_step
        for name, dtype, block, index in self._columns:
            result[name] = block[:rows, index].astype(dtype)
        return result


def units_path(path) -> Path:
    """The units of a results CSV, beside it: ``NAME.units.csv`` for ``NAME.csv`` (see :data:`UNITS_HEADER`)."""
    path = Path(path)
    return path.with_name((path.name[:-4] if path.name.endswith(".csv") else path.name) + ".units.csv")


def _unit_row(slave, port) -> tuple:
    """A column's unit, its variable's display unit and that unit's factor and offset, from the modelDescription."""
    if not port.unit:
        return "", "", "", ""
    variable = slave.variables[port.name]
    display = variable.displayUnit or (variable.declaredType.displayUnit if variable.declaredType else None)
    shown = [d for u in slave.model_description.unitDefinitions if u.name == port.unit for d in u.displayUnits
             if d.name == display]
    if not shown:
        return port.unit, "", "", ""
    return port.unit, display, repr(float(shown[0].factor)), repr(float(shown[0].offset))


def partial_path(path) -> Path:
    """Where a results file is streamed while its run goes on."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def read_csv(path) -> np.ndarray:
    """Read a CSV streamed by :meth:`Recorder.stream_to` back into a structured array.

    A last line without its newline (a run killed while writing it) is left out.
    """
    text = Path(path).read_text(encoding="utf-8")
    if not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    lines = text.splitlines()
    names = next(csv.reader(lines[:1]))
    # the header as RFC 4180 quotes it; genfromtxt would rewrite names (blanks to '_'), so it reads placeholders
    lines[0] = ",".join(f"c{index}" for index in range(len(names)))
    data = np.atleast_1d(np.genfromtxt(lines, delimiter=",", names=True, dtype=None, encoding="utf-8"))
    data.dtype.names = names
    return data


def _header_line(names: Sequence[str]) -> str:
    """The CSV header as RFC 4180 writes it: a name holding a comma or a quote is quoted, so any name reads back."""
    line = io.StringIO()
    csv.writer(line, lineterminator="\n").writerow(names)
    return line.getvalue()
