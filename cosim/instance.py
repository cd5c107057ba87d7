"""One FMI 2.0 or FMI 3.0 co-simulation instance, driven through preallocated ctypes arrays.

Each :class:`Slave` keeps its input and output values in ctypes arrays that
live as long as the instance, so a communication step costs one
``fmiXSetXXX``, one ``fmiXDoStep`` and one ``fmiXGetXXX`` per type, with no
allocation.  Connections copy between these arrays directly.  What differs
between the two standards is one :class:`FmiVersion` each (:data:`FMI2`,
:data:`FMI3`): the rest of the master sees the same slave, whose variables
have the master's kinds (:data:`cosim.ssp.KINDS`) whatever the FMU names its types.
"""
from __future__ import annotations

import ctypes
import itertools
import os
import signal
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, NamedTuple, Optional

from fmpy import calloc, free, platform, platform_tuple, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real,
                       fmi2StepFinishedTYPE, fmi2ValueReference)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3Int32
from fmpy.logging import addLoggerProxy

from . import interruption
from .errors import CosimError, FmuError, Interrupted
from .ssp import KINDS

__all__ = ["FMI2", "FMI3", "BoundCall", "FmiVersion", "LogRecord", "Port", "Slave", "STEP_RETURNED_EARLY",
           "STEP_TERMINATED", "fmi_version", "kind", "unit"]

_STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
_WARNING = 1  # fmi2Warning, fmi3Warning: a call that returns more failed
#: what fmi3DoStep's flags make of a step that returned OK, as a status beyond FMI's (the compiled loop's too)
STEP_TERMINATED, STEP_RETURNED_EARLY = 16, 17


#: each FMI 2.0 instance's logger by its componentEnvironment. fmi2CallbackLogger is variadic (the message is a
#: printf format), which ctypes cannot receive; fmpy's native proxy formats it and calls one logger, kept
#: process-wide, so that logger is this module's and hands each message to its instance.  The proxy formats into
#: 2048 bytes: a longer message is cut (this project's native layer writes at most 2048 bytes of one).
_FMI2_LOGGERS: Dict[int, Callable] = {}
_ENVIRONMENTS = itertools.count(1)


def _fmi2_logger(environment, instance, status, category, message):
    log = _FMI2_LOGGERS.get(environment)
    if log is not None:
        log(status, category, message)


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_logger)


#: the ctypes signatures fmpy derives for each FMI function of a class: (argnames, argtypes, restype) by name
_SIGNATURES: Dict[type, Dict[str, tuple]] = {}


class _SignaturesOnce:
    """fmpy's FMU class, its FMI functions' ctypes signatures derived once per process rather than per instance.

    fmpy's ``_loadFunctions`` reads them off its methods' annotations with
    ``inspect.signature`` at each instantiation (5 ms of the 7 a laboratory
    FMU's setup takes); they depend on the class alone.  The first instance of a
    class runs fmpy's own and keeps what it set; the others set the same on
    their library's functions.  The class names start with fmpy's (``FMU2``,
    ``FMU3``): fmpy picks the functions' prefix from its class's name.
    """

    def _loadFunctions(self) -> None:
        known = _SIGNATURES.get(type(self))
        if known is None:
            super()._loadFunctions()
            _SIGNATURES[type(self)] = {name: (function.argnames, function.argtypes, function.restype)
                                       for name, function in self._functions.items()}
            return
        for name, (argnames, argtypes, restype) in known.items():
            function = getattr(self.dll, name)  # AttributeError for a missing function, as fmpy's own
            function.argnames, function.argtypes, function.restype = argnames, argtypes, restype
            self._functions[name] = function


class FMU2CachedSlave(_SignaturesOnce, FMU2Slave):
    """fmpy's :class:`~fmpy.fmi2.FMU2Slave` with :class:`_SignaturesOnce`."""


class FMU3CachedSlave(_SignaturesOnce, FMU3Slave):
    """fmpy's :class:`~fmpy.fmi3.FMU3Slave` with :class:`_SignaturesOnce`."""


def unit(variable) -> Optional[str]:
    """The unit of an fmpy model variable: its own, else its declared type's."""
    return variable.declaredType.unit if variable.unit is None and variable.declaredType else variable.unit


