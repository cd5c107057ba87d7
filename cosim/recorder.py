"""The Recorder observer: every output of every component at every communication point.

It only reads: it copies the slaves' output arrays into preallocated NumPy
blocks and returns a structured array whose first column is ``time`` and
whose other columns are named ``component.variable``.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import List

import numpy as np

from .system import System

_DTYPE = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}


class Recorder:
    """Record the outputs of ``system`` on ticks ``0..n_ticks``."""

    def __init__(self, system: System, n_ticks: int, base_step: float):
        self.base_step = base_step
        self._rows = 0
        self._columns: List[tuple] = []  # (column name, dtype, block, column index)
        self._sources = []  # (numpy view of a slave's output array, block)
        for name, slave in system.slaves.items():
            for kind, values in slave.outputs.values.items():
                view = np.ctypeslib.as_array(values)
                block = np.empty((n_ticks + 1, len(view)), dtype=view.dtype)
                self._sources.append((view, block))
                ports = sorted((p for p in slave.outputs.ports.values() if p.type == kind), key=lambda p: p.index)
                for port in ports:
                    dtype = np.bool_ if kind == "Boolean" else _DTYPE[kind]
                    self._columns.append((f"{name}.{port.name}", dtype, block, port.index))
        self._ticks = np.empty(n_ticks + 1, dtype=np.int64)

    def sample(self, tick: int) -> None:
        row = self._rows
        self._ticks[row] = tick
        for view, block in self._sources:
            block[row] = view
        self._rows += 1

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


def write_csv(result: np.ndarray, path) -> Path:
    """Write a structured result as CSV, atomically (a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    names = result.dtype.names
    formats = ["%.17g" if result.dtype[name].kind == "f" else "%d" for name in names]
    np.savetxt(temporary, _as_columns(result), delimiter=",", header=",".join(names), comments="", fmt=formats)
    temporary.replace(path)
    return path


def _as_columns(result: np.ndarray) -> np.ndarray:
    table = np.empty((len(result), len(result.dtype.names)), dtype=object)
    for j, name in enumerate(result.dtype.names):
        table[:, j] = result[name].astype(np.int64) if result.dtype[name].kind in "bi" else result[name]
    return table


def read_csv(path) -> np.ndarray:
    """Read a CSV written by :func:`write_csv` back into a structured array."""
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="", dtype=None, encoding="utf-8")
