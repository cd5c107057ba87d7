"""One FMI 2.0 co-simulation instance, driven through preallocated ctypes arrays.

Each :class:`Slave` keeps its input and output values in ctypes arrays that
live as long as the instance, so a communication step costs one
``fmi2SetXXX``, one ``fmi2DoStep`` and one ``fmi2GetXXX`` per type, with no
allocation.  Connections copy between these arrays directly.
"""
from __future__ import annotations

import ctypes
import os
import signal
from dataclasses import dataclass
from typing import Dict, List, Optional

from fmpy import calloc, free, platform, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real,
                       fmi2StepFinishedTYPE, fmi2True, fmi2ValueReference, fmi2Warning)

from . import interruption
from .errors import CosimError, FmuError, Interrupted

_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
_STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


@dataclass
class LogRecord:
    component: str
    status: str
    category: str
    message: str


@dataclass(frozen=True)
class Port:
    """A variable of a slave that takes part in the co-simulation."""

    name: str
    type: str
    unit: Optional[str]
    index: int  # position in the slave's array of that type and direction


class _Buffers:
    """Value references and values of one direction, one array per type."""

    def __init__(self, variables):
        self.ports: Dict[str, Port] = {}
        self.references = {}
        self.values = {}
        by_type: Dict[str, list] = {}
        for variable in variables:
            by_type.setdefault(variable.type, []).append(variable)
        for kind, group in by_type.items():
            if kind not in _CTYPE:
                raise CosimError(f"variable '{group[0].name}' has type {kind}, which the master does not connect")
            self.references[kind] = (fmi2ValueReference * len(group))(*[v.valueReference for v in group])
            self.values[kind] = (_CTYPE[kind] * len(group))()
            for index, variable in enumerate(group):
                unit = variable.declaredType.unit if variable.unit is None and variable.declaredType else variable.unit
                self.ports[variable.name] = Port(variable.name, kind, unit, index)