def kind(variable) -> str:
    """The master's kind of an fmpy model variable (``Float64`` is ``Real``...); a type it has no kind for as is."""
    return KINDS.get(variable.type, variable.type)


@dataclass(frozen=True)
class FmiVersion:
    """What the master needs of one FMI version: its fmpy class, names, value types and calls.

    ``types`` maps each of the master's kinds to the standard's type name (as
    in ``fmi3GetFloat64``) and ``ctypes`` to its C type: an ``fmi3Boolean`` is
    one byte, an ``fmi2Boolean`` an int.  ``n_values``: the get and set
    functions take the number of values after the values (FMI 3.0).
    """

    number: int  # 2 or 3
    fmu_class: type
    platform: str  # the binaries' folder
    types: Dict[str, str]
    ctypes: Dict[str, Any]
    n_values: bool
    token: Callable[[Any], str]  # the model description's GUID or instantiation token
    state_functions: tuple  # get, set, free, serialize, deserialize: fmpy's names

    @property
    def prefix(self) -> str:
        return f"fmi{self.number}"


FMI2 = FmiVersion(2, FMU2CachedSlave, platform, {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean",
                                           "String": "String"},
                  {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}, False,
                  lambda description: description.guid,
                  ("getFMUstate", "setFMUstate", "freeFMUstate", "serializeFMUstate", "deSerializeFMUstate"))
FMI3 = FmiVersion(3, FMU3CachedSlave, platform_tuple, {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean",
                                                 "String": "String"},
                  {"Real": fmi3Float64, "Integer": fmi3Int32, "Boolean": fmi3Boolean}, True,
                  lambda description: description.instantiationToken,
                  ("getFMUState", "setFMUState", "freeFMUState", "serializeFMUState", "deserializeFMUState"))
_VERSIONS = {"2.0": FMI2, "3.0": FMI3}


def fmi_version(model_description) -> FmiVersion:
    """The :class:`FmiVersion` of an fmpy model description, or a :class:`CosimError` for FMI 1.0."""
    version = _VERSIONS.get(model_description.fmiVersion)
    if version is None:
        raise CosimError(f"FMI {model_description.fmiVersion} is not supported (the master runs FMI 2.0 and 3.0 "
                         "co-simulation FMUs)")
    return version


@dataclass
class LogRecord:
    component: str
    status: str
    category: str
    message: str


class BoundCall(NamedTuple):
    """One FMI call of a communication step with its leading arguments bound once.

    ``fmiXSetXXX`` / ``fmiXGetXXX`` of one type with (instance, value
    references, count, values), and for FMI 3.0 the number of values after
    them; or ``fmiXDoStep`` with (instance,).
    """

    function: Any  # the FMU's own function, a ctypes function pointer
    arguments: tuple
    name: str  # the FMI function's name


@dataclass(frozen=True)
class Port:
    """A variable of a slave that takes part in the co-simulation."""

    name: str
    type: str  # the master's kind (cosim.ssp.KINDS)
    unit: Optional[str]
    index: int  # position in the slave's array of that type and direction


class _Buffers:
    """Value references and values of one direction, one array per kind, of the version's C types."""

    def __init__(self, variables, version: FmiVersion):
        self.ports: Dict[str, Port] = {}
        self.references = {}
        self.values = {}
        by_kind: Dict[str, list] = {}
        for variable in variables:
            by_kind.setdefault(kind(variable), []).append(variable)
        for name, group in by_kind.items():
            if name not in version.ctypes:
                raise CosimError(f"variable '{group[0].name}' has type {group[0].type}, which the master does not "
                                 "connect")
            self.references[name] = (fmi2ValueReference * len(group))(*[v.valueReference for v in group])
            self.values[name] = (version.ctypes[name] * len(group))()
            for index, variable in enumerate(group):
                self.ports[variable.name] = Port(variable.name, name, unit(variable), index)


