"""Resuming a run from a checkpoint: what it holds checked against the run, the slaves and the recorder restored."""
from __future__ import annotations

from typing import Dict

from .checkpoint import Checkpoint
from .errors import CosimError
from .recorder import Recorder
from .system import System, restore

__all__ = ["resume"]


def _parameters(system: System) -> Dict[str, Dict[str, object]]:
    return {name: {variable: slave.get_value(variable) for variable, description in slave.variables.items()
                   if description.causality == "parameter"} for name, slave in system.slaves.items()}


def resume(system: System, recorder: Recorder, saved: Checkpoint, path, start_tick: int, stop_tick: int) -> int:
    """Put the slaves and the recorder back where the checkpoint left them; return its tick.

    Before anything is resumed: the components, the tick, the rows' ticks and
    shapes, and the parameters the restored FMU states hold, which must be the
    ones this run set (an FMU state carries its parameters; a state from a run
    with another mass would otherwise resume with that mass).
    """
    name = path  # as the user gave it: a base name alone may be any of their checkpoints
    if list(saved.states) != list(system.slaves):
        raise CosimError(f"{name}: the checkpoint holds components {list(saved.states)}, "
                         f"the system has {list(system.slaves)}")
    if saved.tick > stop_tick:
        raise CosimError(f"{name}: the checkpoint is at t = {saved.tick * recorder.base_step:g} s, after this run's "
                         f"stop time {stop_tick * recorder.base_step:g} s; give a stop time from there on")
    if saved.tick < start_tick:
        raise CosimError(f"{name}: tick {saved.tick} is outside the run's ticks {start_tick}..{stop_tick}")
    try:
        recorder.restore_rows(saved.rows, saved.tick)
    except CosimError as error:
        raise CosimError(f"{name}: {error}") from None
    expected = _parameters(system)
    restore(system, saved.states)
    for component, values in _parameters(system).items():
        for variable, value in values.items():
            if value != expected[component][variable]:
                raise CosimError(f"{name}: the FMU state of {component} holds {variable} = {value!r}, "
                                 f"this run has {expected[component][variable]!r}")
    for slave in system.slaves.values():
        slave.time = saved.tick * recorder.base_step
    return saved.tick
