"""Run an SSP: ``simulate()`` is the master's one entry point.

fmpy's own ``simulate_ssp`` ignores the SSD's ParameterBindings and parameter
sets; this master applies them (SSD bindings, then the chosen ``.ssv``, then
``--set`` overrides), steps the components with a fixed-step algorithm in
integer ticks and records every output.
"""
from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from . import ssp
from .algorithm import ALGORITHMS, step_ratios
from .errors import CosimError
from .recorder import Recorder
from .slaves import LogRecord
from .system import build_system


@dataclass
class SimulationResult:
    """What a run produced: ``data`` has ``time`` first, then ``component.variable`` columns."""

    data: np.ndarray
    parameters: Dict[str, object]
    step_size: float
    algorithm: str
    wall_time: float
    log: List[LogRecord] = field(default_factory=list)


def _ticks(duration: float, step: float, what: str) -> int:
    ticks = round(duration / step)
    if abs(ticks * step - duration) > 1e-9 * max(step, abs(duration)):
        raise CosimError(f"{what} {duration!r} s is not a whole number of communication steps of {step!r} s")
    return ticks


def simulate(ssp_path, parameter_set: Optional[str] = None, overrides: Sequence[str] = (),
             stop_time: Optional[float] = None, step_size: Optional[float] = None,
             algorithm: str = "gauss-seidel", component_steps: Optional[Dict[str, float]] = None,
             ) -> SimulationResult:
    """Co-simulate the system of an SSP archive.

    Parameters
    ----------
    ssp_path : path of the ``.ssp``
    parameter_set : name of an ``.ssv`` in the archive's resources, replacing the
        SSD's system-level parameter binding (the default experiment)
    overrides : ``"component.variable=value"`` strings, applied last
    stop_time, step_size : default to the SSD's DefaultExperiment and its
        fixed-step annotation
    algorithm : ``"gauss-seidel"`` (components in dependency order) or ``"jacobi"``
    component_steps : a component's own step in seconds, a whole multiple of ``step_size``

    Raises
    ------
    CosimError
        For every mistake in the input and every FMU failure, with a one-line message.
    """
    if algorithm not in ALGORITHMS:
        raise CosimError(f"unknown algorithm '{algorithm}' (choose {', '.join(ALGORITHMS)})")
    structure = ssp.load(ssp_path)
    try:
        step = step_size if step_size is not None else structure.step_size
        stop = stop_time if stop_time is not None else structure.stop_time
        if step is None or not step > 0:
            raise CosimError(f"{Path(ssp_path).name}: communication step must be positive, got {step!r}")
        if stop is None or not stop > structure.start_time:
            raise CosimError(f"{Path(ssp_path).name}: stop time must be after the start time, got {stop!r}")
        start_tick = _ticks(structure.start_time, step, "start time")
        stop_tick = _ticks(stop, step, "stop time")
        started = wallclock.perf_counter()
        system = build_system(structure, parameter_set, overrides, structure.start_time, stop)
        try:
            ratios = step_ratios(system, step, component_steps or {})
            stepper = ALGORITHMS[algorithm](system, step, ratios)
            recorder = Recorder(system, stop_tick - start_tick, step)
            recorder.sample(start_tick)
            for tick in range(start_tick, stop_tick):
                stepper.step(tick)
                recorder.sample(tick + 1)
        finally:
            system.terminate()
        return SimulationResult(recorder.result(), system.parameters, step, algorithm,
                                wallclock.perf_counter() - started, system.log)
    finally:
        structure.close()
