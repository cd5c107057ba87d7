"""The compiled stepping loop gives the Python loop's results bit for bit, its CSV byte for byte and its errors word for word."""
import ctypes
import decimal
import fractions
import math
import random
import resource
import signal
import struct
from pathlib import Path

import numpy as np
import pytest

from cosim import compiled
from cosim.algorithm import ALGORITHMS, Action, Algorithm, Operation
from cosim.errors import CosimError
from cosim.observers import Observer
from cosim.simulation import simulate


def _same(a, b):
    return a.dtype == b.dtype and all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


def _both(monkeypatch, **options):
    """(compiled result, Python result) of the same run."""
    fast = simulate(**options)
    monkeypatch.setenv("COSIM_LOOP", "python")
    slow = simulate(**options)
    monkeypatch.delenv("COSIM_LOOP")
    return fast, slow


def test_the_compiled_loop_is_built_where_the_fmus_are_built():
    # tethered-pointing build needs gcc, so wherever the suite runs the compiled loop is the one simulate() uses
    assert compiled.unavailable_reason() is None


@pytest.mark.parametrize("options", [
    dict(stop_time=60.0),
    dict(stop_time=60.0, algorithm="jacobi"),
    dict(stop_time=60.0, component_steps={"controller": 0.5}),
    dict(stop_time=60.0, algorithm="jacobi", component_steps={"controller": 0.5, "sensor": 0.1}),
    dict(stop_time=30.0, parameters={"vehicle.initial_rate": 0.05, "vehicle.disturbance_torque_psd": 1e-9}),
], ids=["gauss-seidel", "jacobi", "multirate", "jacobi multirate", "events and disturbance"])
def test_compiled_and_python_loops_give_the_same_bits(ssp_path, monkeypatch, options):
    fast, slow = _both(monkeypatch, ssp_path=ssp_path, **options)
    assert _same(fast.data, slow.data)
    assert [str(e) for e in fast.events] == [str(e) for e in slow.events]
    assert len(fast.data) == round(options["stop_time"] / 0.05) + 1


class _ReversedJacobi(Algorithm):
    """A plan neither built-in algorithm makes: last component first, each one's outputs passed on before it steps."""

    name = "reversed"

    @staticmethod
    def operations(components):
        return [Operation(action, name) for name in reversed(components)
                for action in (Action.TRANSFER, Action.SET_INPUTS, Action.DO_STEP, Action.GET_OUTPUTS)]


def test_both_loops_execute_any_plan_the_same(ssp_path, monkeypatch):
    monkeypatch.setitem(ALGORITHMS, _ReversedJacobi.name, _ReversedJacobi)
    options = dict(ssp_path=ssp_path, stop_time=30.0, algorithm="reversed", component_steps={"controller": 0.5})
    fast, slow = _both(monkeypatch, **options)
    assert _same(fast.data, slow.data)
    gauss_seidel = simulate(ssp_path, stop_time=30.0, component_steps={"controller": 0.5})
    assert not np.array_equal(fast.data["vehicle.attitude"], gauss_seidel.data["vehicle.attitude"])  # another plan


# compiled._Member with ``ratio`` an int, as an edit of one side only would leave it
_NARROW_MEMBER = type("_Member", (ctypes.Structure,), {"_fields_": [
    (name, ctypes.c_int if name == "ratio" else kind) for name, kind in compiled._Member._fields_]})


def test_a_ctypes_mirror_that_is_not_the_c_layout_is_refused_in_one_line(ssp_path, monkeypatch):
    library = compiled._library()[0]
    assert compiled.layout_mismatch(library, compiled.mirrored_layout()) is None
    structures = tuple(_NARROW_MEMBER if s is compiled._Member else s for s in compiled._STRUCTURES)
    monkeypatch.setattr(compiled, "_STRUCTURES", structures)
    compiled._library.cache_clear()
    try:
        reason = compiled.unavailable_reason()
        assert reason == ("stepping.c and compiled.py disagree on Member.ratio: offset (or value) 16, size 8 in C, "
                          "offset (or value) 16, size 4 in the ctypes mirror")
        result = simulate(ssp_path, stop_time=5.0)  # refused: the Python loop runs
    finally:
        compiled._library.cache_clear()
    monkeypatch.undo()
    assert compiled.unavailable_reason() is None
    assert _same(result.data, simulate(ssp_path, stop_time=5.0).data)


