"""Run an SSP in libcosim (Open Simulation Platform), the independent master.

:func:`run_libcosim` loads the ``.ssp`` as it is with ``libcosimpy`` and returns
the same structured array as :func:`cosim.simulation.simulate`: ``time``, then
one ``component.variable`` column per output, in the same order.

What libcosim does, which is what its results are compared against:

* it applies only the components' own ParameterBindings (names relative to the
  component, the first binding of each component by default); it ignores
  system-level bindings, so the project's SSD binds each component's share of
  the default experiment at component level too;
* its fixed-step algorithm steps every component from the same inputs (in a
  thread pool) and then transfers all outputs: a Jacobi scheme, the
  master's ``algorithm="jacobi"``;
* it initializes by iterating the components in initialization mode, as many
  times as there are components, passing outputs on, then leaves
  initialization mode and transfers once more: the same initial values as the
  master's initialization in dependency order;
* it counts time in integer nanoseconds, so the step must be a whole number of
  nanoseconds; it passes ``fmi2DoStep`` the point ``t_k = (k * h_ns) / 1e9``
  and the step ``t_(k+1) - t_k``, which differ in the last bit from the
  master's ``k * h`` and ``h``.  That is the whole difference: the master's
  Jacobi on libcosim's clock gives the same bytes (a test), and on its own
  clock it agrees to round-off (7e-19 rad on the attitude after 20 s,
  2e-15 rad after 500 s).

Its observers keep each type exactly in a different place: the time-series
observer holds Reals and Integers at full precision but no Booleans; the file
observer writes every variable, Booleans and Integers exactly but Reals with
six digits.  Reals come from the first, Booleans and Integers from the second.
"""
from __future__ import annotations

import csv
import ctypes
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np
from fmpy import read_model_description

from cosim import ssp
from cosim.errors import CosimError
from cosim.system import stepping_order

NANOSECONDS = 1_000_000_000
_DTYPE = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


def output_columns(structure: ssp.SystemStructure) -> List[Tuple[str, str, str]]:
    """(component, variable, type) of every output, in the column order of :mod:`cosim.recorder`."""
    columns = []
    for name in stepping_order(structure):
        description = read_model_description(str(structure.folder / structure.components[name].source))
        outputs = [v for v in description.modelVariables if v.causality == "output"]
        kinds = list(dict.fromkeys(v.type for v in outputs))  # the recorder groups by type, first seen first
        columns += [(name, v.name, v.type) for kind in kinds for v in outputs if v.type == kind]
    return columns


def _nanoseconds(seconds: float, what: str) -> int:
    ticks = round(seconds * NANOSECONDS)
    if ticks <= 0 or abs(ticks - seconds * NANOSECONDS) > 1e-6:
        raise CosimError(f"libcosim: {what} {seconds!r} s is not a positive whole number of nanoseconds")
    return ticks


def _real_samples(libcosimc, observer, slave: int, reference: int, count: int) -> np.ndarray:
    values = (ctypes.c_double * count)()
    steps = (ctypes.c_int64 * count)()
    times = (ctypes.c_int64 * count)()
    function = libcosimc.cosim_observer_slave_get_real_samples
    function.restype = ctypes.c_int64
    received = function(observer, ctypes.c_int(slave), ctypes.c_uint32(reference), ctypes.c_int64(0),
                        ctypes.c_size_t(count), values, steps, times)
    if received != count or list(steps) != list(range(count)):
        raise CosimError(f"libcosim: the time-series observer returned {received} of {count} samples")
    return np.ctypeslib.as_array(values).copy()


