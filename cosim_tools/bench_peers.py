"""The master beside its peers on the same ``.ssp`` in one run: Ecos, libcosim, fmpy's ``simulate_ssp``, the lean floor.

Every peer runs the whole thing a user waits for in a process that has
already run it once (loading, initialization, stepping, termination), on
one core: the benchmark pins itself and Ecos's child to the same CPU, and
the peers alternate repetition by repetition so that a change in the
machine's load falls on all of them.  Ecos runs a second time with its
default thread pool on every CPU the benchmark may use.  A peer that cannot
run here says why in one line.
"""
from __future__ import annotations

import os
import statistics
import tempfile
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from cosim.simulation import simulate
from cosim_experiments.monolithic import laboratory_models, lean_attitude

from .ecos_master import EcosChild

__all__ = ["PARTS", "PEERS", "REFERENCE", "ROUND_OFF", "SLOW", "compare_peers", "ecos_trajectory_check", "paired_ratio", "pinned",
           "same_trajectory", "summary"]

#: Peers in table order, with their labels.
PEERS = {
    "master": "our master (compiled loop, Gauss-Seidel)",
    "lean_floor": "the four models in a plain loop, no FMI, the attitude alone recorded: the floor",
    "master_attitude": "our master, the attitude alone recorded, as the floor records",
    "master_multirate": "our master, the controller stepping every 0.5 s",
    "master_python_loop": "our master, Python loop (the fallback without gcc)",
    "master_jacobi": "our master (compiled loop, Jacobi)",
    "ecos_one_core": "Ecos (ecospy, Jacobi), one core",
    "ecos_default": "Ecos, its default thread pool",
    "libcosim": "libcosim (libcosimpy, Jacobi)",
    "fmpy_simulate_ssp": "fmpy.ssp.simulate_ssp",
}
#: The peer each one is ranked against: ours with the same algorithm (Ecos and libcosim are Jacobi masters).
REFERENCE = {key: "master_jacobi" if key in ("master_jacobi", "ecos_one_core", "ecos_default", "libcosim")
             else "master" for key in PEERS}
#: Peers too slow for every repetition: they run :func:`compare_peers`'s ``slow_repetitions``.
SLOW = ("ecos_default", "libcosim", "fmpy_simulate_ssp")
#: The parts of a whole run, as every peer reports them.
PARTS = ("load_init", "step", "terminate")


def summary(times: Sequence[float]) -> Dict[str, object]:
    return {"median": statistics.median(times), "min": min(times), "max": max(times), "runs": list(times)}


def paired_ratio(numerator: Sequence[float], denominator: Sequence[float]) -> float:
    """The median over repetitions of ``numerator[i] / denominator[i]`` (the runs of the same repetitions).

    Both peers of a pair ran in the same repetition, seconds apart, so a
    machine that slows down or speeds up between repetitions (a shared host)
    changes both alike; a ratio of the two medians would mix repetitions.
    """
    pairs = min(len(numerator), len(denominator))
    return statistics.median(numerator[i] / denominator[i] for i in range(pairs))