class Slave:
    """An instantiated FMU: setup and the calls of one communication step."""

    def __init__(self, name: str, model_description, unzip_directory: str, log: List[LogRecord]):
        self.name = name
        self.model_description = model_description
        self.variables = {v.name: v for v in model_description.modelVariables}
        self._log = log
        identifier = model_description.coSimulation.modelIdentifier
        directory = os.getcwd()
        try:
            self.fmu = FMU2Slave(guid=model_description.guid, unzipDirectory=unzip_directory,
                                 modelIdentifier=identifier, instanceName=name)
        except Exception as error:  # fmpy raises plain Exception for a library it cannot load
            os.chdir(directory)  # fmpy changed into the library's folder and did not come back
            reason = str(error).strip().rsplit(": ", 1)[-1]  # dlopen's reason, without the temporary path
            raise CosimError(f"{name}: binaries/{platform}/{identifier}{sharedLibraryExtension} cannot be loaded "
                             f"as a shared library ({reason})") from None
        self.inputs = _Buffers([v for v in model_description.modelVariables if v.causality == "input"])
        self.outputs = _Buffers([v for v in model_description.modelVariables if v.causality == "output"])
        self.time = 0.0
        self.failed = False
        self.finished = False  # terminated after a run, not yet reset
        # the callbacks must outlive the instance: ctypes does not keep them alive
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log_message)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks.stepFinished = fmi2StepFinishedTYPE()
        self._callbacks.componentEnvironment = None
        self._call("instantiate", self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
        self._bind_step_calls()

    def _log_message(self, environment, instance_name, status, category, message):
        self._log.append(LogRecord(self.name, _STATUS[status] if 0 <= status < 6 else str(status),
                                   (category or b"").decode("utf-8", "replace"),
                                   (message or b"").decode("utf-8", "replace")))

    def _call(self, what: str, function, *args, **kwargs):
        try:
            return function(*args, **kwargs)
        except FMICallException as error:
            self.failed = True
            self._raise_if_interrupted()
            status = _STATUS[error.status].lower() if 0 <= error.status < 6 else str(error.status)
            raise FmuError(f"{self.name}: {what} failed at t = {self.time!r} s{self._last_error()} ({error})",
                           self.name, error.function, self.time, status,
                           self._model_message()) from None
        except Exception as error:  # fmpy raises plain Exception when instantiation fails
            self._raise_if_interrupted()
            raise FmuError(f"{self.name}: {what} failed{self._last_error()} ({error})", self.name, what, None,
                           "exception", self._model_message()) from None

    def _raise_if_interrupted(self) -> None:
        """A call that failed because Ctrl-C or SIGTERM arrived during it is an interruption, not a failure.

        Either the signal was deferred (:mod:`cosim.interruption`) or it raised
        KeyboardInterrupt inside the FMU's Python, which this project's native
        layer logs as an error of the category ``logInterrupted``.
        """
        number = interruption.pending()
        errors = [r for r in self._log if r.component == self.name and r.status == "ERROR"]
        if number is None and errors and errors[-1].category == "logInterrupted":
            number = signal.SIGINT
        if number is not None:
            raise Interrupted(number) from None

    def _model_message(self) -> str:
        # the model's own message (ERROR) says more than a generic FATAL that follows it
        mine = [r for r in self._log if r.component == self.name]
        for status in ("ERROR", "FATAL"):
            for record in reversed(mine):
                if record.status == status and record.message.strip():
                    return record.message.strip().splitlines()[-1]
        return ""

    def _last_error(self) -> str:
        message = self._model_message()
        return ": " + message if message else ""

    # setup

    def set_start_value(self, name: str, value) -> None:
        variable = self.variables[name]
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                  "String": self.fmu.setString}[variable.type]
        self._call(f"setting {name} = {value!r}", setter, [variable.valueReference], [value])

    def initialize(self, start_time: float, stop_time: Optional[float]) -> None:
        self.time = start_time
        self._call("setupExperiment", self.fmu.setupExperiment, startTime=start_time, stopTime=stop_time)
        self._call("enterInitializationMode", self.fmu.enterInitializationMode)
        self.set_inputs()
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)
        self.get_outputs()

    def get_value(self, name: str):
        variable = self.variables[name]
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean,
                  "String": self.fmu.getString}[variable.type]
        return self._call(f"getting {name}", getter, [variable.valueReference])[0]

    # one communication step: the raw ctypes functions with their arguments bound once, so a
    # step costs the FMI calls themselves and no fmpy wrapper (about a quarter of a step's time);
    # set_calls and get_calls, (function, arguments, name), are also what the compiled loop calls

    def _bind_step_calls(self) -> None:
        dll, component = self.fmu.dll, self.fmu.component
        self.set_calls = [(getattr(dll, f"fmi2Set{kind}"), (component, refs, len(refs), self.inputs.values[kind]),
                            f"fmi2Set{kind}") for kind, refs in self.inputs.references.items()]
        self.get_calls = [(getattr(dll, f"fmi2Get{kind}"), (component, refs, len(refs), self.outputs.values[kind]),
                            f"fmi2Get{kind}") for kind, refs in self.outputs.references.items()]
        self._do_step = dll.fmi2DoStep

    def _failed_call(self, what: str, status: int):
        """Raise the error of a step call that returned ``status`` (the compiled loop's failures too)."""
        self.failed = True
        self._raise_if_interrupted()
        label = _STATUS[status].lower() if 0 <= status < 6 else str(status)
        raise FmuError(f"{self.name}: {what} failed at t = {self.time!r} s{self._last_error()} "
                        f"({what} returned {label})", self.name, what if what.startswith("fmi2") else "fmi2DoStep",
                        self.time, label, self._model_message())

    def set_inputs(self) -> None:
        for function, arguments, what in self.set_calls:
            status = function(*arguments)
            if status > fmi2Warning:
                self._failed_call(what, status)

    def do_step(self, time: float, step_size: float) -> None:
        self.time = time
        status = self._do_step(self.fmu.component, time, step_size, fmi2True)
        if status > fmi2Warning:
            self._failed_call("doStep", status)

    def get_outputs(self) -> None:
        for function, arguments, what in self.get_calls:
            status = function(*arguments)
            if status > fmi2Warning:
                self._failed_call(what, status)

    # state

    def get_state(self) -> bytes:
        state = self._call("getFMUstate", self.fmu.getFMUstate)
        try:
            return bytes(self._call("serializeFMUstate", self.fmu.serializeFMUstate, state))
        finally:
            self.fmu.freeFMUstate(state)

    def set_state(self, serialized: bytes) -> None:
        state = self._call("deSerializeFMUstate", self.fmu.deSerializeFMUstate, serialized)
        try:
            self._call("setFMUstate", self.fmu.setFMUstate, state)
        finally:
            self.fmu.freeFMUstate(state)
        self.get_outputs()

    def reset(self) -> None:
        """Back to a fresh instance (fmi2Reset): the FMU's start values, the master's arrays zeroed as new ones are."""
        self._call("reset", self.fmu.reset)
        for buffers in (self.inputs, self.outputs):
            for values in buffers.values.values():
                ctypes.memset(values, 0, ctypes.sizeof(values))
        self.time = 0.0
        self.failed = self.finished = False

    def finish(self) -> None:
        """fmi2Terminate after a run; the instance may then be reset or freed."""
        if not self.failed:
            self._call("terminate", self.fmu.terminate)
        self.finished = True

    def terminate(self) -> None:
        # FMI 2.0: after an error the instance may still be terminated and freed; after
        # fmi2Fatal only freed. The library stays loaded: the system's extraction folder owns it.
        try:
            if not (self.failed or self.finished):
                self.fmu.terminate()
        finally:
            self.free()

    def free(self) -> None:
        self.fmu.fmi2FreeInstance(self.fmu.component)

