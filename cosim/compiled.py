"""The compiled stepping loop (``stepping.c``): compiled with gcc once per source and cached, driven through ctypes.

:func:`compiled_loop` returns a :class:`CompiledLoop` that executes an
algorithm's :class:`cosim.algorithm.StepPlan` over a system of FMU instances
exactly as :meth:`StepPlan.bind <cosim.algorithm.StepPlan.bind>` does in
Python, records the rows of an observer that offers its
:meth:`~cosim.observers.Observer.row_layout` (a :class:`cosim.recorder.Recorder`
of every tick) and follows the Boolean outputs observers offer as
:meth:`~cosim.observers.Observer.watches` (an :class:`cosim.observers.EventDetector`'s)
as their ``step_complete`` does: the same FMI calls in the same order on the same
arrays, the same recorded rows, CSV bytes and events (the tests compare both).  It is
None when no compiler is available, ``COSIM_LOOP=python`` asks for the Python
loop, the library's layout is not the one mirrored here, or a component is no
FMU instance.  The library is cached in
``$XDG_CACHE_HOME/tethered-pointing/master`` (``~/.cache/...``) under a hash
of its source and flags, so a process pays for gcc only the first time.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import tempfile
from ctypes import POINTER, Structure, c_char, c_char_p, c_double, c_int, c_longlong, c_size_t, c_uint, c_void_p
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from .algorithm import Action, StepPlan
from .instance import STEP_RETURNED_EARLY, STEP_TERMINATED, Slave
from .observers import Watch
from .scratch import run_owned

__all__ = ["SOURCE", "CompiledLoop", "compiled_loop", "layout_mismatch", "mirrored_layout", "unavailable_reason"]

SOURCE = Path(__file__).with_name("stepping.c")
COMPILER = "gcc"
FLAGS = ("-std=gnu11", "-O2", "-g0", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")
# ticks per call into C: between calls Python runs, so signals are handled and other threads get the GIL
# even when the FMUs are native code that never gives it up (one call costs about a microsecond)
CHUNK = 1024
_KIND = {"Real": 0, "Integer": 1, "Boolean": 2}
_NOT_FAILED, _WRITE_FAILED = -1, -2


# the mirror of stepping.c's structs, checked against its cosim_layout() when the library is loaded

class _Call(Structure):
    _fields_ = [("function", c_void_p), ("references", POINTER(c_uint)), ("count", c_size_t), ("values", c_void_p)]


class _Copy(Structure):
    _fields_ = [("target", c_void_p), ("source", c_void_p), ("size", c_size_t)]


class _Member(Structure):
    _fields_ = [("component", c_void_p), ("do_step", c_void_p), ("ratio", c_longlong),
                ("set_count", c_size_t), ("sets", POINTER(_Call)), ("get_count", c_size_t), ("gets", POINTER(_Call)),
                ("copy_count", c_size_t), ("copies", POINTER(_Copy)), ("time", c_double), ("due", c_int),
                ("version", c_int)]


class _Operation(Structure):
    _fields_ = [("action", c_int), ("member", c_size_t)]


class _Record(Structure):
    _fields_ = [("source", c_void_p), ("block", c_void_p), ("size", c_size_t), ("stride", c_size_t)]


class _Watch(Structure):
    _fields_ = [("source", c_void_p), ("size", c_size_t), ("value", c_int), ("changes", c_longlong),
                ("first_tick", c_longlong), ("last_tick", c_longlong)]


class _Column(Structure):
    _fields_ = [("block", c_void_p), ("row_size", c_size_t), ("offset", c_size_t), ("kind", c_int),
                ("size", c_size_t)]


class _Plan(Structure):
    _fields_ = [("member_count", c_size_t), ("members", POINTER(_Member)), ("operation_count", c_size_t),
                ("operations", POINTER(_Operation)), ("base_step", c_double), ("record_count", c_size_t),
                ("records", POINTER(_Record)), ("ticks", POINTER(c_longlong)), ("record_start", c_longlong),
                ("record_every", c_longlong), ("record_stop", c_longlong), ("fd", c_int),
                ("column_count", c_size_t), ("columns", POINTER(_Column)), ("line", POINTER(c_char)),
                ("line_size", c_size_t), ("watch_count", c_size_t), ("watches", POINTER(_Watch)),
                ("failed_operation", c_longlong), ("failed_call", c_longlong),
                ("failed_status", c_int)]


class _Layout(Structure):
    _fields_ = [("name", c_char_p), ("offset", c_size_t), ("size", c_size_t)]


_STRUCTURES = (_Call, _Copy, _Member, _Operation, _Record, _Watch, _Column, _Plan)


def mirrored_layout() -> Dict[str, Tuple[int, int]]:
    """What this module assumes of ``stepping.c``: name -> (offset, size) of each struct, member and code.

    A struct is ``(0, sizeof)``, a member ``Struct.member`` its offset and
    size, a code ``(value, 0)`` (a negative one as the C ``size_t`` it becomes).
    """
    entries = {}
    for structure in _STRUCTURES:
        name = structure.__name__.lstrip("_")
        entries[name] = (0, ctypes.sizeof(structure))
        for field, _ in structure._fields_:
            entries[f"{name}.{field}"] = (getattr(structure, field).offset, getattr(structure, field).size)
    codes = {action.name: action.value for action in Action}
    codes.update({kind.upper(): code for kind, code in _KIND.items()}, NOT_FAILED=_NOT_FAILED,
                 WRITE_FAILED=_WRITE_FAILED, STEP_TERMINATED=STEP_TERMINATED, STEP_RETURNED_EARLY=STEP_RETURNED_EARLY)
    entries.update({name: (c_size_t(value).value, 0) for name, value in codes.items()})
    return entries


def layout_mismatch(library, mirrored: Dict[str, Tuple[int, int]]) -> Optional[str]:
    """The first difference between ``library``'s ``cosim_layout()`` and ``mirrored``, in one line; None if none."""
    count = c_size_t()
    library.cosim_layout.argtypes, library.cosim_layout.restype = [POINTER(c_size_t)], POINTER(_Layout)
    table = library.cosim_layout(ctypes.byref(count))
    exported = {table[i].name.decode(): (table[i].offset, table[i].size) for i in range(count.value)}
    for name in [*exported, *(name for name in mirrored if name not in exported)]:
        if exported.get(name) != mirrored.get(name):
            return (f"{SOURCE.name} and compiled.py disagree on {name}: {_entry(exported.get(name))} in C, "
                    f"{_entry(mirrored.get(name))} in the ctypes mirror")
    return None