@pytest.mark.parametrize("entry, value, said", [
    ("Plan.failed_status", None, "Plan.failed_status: offset (or value) {0}, size 4 in C, nothing in the ctypes"),
    ("Plan.extra", (200, 8), "Plan.extra: nothing in C, offset (or value) 200, size 8 in the ctypes mirror"),
    ("TRANSFER", (4, 0), "TRANSFER: offset (or value) 3, size 0 in C, offset (or value) 4, size 0 in the ctypes"),
], ids=["missing here", "missing in C", "another code"])
def test_every_kind_of_layout_difference_is_named(entry, value, said):
    library = compiled._library()[0]
    mirrored = compiled.mirrored_layout()
    offset = mirrored.get(entry, (0, 0))[0]
    if value is None:
        del mirrored[entry]
    else:
        mirrored[entry] = value
    assert compiled.layout_mismatch(library, mirrored).startswith(
        "stepping.c and compiled.py disagree on " + said.format(offset))


def test_the_streamed_csv_and_checkpoints_are_the_same_bytes(ssp_path, tmp_path, monkeypatch):
    runs = {}
    for loop in ("compiled", "python"):
        monkeypatch.setenv("COSIM_LOOP", loop)
        out = tmp_path / loop
        simulate(ssp_path, stop_time=20.0, output=out / "run.csv", checkpoint=out / "run.ckpt", checkpoint_every=7.0,
                 parameters={"vehicle.disturbance_torque_psd": 1e-9})
        runs[loop] = ((out / "run.csv").read_bytes(), (out / "run.ckpt").read_bytes())
    assert runs["compiled"] == runs["python"]
    assert runs["compiled"][0].count(b"\n") == 402


def test_a_resume_crosses_from_one_loop_to_the_other_bit_for_bit(ssp_path, tmp_path, monkeypatch, kept_checkpoints):
    kept = kept_checkpoints
    options = dict(stop_time=20.0, parameters={"sensor.seed": 3})
    monkeypatch.setenv("COSIM_LOOP", "python")
    simulate(ssp_path, checkpoint=tmp_path / "run.ckpt", checkpoint_every=5.0, output=tmp_path / "python.csv",
             **options)
    monkeypatch.delenv("COSIM_LOOP")
    (tmp_path / "middle.ckpt").write_bytes(kept[200])
    simulate(ssp_path, resume=tmp_path / "middle.ckpt", output=tmp_path / "resumed.csv", **options)
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "resumed.csv").read_bytes()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_an_fmu_failure_is_the_same_error_from_both_loops(ssp_path, tmp_path, monkeypatch, algorithm):
    errors = {}
    for loop in ("compiled", "python"):
        monkeypatch.setenv("COSIM_LOOP", loop)
        with pytest.raises(CosimError, match="vehicle: doStep failed at t = 0.0 s.*max_step") as raised:
            simulate(ssp_path, stop_time=2.0, parameters={"vehicle.max_step": 1e-5}, algorithm=algorithm,
                     output=tmp_path / loop / "run.csv")
        errors[loop] = (str(raised.value), (tmp_path / loop / "run.csv.partial").read_bytes())
    assert errors["compiled"] == errors["python"]


def test_without_a_compiler_the_python_loop_runs_and_says_why(ssp_path, tmp_path, monkeypatch):
    compiled._library.cache_clear()
    monkeypatch.setattr(compiled, "_folders", lambda: [tmp_path / "cache", tmp_path / "tmp"])
    monkeypatch.setenv("PATH", str(tmp_path))
    try:
        assert "'gcc' is not on PATH" in compiled.unavailable_reason()
        result = simulate(ssp_path, stop_time=5.0)
    finally:
        compiled._library.cache_clear()
    monkeypatch.undo()
    assert compiled.unavailable_reason() is None
    assert _same(result.data, simulate(ssp_path, stop_time=5.0).data)


class _Probe(Observer):
    """Reads the vehicle's attitude where it is called; every ``period`` ticks if it says so."""

    def __init__(self, period=None):
        self.period, self.seen = period, []

    def step_complete(self, system, tick):
        self.seen.append((tick, system.slaves["vehicle"].get_value("attitude")))

    def next_call(self, tick):
        return tick + 1 if self.period is None else tick + self.period - tick % self.period


@pytest.mark.parametrize("period", [None, 7])
def test_observers_are_called_at_the_same_ticks_with_the_same_values_from_both_loops(ssp_path, monkeypatch, period):
    runs = {}
    calls = []
    original = compiled.CompiledLoop.run
    monkeypatch.setattr(compiled.CompiledLoop, "run", lambda self, a, b: calls.append(b - a) or original(self, a, b))
    for loop in ("compiled", "python"):
        monkeypatch.setenv("COSIM_LOOP", loop)
        probe = _Probe(period)
        data = simulate(ssp_path, stop_time=3.0, observers=[probe]).data
        runs[loop] = (probe.seen, data)
    assert calls and max(calls) == (1 if period is None else 7)  # the compiled loop ran, to each call
    seen = runs["compiled"][0]
    assert seen == runs["python"][0] and _same(runs["compiled"][1], runs["python"][1])
    assert [tick for tick, _ in seen] == list(range(1, 61) if period is None else range(7, 61, 7))


