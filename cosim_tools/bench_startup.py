"""What a whole ``cosim run --no-plot`` process costs, from its start to its exit, and where its start-up goes.

:func:`process_seconds` times the whole process; :func:`startup_costs`
does its work once more in a child that times each part by wrapping the
functions that do it (imports, SSP extraction, the FMUs' checks and
extraction, instantiation, initialization with the controller's design,
stepping, the comparison with the paper), with the FMU cache and the
compiled loop either already there or not yet (a first run on a machine).
Children run with Python's bytecode cache on, as in a default installation,
whatever this process was started with.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, Sequence

__all__ = ["process_seconds", "startup_costs"]


def _environment(cache_home=None) -> dict:
    environment = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
    if cache_home is not None:
        environment["XDG_CACHE_HOME"] = str(cache_home)
    return environment


def _pin(cpus):
    return lambda: os.sched_setaffinity(0, set(cpus))


def process_seconds(ssp_path, repetitions: int, cpus: Sequence[int], stop_time: float) -> Dict[str, object]:
    """Wall time of ``python -m cosim_cli run SSP --no-plot`` (CSV written) and of ``python -c pass``, medians."""
    from .bench_peers import summary

    runs: Dict[str, list] = {"cosim_run_no_plot": [], "python_c_pass": []}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_run_") as out:
        commands = {"cosim_run_no_plot": [sys.executable, "-m", "cosim_cli", "run", str(ssp_path), "--no-plot",
                                          "--out", out, "--stop-time", repr(stop_time)],
                    "python_c_pass": [sys.executable, "-c", "pass"]}
        for repetition in range(repetitions + 1):  # the first writes the bytecode and fills the caches
            for key, command in commands.items():
                started = time.perf_counter()
                subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=_environment(),
                               preexec_fn=_pin(cpus), timeout=600)
                if repetition:
                    runs[key].append(time.perf_counter() - started)
        rows = sum(1 for _ in open(Path(out) / "fine_pointing.csv")) - 1
    results = {key: summary(values) for key, values in runs.items()}
    results["csv_rows"] = rows
    return results


def startup_costs(ssp_path, cpus: Sequence[int], stop_time: float) -> Dict[str, Dict[str, float]]:
    """Seconds of each part of one ``cosim run --no-plot`` process, with warm caches and with none."""
    costs = {}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_startup_") as folder:
        for label, cache in (("first_run_on_the_machine", Path(folder) / "empty_cache"), ("usual", None)):
            report = Path(folder) / f"{label}.json"
            subprocess.run([sys.executable, "-m", "cosim_tools.bench_startup", str(ssp_path), folder, str(report),
                            repr(stop_time)], check=True, stdout=subprocess.DEVNULL, env=_environment(cache),
                           preexec_fn=_pin(cpus), timeout=600)
            costs[label] = json.loads(report.read_text())
    return costs


def _timed(owner, name: str, spent: Dict[str, float], label) -> None:
    """Wrap ``owner.name`` so that its time adds to ``spent[label(*args, **kwargs)]`` (None: not counted)."""
    original = getattr(owner, name)

    def wrapper(*args, **kwargs):
        started = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            key = label(*args, **kwargs)
            if key is not None:
                spent[key] = spent.get(key, 0.0) + time.perf_counter() - started

    setattr(owner, name, wrapper)


def _child(ssp_path: str, out: str, report: str, stop_time: str) -> None:
    """The child: the imports and the run of ``cosim run --no-plot`` with each part timed, into ``report``.

    It does what the command does (the run streamed to a CSV, the comparison
    with the paper) through the layers a tool may import; the command line
    module itself, the interpreter's start and its exit are the rest of the
    whole process that :func:`process_seconds` times.
    """
    spent: Dict[str, float] = {}
    clock = time.perf_counter()
    for module, label in (("numpy", "import numpy"), ("fmpy.fmi2", "import fmpy"),
                          ("cosim.simulation", "import the master (cosim)"),
                          ("cosim_experiments.paper", "import the metrics and the paper's numbers")):
        __import__(module)
        spent[label] = time.perf_counter() - clock
        clock = time.perf_counter()
    from cosim import compiled, fmu_cache, fmu_loader, simulation, ssp, system
    from cosim.instance import Slave
    from cosim_experiments import paper

    _timed(ssp, "load", spent, lambda *a: "extract the SSP, read the SSD")
    _timed(fmu_loader, "_check_archive", spent, lambda *a: "FMUs: validate, check binary and GUID")
    _timed(fmu_cache, "add", spent, lambda *a: "FMUs: extract and byte-compile into the cache")
    _timed(fmu_loader, "read_model_description", spent,
           lambda *a, validate=True: None if validate else "FMUs: read the cached modelDescriptions")
    _timed(compiled, "_compile", spent, lambda *a: "compile the stepping loop (once per machine)")
    _timed(Slave, "__init__", spent, lambda *a: "instantiate the FMUs (their Python packages imported)")
    _timed(system, "_apply_parameters", spent, lambda *a: "apply the parameters")
    _timed(Slave, "initialize", spent, lambda slave, *a: ("initialize the controller (its LQR and Kalman design)"
                                                          if slave.name == "controller"
                                                          else "initialize the plant FMUs"))
    _timed(paper, "comparison", spent, lambda *a: "metrics and the comparison with the paper")
    started = time.perf_counter()
    result = simulation.simulate(ssp_path, stop_time=float(stop_time), output=Path(out) / "fine_pointing.csv")
    print(paper.comparison("fine_pointing", result.data, 0.5)[1])
    whole = time.perf_counter() - started
    spent["stepping, rows recorded and streamed to the CSV"] = result.step_time
    spent["the rest of the run (results, events, files)"] = whole - sum(
        seconds for label, seconds in spent.items() if not label.startswith("import"))
    Path(report).write_text(json.dumps(spent, indent=1))


if __name__ == "__main__":
    _child(*sys.argv[1:])