def _entry(entry: Optional[Tuple[int, int]]) -> str:
    return "nothing" if entry is None else f"offset (or value) {entry[0]}, size {entry[1]}"


def _folders() -> list:
    """Where the library is cached: the user's cache, or a folder of this user's in /tmp when that is not writable."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return [Path(base) / "tethered-pointing" / "master", Path(tempfile.gettempdir()) / f"cosim_loop_{os.getuid()}"]


def _compile(target: Path) -> None:
    compiler = shutil.which(COMPILER)
    if compiler is None:
        raise OSError(f"'{COMPILER}' is not on PATH")
    target.parent.mkdir(parents=True, exist_ok=True)
    # compiled next to the target and renamed: concurrent processes (campaign workers) never see half a file
    handle, partial = tempfile.mkstemp(dir=target.parent, prefix=target.stem, suffix=".partial")
    os.close(handle)
    try:
        completed = run_owned([compiler, *FLAGS, str(SOURCE), "-o", partial])  # gcc ends with this process
        if completed.returncode != 0:
            raise OSError(f"{COMPILER} failed: {(completed.stderr.strip().splitlines() or ['no message'])[0]}")
        os.replace(partial, target)
    finally:
        if os.path.exists(partial):
            os.remove(partial)


@functools.lru_cache(maxsize=None)
def _library():
    """(the loaded library, None) or (None, why it is not available); compiled at most once per process."""
    source = SOURCE.read_bytes()
    digest = hashlib.sha256(source + "\0".join(FLAGS).encode()).hexdigest()[:16]
    name = f"stepping-{digest}.so"
    reasons = []
    for folder in _folders():
        path = folder / name
        try:
            if not path.is_file():
                _compile(path)
            # PyDLL: called with the GIL held (see stepping.c)
            library = ctypes.PyDLL(str(path))
        except OSError as error:
            reasons.append(str(error))
            continue
        mismatch = layout_mismatch(library, mirrored_layout())
        if mismatch is not None:  # a change to one side only: stepping with it would write past the structs
            return None, mismatch
        library.cosim_step.argtypes = [POINTER(_Plan), c_longlong, c_longlong, c_longlong]
        library.cosim_step.restype = c_longlong
        return library, None
    return None, f"{SOURCE.name} could not be compiled ({reasons[-1]})"


def unavailable_reason() -> Optional[str]:
    """Why :func:`compiled_loop` gives None (``COSIM_LOOP=python``, no compiler...), or None when it is used."""
    if os.environ.get("COSIM_LOOP", "compiled") == "python":
        return "COSIM_LOOP=python"
    return _library()[1]


def _address(function) -> int:
    return ctypes.cast(function, c_void_p).value


def _calls(bound):
    calls = (_Call * max(len(bound), 1))()
    for call, (function, (_, references, count, values, *_), _) in zip(calls, bound):
        call.function, call.references, call.count = _address(function), references, count
        call.values = ctypes.addressof(values)
    return calls


class CompiledLoop:
    """``plan`` (a :class:`cosim.algorithm.StepPlan`) over ``system``, in C, recording into ``recorder`` and
    following ``watches`` (:class:`cosim.observers.Watch`, updated in place after each call of :meth:`run`)."""

    def __init__(self, library, plan: StepPlan, system, recorder=None, watches: Sequence[Watch] = ()):
        self._step = library.cosim_step
        self._recorder = recorder
        names = [name for name, _ in plan.ratios]
        self._slaves = [system.slaves[name] for name in names]
        self._operations = plan.operations
        self._keep = []  # the arrays the plan points into must live as long as it
        members = (_Member * len(names))()
        for member, slave, (name, ratio) in zip(members, self._slaves, plan.ratios):
            links = system.outgoing[name]
            sets, gets = _calls(slave.set_calls), _calls(slave.get_calls)
            copies = (_Copy * max(len(links), 1))()
            for copy, link in zip(copies, links):
                copy.target, copy.source, copy.size = link.addresses()
            member.component, member.do_step = slave.do_step_call.arguments[0], _address(slave.do_step_call.function)
            member.ratio, member.time, member.version = ratio, slave.time, slave.version.number
            member.set_count, member.sets = len(slave.set_calls), sets
            member.get_count, member.gets = len(slave.get_calls), gets
            member.copy_count, member.copies = len(links), copies
            self._keep += [sets, gets, copies]
        self._index = {name: i for i, name in enumerate(names)}
        operations = (_Operation * max(len(plan.operations), 1))()
        for operation, (action, name) in zip(operations, plan.operations):
            operation.action, operation.member = action, self._index[name]
        layout = recorder.row_layout() if recorder is not None else None
        sources, columns, ticks, kept = layout if layout is not None else ([], [], None, (0, 1, -1))
        records = (_Record * max(len(sources), 1))()
        for record, (source, target, size, stride) in zip(records, sources):
            record.source, record.block, record.size, record.stride = source, target, size, stride
        self._watches = list(watches)
        followed = (_Watch * max(len(self._watches), 1))()
        for entry, watch in zip(followed, self._watches):
            entry.source, entry.size, entry.value = watch.address, watch.size, watch.value
            entry.changes, entry.first_tick, entry.last_tick = watch.changes, watch.first_tick, watch.last_tick
        cells = (_Column * max(len(columns), 1))()
        for cell, (block, column, kind) in zip(cells, columns):
            cell.block, cell.row_size = block.ctypes.data, block.strides[0]
            cell.offset, cell.kind, cell.size = column * block.itemsize, _KIND[kind], block.itemsize
        line_size = 32 * (len(columns) + 1) + 2
        self._line = ctypes.create_string_buffer(line_size)
        self._keep += [members, operations, records, cells, ticks, followed]
        self._plan = _Plan(member_count=len(names), members=members, operation_count=len(plan.operations),
                           operations=operations, base_step=plan.base_step, record_count=len(sources),
                           records=records, fd=-1, column_count=len(columns), columns=cells, line=self._line,
                           line_size=line_size, watch_count=len(self._watches), watches=followed,
                           record_start=kept[0], record_every=kept[1], record_stop=kept[2],
                           ticks=POINTER(c_longlong)() if ticks is None else ticks.ctypes.data_as(POINTER(c_longlong)))

    def run(self, first_tick: int, stop_tick: int) -> None:
        """Step ticks ``first_tick`` .. ``stop_tick - 1`` and record the outputs after each (with a recorder)."""
        plan, recorder = self._plan, self._recorder
        plan.fd = recorder.stream_fileno() if recorder is not None else -1
        try:
            for start in range(first_tick, stop_tick, CHUNK):
                done = self._step(ctypes.byref(plan), start, min(start + CHUNK, stop_tick),
                                  recorder.row_count if recorder is not None else 0)
                if recorder is not None:
                    recorder.extend(done)
                if plan.failed_operation != _NOT_FAILED:
                    self._failed()
        finally:
            for slave, member in zip(self._slaves, plan.members[:plan.member_count]):
                slave.time = member.time
            for watch, entry in zip(self._watches, plan.watches[:plan.watch_count]):
                watch.value, watch.changes = entry.value, entry.changes
                watch.first_tick, watch.last_tick = entry.first_tick, entry.last_tick

    def _failed(self):
        plan = self._plan
        if plan.failed_operation == _WRITE_FAILED:
            # no file name, as the Python recorder's failed write: the run names the .partial it was writing
            raise OSError(plan.failed_status, os.strerror(plan.failed_status))
        action, name = self._operations[plan.failed_operation]
        position = self._index[name]
        slave = self._slaves[position]
        slave.time = plan.members[position].time
        call = (slave.do_step_call if action == Action.DO_STEP else
                (slave.set_calls if action == Action.SET_INPUTS else slave.get_calls)[plan.failed_call])
        slave.raise_step_failure(call.name, plan.failed_status)


def compiled_loop(plan: StepPlan, system, recorder=None, watches: Sequence[Watch] = ()) -> Optional[CompiledLoop]:
    """The compiled loop of ``plan`` over ``system``, or None when there is none (see :func:`unavailable_reason`).

    ``recorder`` is the observer whose :meth:`~cosim.observers.Observer.row_layout`
    it fills at the ticks it keeps, or None (it records nothing); ``watches`` are the
    Boolean outputs it follows after every tick.  A system with a
    slave that is no FMU instance (the fakes of the tests), or a connection that
    converts units (the C loop copies), has no compiled loop.
    """
    if unavailable_reason() is not None or not all(isinstance(slave, Slave) for slave in system.slaves.values()) \
            or any(link.converts for link in system.links):
        return None
    return CompiledLoop(_library()[0], plan, system, recorder, watches)