@pytest.mark.parametrize("recorded", [
    dict(outputs=["vehicle.attitude", "sensor.in_range"]),
    dict(output_interval=0.5),
    dict(output_interval=0.35, outputs=["table.saturated", "vehicle.attitude", "controller.command"]),
    dict(output_interval=0.15, stop_time=19.95),  # the last tick is no multiple of the interval: kept too
], ids=["some outputs", "every tenth tick", "some outputs at some ticks", "a last tick between"])
def test_a_recorder_of_some_outputs_or_ticks_and_the_events_run_in_c_with_the_same_bytes(ssp_path, tmp_path,
                                                                                            monkeypatch, recorded):
    """The recorder's chosen values and ticks are copied in C, and the event detector's Booleans followed there:
    C runs on to the interruption check's ticks (64), not one tick at a time; the same rows, CSV, checkpoint and
    events as the Python loop (a disturbance and an initial rate make the Booleans change)."""
    calls = []
    original = compiled.CompiledLoop.run
    monkeypatch.setattr(compiled.CompiledLoop, "run", lambda self, a, b: calls.append(b - a) or original(self, a, b))
    options = dict(dict(stop_time=20.0, parameters={"vehicle.initial_rate": 0.05,
                                                    "vehicle.disturbance_torque_psd": 1e-9}), **recorded)
    runs = {}
    for loop in ("compiled", "python"):
        monkeypatch.setenv("COSIM_LOOP", loop)
        out = tmp_path / loop
        result = simulate(ssp_path, output=out / "run.csv", checkpoint=out / "run.ckpt", checkpoint_every=7.0,
                          **options)
        runs[loop] = (result.data, [str(event) for event in result.events], (out / "run.csv").read_bytes(),
                      (out / "run.ckpt").read_bytes())
    assert calls and max(calls) == 64  # the compiled loop ran, to the interruption check's ticks
    (fast, fast_events, *fast_files), (slow, slow_events, *slow_files) = runs["compiled"], runs["python"]
    assert _same(fast, slow) and fast_files == slow_files and fast_events == slow_events and fast_events
    interval, stop = options.get("output_interval", 0.05), options["stop_time"]
    assert len(fast) == int(stop / interval + 1e-9) + 1 + (abs(stop / interval - round(stop / interval)) > 1e-9)
    assert set(fast.dtype.names) == {"time", *options.get("outputs", fast.dtype.names)}  # in the system's order


def test_the_fmi3_twins_one_byte_booleans_are_followed_in_c_as_in_python(ssp_path, monkeypatch):
    fast, slow = _both(monkeypatch, ssp_path=Path(ssp_path).parent / "tethered_pointing_fmi3.ssp", stop_time=20.0,
                       output_interval=0.5, outputs=["vehicle.attitude", "table.moving"],
                       parameters={"vehicle.initial_rate": 0.05, "vehicle.disturbance_torque_psd": 1e-9})
    assert _same(fast.data, slow.data) and len(fast.data) == 41
    assert [str(e) for e in fast.events] == [str(e) for e in slow.events] and len(fast.events) == 3


@pytest.mark.parametrize("recorded", [dict(outputs=["vehicle.attitude"]), dict(output_interval=0.25)],
                         ids=["some outputs", "some ticks"])
def test_an_fmu_failure_keeps_the_same_rows_of_a_chosen_recording_from_both_loops(ssp_path, tmp_path, monkeypatch,
                                                                                    recorded):
    errors = {}
    for loop in ("compiled", "python"):
        monkeypatch.setenv("COSIM_LOOP", loop)
        with pytest.raises(CosimError, match="controller: doStep failed at t = 16.5 s") as raised:  # it diverges
            simulate(ssp_path, stop_time=20.0, parameters={"controller.time_constant": 2.0},
                     output=tmp_path / loop / "run.csv", **recorded)
        errors[loop] = (str(raised.value), (tmp_path / loop / "run.csv.partial").read_bytes())
    assert errors["compiled"] == errors["python"]
    assert errors["compiled"][1].count(b"\n") > 2  # it failed after some rows