class Slave:
    """An instantiated FMI 2.0 or 3.0 co-simulation FMU: setup and the calls of one communication step."""

    def __init__(self, name: str, model_description, unzip_directory: str, log: List[LogRecord]):
        self.name = name
        self.model_description = model_description
        self.version = version = fmi_version(model_description)
        self.variables = {v.name: v for v in model_description.modelVariables if v.causality != "independent"}
        self._log = log
        identifier = model_description.coSimulation.modelIdentifier
        directory = os.getcwd()
        try:
            self.fmu = version.fmu_class(guid=version.token(model_description), unzipDirectory=unzip_directory,
                                         modelIdentifier=identifier, instanceName=name)
        except Exception as error:  # fmpy raises plain Exception for a library it cannot load
            os.chdir(directory)  # fmpy changed into the library's folder and did not come back
            reason = str(error).strip().rsplit(": ", 1)[-1]  # dlopen's reason, without the temporary path
            raise CosimError(f"{name}: binaries/{version.platform}/{identifier}{sharedLibraryExtension} cannot be "
                             f"loaded as a shared library ({reason})") from None
        self.inputs = _Buffers([v for v in self.variables.values() if v.causality == "input"], version)
        self.outputs = _Buffers([v for v in self.variables.values() if v.causality == "output"], version)
        self.time = 0.0
        self.failed = False
        self.finished = False  # terminated after a run, not yet reset
        if version is FMI2:
            # the callbacks must outlive the instance: ctypes does not keep them alive
            self._environment = next(_ENVIRONMENTS)
            _FMI2_LOGGERS[self._environment] = self._log_message
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = _FMI2_LOGGER
            addLoggerProxy(ctypes.byref(self._callbacks))  # the logger the FMU calls formats its arguments
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks.stepFinished = fmi2StepFinishedTYPE()
            self._callbacks.componentEnvironment = self._environment
            try:
                self._call("instantiate", self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
            except BaseException:  # no instance to free: its logger goes now (the error has read its messages)
                _FMI2_LOGGERS.pop(self._environment, None)
                raise
        else:  # fmpy keeps the callback alive on the FMU object; no event mode, no early return
            self._call("instantiate", self.fmu.instantiate, loggingOn=True,
                       logMessage=lambda environment, status, category, message: self._log_message(
                           status, category, message))
        self._bind_step_calls()

    def _log_message(self, status, category, message):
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

    def _accessor(self, direction: str, variable):
        """fmpy's ``setReal``/``getFloat64``... of a variable's type."""
        return getattr(self.fmu, direction + self.version.types.get(kind(variable), variable.type))

    def set_start_value(self, name: str, value) -> None:
        variable = self.variables[name]
        self._call(f"setting {name} = {value!r}", self._accessor("set", variable), [variable.valueReference], [value])

    def initialize(self, start_time: float, stop_time: Optional[float]) -> None:
        self.time = start_time
        if self.version is FMI2:
            self._call("setupExperiment", self.fmu.setupExperiment, startTime=start_time, stopTime=stop_time)
            self._call("enterInitializationMode", self.fmu.enterInitializationMode)
        else:
            self._call("enterInitializationMode", self.fmu.enterInitializationMode, startTime=start_time,
                       stopTime=stop_time)
        self.set_inputs()
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)
        self.get_outputs()

    def get_value(self, name: str):
        variable = self.variables[name]
        return self._call(f"getting {name}", self._accessor("get", variable), [variable.valueReference])[0]

    # one communication step: the raw ctypes functions with their arguments bound once, so a
    # step costs the FMI calls themselves and no fmpy wrapper (about a quarter of a step's time);
    # set_calls, do_step_call and get_calls are also what the compiled loop calls

    def _bind_step_calls(self) -> None:
        dll, component, version = self.fmu.dll, self.fmu.component, self.version

        def bound(direction: str, buffers: _Buffers) -> tuple:
            calls = []
            for name, refs in buffers.references.items():
                function = f"{version.prefix}{direction}{version.types[name]}"
                arguments = (component, refs, len(refs), buffers.values[name]) + ((len(refs),) if version.n_values
                                                                                 else ())
                calls.append(BoundCall(getattr(dll, function), arguments, function))
            return tuple(calls)

        self.set_calls = bound("Set", self.inputs)
        self.get_calls = bound("Get", self.outputs)
        function = f"{version.prefix}DoStep"
        self.do_step_call = BoundCall(getattr(dll, function), (component,), function)
        # where fmi3DoStep writes eventHandlingNeeded, terminateSimulation, earlyReturn and lastSuccessfulTime
        self._flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean()]
        self._last_time = fmi3Float64()
        self.step_results = (*(ctypes.byref(flag) for flag in self._flags), ctypes.byref(self._last_time))

    def raise_step_failure(self, function: str, status: int):
        """Raise the :class:`FmuError` of the step call ``function`` (``fmi2DoStep``...) that returned ``status``.

        ``status`` is an FMI status, or :data:`STEP_TERMINATED` /
        :data:`STEP_RETURNED_EARLY` for an ``fmi3DoStep`` that returned OK
        with ``terminateSimulation`` or ``earlyReturn`` set (the master asked
        for no early return and runs to its stop time).  Marks the instance
        failed; a call interrupted by a signal raises :class:`Interrupted`
        instead.  The compiled loop's failures come here too.
        """
        self.failed = True
        self._raise_if_interrupted()
        what = "doStep" if function.endswith("DoStep") else function
        if status in (STEP_TERMINATED, STEP_RETURNED_EARLY):
            flag = "terminateSimulation" if status == STEP_TERMINATED else "earlyReturn"
            raise FmuError(f"{self.name}: doStep set {flag} at t = {self.time!r} s{self._last_error()} (the master "
                           "steps to the stop time)", self.name, function, self.time, flag, self._model_message())
        label = _STATUS[status].lower() if 0 <= status < 6 else str(status)
        raise FmuError(f"{self.name}: {what} failed at t = {self.time!r} s{self._last_error()} "
                       f"({what} returned {label})", self.name, function, self.time, label, self._model_message())

    def set_inputs(self) -> None:
        for function, arguments, name in self.set_calls:
            status = function(*arguments)
            if status > _WARNING:
                self.raise_step_failure(name, status)

    def do_step(self, time: float, step_size: float) -> None:
        self.time = time
        if self.version is FMI2:
            status = self.do_step_call.function(self.fmu.component, time, step_size, True)
        else:
            status = self.do_step_call.function(self.fmu.component, time, step_size, True, *self.step_results)
            if status <= _WARNING and (self._flags[1].value or self._flags[2].value):
                status = STEP_TERMINATED if self._flags[1].value else STEP_RETURNED_EARLY
        if status > _WARNING:
            self.raise_step_failure(self.do_step_call.name, status)

    def get_outputs(self) -> None:
        for function, arguments, name in self.get_calls:
            status = function(*arguments)
            if status > _WARNING:
                self.raise_step_failure(name, status)

    # state

    def get_state(self) -> bytes:
        get, _, free_state, serialize, _ = (getattr(self.fmu, name) for name in self.version.state_functions)
        state = self._call("getFMUstate", get)
        try:
            return bytes(self._call("serializeFMUstate", serialize, state))
        finally:
            free_state(state)

    def set_state(self, serialized: bytes) -> None:
        _, set_state, free_state, _, deserialize = (getattr(self.fmu, name) for name in self.version.state_functions)
        state = self._call("deSerializeFMUstate", deserialize, serialized)
        try:
            self._call("setFMUstate", set_state, state)
        finally:
            free_state(state)
        self.get_outputs()

    def reset(self) -> None:
        """Back to a fresh instance (fmiXReset): the FMU's start values, the master's arrays zeroed as new ones are."""
        self._call("reset", self.fmu.reset)
        for buffers in (self.inputs, self.outputs):
            for values in buffers.values.values():
                ctypes.memset(values, 0, ctypes.sizeof(values))
        self.time = 0.0
        self.failed = self.finished = False

    def finish(self) -> None:
        """fmiXTerminate after a run; the instance may then be reset or freed."""
        if not self.failed:
            self._call("terminate", self.fmu.terminate)
        self.finished = True

    def terminate(self) -> None:
        # FMI 2.0 and 3.0: after an error the instance may still be terminated and freed; after
        # a fatal error only freed. The library stays loaded: the system's extraction folder owns it.
        try:
            if not (self.failed or self.finished):
                self.fmu.terminate()
        finally:
            self.free()

    def free(self) -> None:
        getattr(self.fmu, f"{self.version.prefix}FreeInstance")(self.fmu.component)
        if self.version is FMI2:
            _FMI2_LOGGERS.pop(self._environment, None)
