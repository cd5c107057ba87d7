"""The compiled stepping loop gives the Python loop's results bit for bit, its CSV byte for byte and its errors word for word."""
import ctypes
import math
import random
import struct

import numpy as np
import pytest

from cosim import compiled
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
    # cosim build needs gcc, so wherever the suite runs the compiled loop is the one simulate() uses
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
        with pytest.raises(CosimError, match="controller: doStep failed at t = 0.5 s.*passes over") as raised:
            simulate(ssp_path, stop_time=2.0, parameters={"controller.sample_period": 0.52}, algorithm=algorithm,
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


def test_the_c_formatter_writes_every_double_as_python_formats_it():
    """The CSV's "%.17g" in C (a 128-bit fast path for 1e-15 <= |x| < 1e17, printf elsewhere) against Python's."""
    library = compiled._library()[0]
    format_real = library.cosim_format_real
    format_real.argtypes, format_real.restype = [ctypes.c_char_p, ctypes.c_double], ctypes.c_size_t
    buffer = ctypes.create_string_buffer(64)
    rng = random.Random(7)
    values = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, 1.7976931348623157e308, 0.5, 2.5, 0.1, 1 / 3]
    for exponent in range(-17, 19):  # powers of ten and their neighbours, where the exponent is easy to get wrong
        power = 10.0 ** exponent
        values += [power, math.nextafter(power, 0), math.nextafter(power, math.inf), -power]
    for _ in range(40000):
        values.append(struct.unpack("d", struct.pack("Q", rng.getrandbits(64)))[0])  # any bit pattern
        values.append(rng.uniform(-1, 1) * 10 ** rng.randint(-17, 18))
        values.append(rng.randint(1, 2 ** 20) / 2 ** rng.randint(0, 60))  # few bits: exact ties occur
        values.append(float(rng.randint(1, 10 ** 17)))

    def formatted(value):
        length = format_real(buffer, value)
        return buffer.raw[:length].decode()

    wrong = [(value, formatted(value)) for value in values if formatted(value) != "%.17g" % value]
    assert wrong == [] and len(values) > 160000