class _FileSizeLimit(Observer):
    """Limits the size of the files the process writes once the run is set up (the SSP is unpacked by then)."""

    def __init__(self, size):
        self.size = size

    def initialized(self, system, tick):
        resource.setrlimit(resource.RLIMIT_FSIZE, (self.size, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    def next_call(self, tick):
        return None


@pytest.mark.parametrize("recorded", [{}, dict(output_interval=0.15), dict(outputs=["vehicle.attitude"])],
                         ids=["every output", "some ticks", "some outputs"])
def test_a_csv_write_that_fails_names_the_partial_file_from_both_loops(ssp_path, tmp_path, monkeypatch, recorded):
    """A write past the file-size limit (EFBIG) is the same error from both loops, naming the .partial written."""
    assert compiled.unavailable_reason() is None  # compiled before the limit, which gcc's output would meet
    calls = []
    original = compiled.CompiledLoop.run
    monkeypatch.setattr(compiled.CompiledLoop, "run", lambda self, a, b: calls.append(b - a) or original(self, a, b))
    limits = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead of a signal
    errors = {}
    try:
        for loop in ("compiled", "python"):
            monkeypatch.setenv("COSIM_LOOP", loop)
            with pytest.raises(CosimError) as raised:
                simulate(ssp_path, stop_time=20.0, output=tmp_path / loop / "run.csv",
                         observers=[_FileSizeLimit(3000)], **recorded)
            resource.setrlimit(resource.RLIMIT_FSIZE, limits)
            errors[loop] = (str(raised.value).replace(loop, "LOOP"), (tmp_path / loop / "run.csv.partial").read_bytes())
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limits)
        signal.signal(signal.SIGXFSZ, handler)
    assert calls  # the compiled loop ran, and met the limit
    assert errors["compiled"] == errors["python"]
    assert "run.csv.partial: File too large" in errors["compiled"][0] and errors["compiled"][1]


def test_the_c_formatter_writes_every_double_as_python_repr_writes_it():
    """The CSV's numbers in C (exact 128-bit arithmetic for 1e-15 <= |x| < 1e17, printf and strtod elsewhere)
    against Python's repr, the shortest decimal that reads back to the same double: every power of two (whose
    lower neighbour is nearer), powers of ten and their neighbours, subnormals, any bit pattern, and values of
    few bits, where two shortest decimals are equally near and the even one is chosen."""
    library = compiled._library()[0]
    format_real = library.cosim_format_real
    format_real.argtypes, format_real.restype = [ctypes.c_char_p, ctypes.c_double], ctypes.c_size_t
    buffer = ctypes.create_string_buffer(64)
    rng = random.Random(7)
    values = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, -5e-324, 2.2250738585072014e-308,
              1.7976931348623157e308, 1e308, 1e-308, 0.5, 2.5, 0.1, 0.05 * 3, 1 / 3, 1e16, 9999999999999998.0,
              1e-5, 1e-4, 123.0, 1e17, 1e-15]
    for exponent in range(-1074, 1024):
        power = math.ldexp(1.0, exponent)
        values += [power, math.nextafter(power, 0), math.nextafter(power, math.inf)]
    for exponent in range(-323, 309):  # where the decimal exponent is easy to get wrong
        power = float(f"1e{exponent}")
        values += [power, math.nextafter(power, 0), math.nextafter(power, math.inf), -power]
    for _ in range(30000):
        values.append(struct.unpack("d", struct.pack("Q", rng.getrandbits(64)))[0])  # any bit pattern
        values.append(rng.uniform(-1, 1) * 10 ** rng.randint(-17, 18))
        values.append(rng.randint(1, 2 ** 20) / 2 ** rng.randint(0, 60))  # few bits: equally near decimals
        values.append(float(rng.randint(1, 10 ** 17)))
        values.append(rng.randint(1, 999) * 10.0 ** rng.randint(-20, 20))
        values.append(round(rng.uniform(0, 100), rng.randint(0, 16)))
        values.append(rng.randint(-10 ** 6, 10 ** 6) * 0.05)  # the time column

    def formatted(value):
        length = format_real(buffer, value)
        return buffer.raw[:length].decode()

    wrong = [(value, formatted(value)) for value in values if formatted(value) != repr(value)]
    assert wrong == [] and len(values) > 210000
    ties = [value for value in values[-70000:] if _equally_near(value)]
    assert ties  # the case of the even digit is among them


def _equally_near(value: float) -> bool:
    """Whether another decimal as short as repr's reads back to ``value`` and is exactly as near it."""
    if not math.isfinite(value):
        return False
    shortest = decimal.Decimal(repr(value))
    unit = decimal.Decimal((0, (1,), shortest.as_tuple().exponent))
    return any(float(other) == value and abs(fractions.Fraction(other) - fractions.Fraction(value))
               == abs(fractions.Fraction(shortest) - fractions.Fraction(value))
               for other in (shortest + unit, shortest - unit))