def _file_samples(folder: Path, component: str) -> Dict[str, list]:
    files = sorted(folder.glob(f"{component}_*.csv"))
    if len(files) != 1:
        raise CosimError(f"libcosim: expected one file-observer CSV of '{component}', found {len(files)}")
    with open(files[0], newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {name: [row[name] for row in rows] for name in rows[0]}


def run_libcosim(ssp_path, stop_time: Optional[float] = None, step_size: Optional[float] = None,
                 parts: Optional[Dict[str, float]] = None) -> np.ndarray:
    """Run the SSP in libcosim and record every output at every communication point.

    Parameters
    ----------
    ssp_path : path of the ``.ssp``, loaded by libcosim as it is
    stop_time, step_size : default to the SSD's DefaultExperiment and its
        fixed-step annotation; the step is passed to libcosim in nanoseconds
    parts : dict, optional
        Filled with the seconds of ``load_init`` (from the call to the first
        step) and ``step`` (libcosim's stepping of the whole run, its
        observers recording); the rest of the call follows them.

    Returns
    -------
    numpy.ndarray
        Structured, ``time`` first, then ``component.variable`` for every
        output, in the order of :func:`cosim.simulation.simulate`.
    """
    from libcosimpy._internal import get_last_error_message, libcosimc
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    started = time.perf_counter()
    structure = ssp.load(ssp_path)
    try:
        step = step_size if step_size is not None else structure.step_size
        stop = stop_time if stop_time is not None else structure.stop_time
        if step is None or stop is None:
            raise CosimError(f"{Path(ssp_path).name}: give a step and a stop time (the SSD has none)")
        step_ns = _nanoseconds(step, "step")
        start_tick, steps = round(structure.start_time / step), round((stop - structure.start_time) / step)
        if steps < 1 or abs(steps * step - (stop - structure.start_time)) > 1e-9 * max(step, stop):
            raise CosimError(f"libcosim: stop time {stop!r} s is not a whole number of steps of {step!r} s")
        columns = output_columns(structure)
    finally:
        structure.close()

    log_output_level(CosimLogLevel.WARNING)  # libcosim logs every FMI call by default
    try:
        execution = CosimExecution.from_ssp_file(str(ssp_path), step_size=step_ns)
    except AssertionError:
        message = " ".join(get_last_error_message().split())
        raise CosimError(f"libcosim: cannot load {Path(ssp_path).name} ({message})") from None
    series = CosimObserver.create_time_series(buffer_size=steps + 1)  # the default keeps 10000 samples
    with tempfile.TemporaryDirectory(prefix="cosim_libcosim_") as folder:
        files = CosimObserver.create_to_dir(folder)
        try:
            slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
            references = {name: {v.name.decode(): v.reference for v in execution.slave_variables(index)}
                          for name, index in slaves.items()}
            execution.add_observer(series)
            execution.add_observer(files)
            for component, variable, kind in columns:
                if kind == "Real" and not series.start_time_series(
                        slaves[component], references[component][variable], CosimVariableType.REAL):
                    raise CosimError(f"libcosim: cannot observe {component}.{variable}")
            stepping = time.perf_counter()
            if not execution.step(steps):
                raise CosimError(f"libcosim: the run failed ({' '.join(get_last_error_message().split())})")
            if parts is not None:
                parts.update(load_init=stepping - started, step=time.perf_counter() - stepping)
            data = np.empty(steps + 1, dtype=[("time", np.float64)] + [(f"{c}.{v}", _DTYPE[k])
                                                                        for c, v, k in columns])
            data["time"] = (start_tick + np.arange(steps + 1)) * step  # as the master counts time
            pointer = series._CosimObserver__ptr  # libcosimpy drops the samples of step 0: read them directly
            for component, variable, kind in columns:
                if kind == "Real":
                    data[f"{component}.{variable}"] = _real_samples(libcosimc(), pointer, slaves[component],
                                                                    references[component][variable], steps + 1)
        finally:
            # now, not whenever Python collects them: the FMUs must be freed while the interpreter is whole,
            # and the file observer writes its last rows when it is destroyed
            _destroy(execution, "_CosimExecution__ptr")
            _destroy(files, "_CosimObserver__ptr")
            _destroy(series, "_CosimObserver__ptr")
        written = {component: _file_samples(Path(folder), component) for component in slaves}
    for component, variable, kind in columns:
        if kind != "Real":
            data[f"{component}.{variable}"] = [int(text) for text in written[component][variable]]
    return data


def _destroy(wrapper, pointer_attribute: str) -> None:
    """Release a libcosimpy object's C object once (its ``__del__`` would release it again)."""
    if getattr(wrapper, pointer_attribute) is not None:
        wrapper.__del__()
        setattr(wrapper, pointer_attribute, None)