@contextmanager
def pinned(cpus):
    """This process on ``cpus`` only, for the block."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, set(cpus))
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def _ours(ssp_path, stop_time, step_size, **options) -> Callable[[], tuple]:
    """Our master: its parts read off its result (``terminate``: what follows, timed by the caller), its attitude."""
    def run():
        result = simulate(ssp_path, stop_time=stop_time, step_size=step_size, **options)
        return ({"load_init": result.wall_time - result.step_time, "step": result.step_time},
                result.data["vehicle.attitude"])

    return run


def _python_loop(ssp_path, stop_time, step_size) -> Callable[[], tuple]:
    run = _ours(ssp_path, stop_time, step_size)

    def python_loop():
        previous = os.environ.get("COSIM_LOOP")
        os.environ["COSIM_LOOP"] = "python"
        try:
            return run()
        finally:
            if previous is None:
                del os.environ["COSIM_LOOP"]
            else:
                os.environ["COSIM_LOOP"] = previous

    return python_loop


def _lean_floor(parameters, stop_time, step_size) -> Callable[[], tuple]:
    def run():
        started = time.perf_counter()
        models = laboratory_models(parameters)
        made = time.perf_counter()
        attitude = lean_attitude(models, stop_time, step_size)
        return {"load_init": made - started, "step": time.perf_counter() - made}, attitude

    return run


def _fmpy_runner(ssp_path, stop_time, step_size) -> Callable[[], tuple]:
    """fmpy's own SSP runner, given the default parameter set explicitly (it ignores the SSD's bindings).

    Its parts are told apart by wrapping the module's own functions while it
    runs: the stepping loop starts when its last FMU is instantiated and ends
    when it frees its first.
    """
    from fmpy.ssp import simulation as fmpy_ssp
    from fmpy.ssp.ssd import read_ssv

    with tempfile.TemporaryDirectory() as folder:
        with zipfile.ZipFile(ssp_path) as archive:
            archive.extract("resources/fine_pointing.ssv", folder)
        parameter_set = read_ssv(str(Path(folder) / "resources" / "fine_pointing.ssv"))

    def run():
        marks = {}
        instantiate, free = fmpy_ssp.instantiate_fmu, fmpy_ssp.free_fmu

        def instantiated(*args, **kwargs):
            instantiate(*args, **kwargs)
            marks["stepping"] = time.perf_counter()  # the last one's mark stays

        def freed(component):
            marks.setdefault("stepped", time.perf_counter())
            free(component)

        fmpy_ssp.instantiate_fmu, fmpy_ssp.free_fmu = instantiated, freed
        try:
            started = time.perf_counter()
            rows = fmpy_ssp.simulate_ssp(str(ssp_path), stop_time=stop_time, step_size=step_size,
                                         parameter_set=parameter_set)
        finally:
            fmpy_ssp.instantiate_fmu, fmpy_ssp.free_fmu = instantiate, free
        attitude = next(name for name in rows.dtype.names if name.endswith("vehicle.attitude"))
        # its rows are the values after each step, without the initial point
        return ({"load_init": marks["stepping"] - started, "step": marks["stepped"] - marks["stepping"]},
                np.concatenate([[np.nan], rows[attitude]]))

    return run


def _libcosim_runner(ssp_path, stop_time, step_size) -> Callable[[], tuple]:
    from .libcosim_master import run_libcosim

    def run():
        parts = {}
        data = run_libcosim(ssp_path, stop_time=stop_time, step_size=step_size, parts=parts)
        return parts, data["vehicle.attitude"]

    return run


def _why(error: BaseException) -> str:
    if isinstance(error, ModuleNotFoundError):
        return f"{error.name} is not installed (pip install {error.name})"
    return f"{type(error).__name__}: {' '.join(str(error).split())[:200]}"


#: Relative to the largest attitude, the difference a different clock's round-off makes (libcosim counts time in
#: integer nanoseconds, tests/test_interop.py): a millionth of the coupling error between two algorithms.
ROUND_OFF = 1e-9


def same_trajectory(attitude, reference) -> Dict[str, object]:
    """Whether a peer's attitude is ours at every point it gives (NaN: a point it does not give).

    ``same``: bit for bit; ``round_off``: within :data:`ROUND_OFF` of the
    largest attitude (the same algorithm on another clock); else it differs.
    """
    attitude, reference = np.asarray(attitude, float), np.asarray(reference, float)
    found = {"same": False, "round_off": False, "at_stop": float(attitude[-1]), "ours_at_stop": float(reference[-1])}
    if attitude.shape != reference.shape:
        return {**found, "why": f"{len(attitude)} points against our {len(reference)}"}
    given = ~np.isnan(attitude)
    difference = float(np.max(np.abs(attitude[given] - reference[given])))
    return {**found, "same": bool(np.array_equal(attitude[given], reference[given])),
            "round_off": difference <= ROUND_OFF * float(np.max(np.abs(reference))), "max_difference": difference}


def compare_peers(ssp_path, repetitions: int, stop_time: float, step_size: float, cpu: int,
                  all_cpus: Sequence[int], slow_repetitions: Optional[int] = None) -> Dict[str, dict]:
    """Wall time of each peer (see :data:`PEERS`) for ``stop_time`` simulated seconds, or why it did not run.

    The peers of :data:`SLOW` run ``slow_repetitions`` times (default:
    ``min(repetitions, 3)``), the others ``repetitions`` times; each entry
    says how many (``repetitions``).  Each entry also holds the medians of
    its parts (``load_init``: loading and initialization, ``step``: the
    stepping loop alone, ``terminate``: what follows it, the whole less the
    two), each repetition's ``step`` (``step_runs``) and, but for Ecos (:func:`ecos_trajectory_check`), whether its
    attitude is that of ours with the same algorithm (:data:`REFERENCE`) bit
    for bit at every point (``trajectory``, from the untimed first round).
    """
    slow = slow_repetitions or min(repetitions, 3)
    parameters = simulate(ssp_path, stop_time=step_size, step_size=step_size).parameters
    runners: Dict[str, Callable[[], object]] = {
        "master": _ours(ssp_path, stop_time, step_size),
        "lean_floor": _lean_floor(parameters, stop_time, step_size),
        "master_attitude": _ours(ssp_path, stop_time, step_size, outputs=["vehicle.attitude"]),
        "master_multirate": _ours(ssp_path, stop_time, step_size, component_steps={"controller": 0.5}),
        "master_python_loop": _python_loop(ssp_path, stop_time, step_size),
        "master_jacobi": _ours(ssp_path, stop_time, step_size, algorithm="jacobi"),
    }
    results: Dict[str, dict] = {}
    for key, make in (("fmpy_simulate_ssp", _fmpy_runner), ("libcosim", _libcosim_runner)):
        try:
            runners[key] = make(ssp_path, stop_time, step_size)
        except ImportError as error:
            results[key] = {"skipped": _why(error)}
    children = {}
    try:
        for key, cpus in (("ecos_one_core", [cpu]), ("ecos_default", all_cpus)):
            child = EcosChild(ssp_path, step_size, cpus)
            children[key] = child
            if child.unavailable:
                results[key] = {"skipped": child.unavailable}
            else:
                runners[key] = lambda child=child: (child.time(stop_time), None)
        # each repetition runs the peers in table order, Ecos right after our Jacobi master: a ratio is taken
        # within a repetition (see paired_ratio), over seconds apart rather than across the whole benchmark
        runners = {key: runners[key] for key in PEERS if key in runners}
        times: Dict[str, list] = {key: [] for key in runners}
        parts: Dict[str, list] = {key: [] for key in runners}
        attitudes: Dict[str, np.ndarray] = {}
        with pinned([cpu]):
            for repetition in range(repetitions + 1):  # the first round warms every peer up, untimed
                for key, run in runners.items():
                    if key in results or (repetition > slow and key in SLOW):
                        continue
                    started = time.perf_counter()
                    try:
                        measured, attitude = run()
                    except Exception as error:  # a peer that fails is reported, the others go on
                        results[key] = {"skipped": f"failed: {_why(error)}"}
                        continue
                    elapsed = measured.get("whole", time.perf_counter() - started)  # Ecos: timed in its child
                    if repetition == 0:
                        if attitude is not None:
                            attitudes[key] = attitude
                        continue
                    parts[key].append({**measured, "terminate": elapsed - measured["load_init"] - measured["step"]})
                    times[key].append(elapsed)
    finally:
        for child in children.values():
            child.close()
    for key, values in times.items():
        if key not in results:
            results[key] = {**summary(values), "repetitions": len(values),
                            **{part: statistics.median(reply[part] for reply in parts[key]) for part in PARTS},
                            "step_runs": [reply["step"] for reply in parts[key]]}
            reference = attitudes.get(REFERENCE[key])
            if key in attitudes and reference is not None and key != REFERENCE[key]:
                results[key]["trajectory"] = same_trajectory(attitudes[key], reference)
    return {key: results[key] for key in PEERS if key in results}


def ecos_trajectory_check(ssp_path, stop_time: float = 100.0, step_size: float = 0.05) -> dict:
    """Ecos against our Jacobi master, every Real output at every step of ``stop_time`` seconds.

    Ecos reads a Real of an ``.ssv`` with its own number parser; where that
    gives another double than Python's (correctly rounded) ``float``, the
    parameter is listed with both values, and the comparison is made again
    with our master given Ecos's values: then the two must agree bit for bit.
    """
    with EcosChild(ssp_path, step_size, sorted(os.sched_getaffinity(0))[:1]) as child:
        if child.unavailable:
            return {"skipped": child.unavailable}
        plain = simulate(ssp_path, stop_time=stop_time, step_size=step_size, algorithm="jacobi")
        reals = [name for name, value in plain.parameters.items() if isinstance(value, float)]
        applied = {name: values[0] for name, values in child.trajectory(0.0, reals).items()}
        outputs = [name for name in plain.data.dtype.names[1:] if plain.data[name].dtype == np.float64]
        ecos = child.trajectory(stop_time, outputs)
    misread = {name: {"ssv": plain.parameters[name], "ecos": value}
               for name, value in applied.items() if value != plain.parameters[name]}
    ecos_values = {name: value for name, value in applied.items() if name in misread}
    same_parameters = (simulate(ssp_path, stop_time=stop_time, step_size=step_size, algorithm="jacobi",
                                parameters=ecos_values).data if ecos_values else plain.data)

    def differing(ours):
        return {name: int(np.count_nonzero(np.array(ecos[name]) != ours[name])) for name in outputs}

    attitude = "vehicle.attitude"
    return {"stop_time": stop_time, "outputs": len(outputs), "steps": len(plain.data) - 1,
            "attitude_at_stop": {"ecos": ecos[attitude][-1], "ours": float(plain.data[attitude][-1])},
            "misread_parameters": misread,
            "differing_steps": {k: v for k, v in differing(plain.data).items() if v},
            "differing_steps_with_ecos_parameters": {k: v for k, v in differing(same_parameters).items() if v}}
