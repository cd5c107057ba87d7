"""What a whole ``tethered-pointing run --no-plot`` process costs, from its start to its exit, and where its start-up goes.

:func:`process_seconds` times the whole process, with the built ``.ssp``
given and, in a checkout with a current build, as the README's Quick start
runs it (no ``.ssp``: the command checks its build first).
:func:`startup_costs` runs the same command in children that time each part
by wrapping the functions that do it (imports, the build's check, SSP
extraction, the FMUs' checks and extraction, instantiation, initialization
with the controller's design, stepping, the comparison with the paper), with
the FMU cache and the compiled loop either already there or not yet (a first
run on a machine); the interpreter's start and exit are what the child's
whole process, timed from here, holds besides, so the parts add up to it.
Children run with Python's bytecode cache on, as in a default installation,
whatever this process was started with.
"""
from __future__ import annotations

import json
import os
import runpy
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, Optional, Sequence

__all__ = ["BUILD_CHECK", "INTERPRETER", "checkout_build", "median_run", "process_seconds", "startup_costs"]

#: The part of ``tethered-pointing run`` without an ``.ssp`` that finds its build current.
BUILD_CHECK = "check the build is current (the sources' key, the files' SHA-256)"
#: The part of a child's whole process that is neither an import it times nor the command: Python's own.
INTERPRETER = "the interpreter's start and exit (the whole process less the above)"


def _environment(cache_home=None) -> dict:
    environment = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
    if cache_home is not None:
        environment["XDG_CACHE_HOME"] = str(cache_home)
    return environment


def _pin(cpus):
    return lambda: os.sched_setaffinity(0, set(cpus))


def checkout_build(ssp_path) -> Optional[str]:
    """None when ``ssp_path`` is the current build that ``tethered-pointing run`` without an ``.ssp`` uses, else why it is not.

    Only then does timing ``tethered-pointing run --no-plot`` compare the README's
    command with ``tethered-pointing run SSP --no-plot`` on the same build, without
    building anything into the checkout.
    """
    from cosim_build import builder

    own = builder.default_output() / "ssp" / builder.SSP_NAME
    if Path(ssp_path).resolve() != own.resolve():
        return f"the benchmarked .ssp is not the build that `tethered-pointing run` uses ({own})"
    if not builder.is_current():
        return f"the build in {builder.default_output()} is not current (`tethered-pointing build` makes it so)"
    return None


def _run_command(ssp_path, out, stop_time) -> list:
    ssp = [] if ssp_path is None else [str(ssp_path)]
    return ["-m", "cosim_cli", "run", *ssp, "--no-plot", "--out", str(out), "--stop-time", repr(stop_time)]


def process_seconds(ssp_path, repetitions: int, cpus: Sequence[int], stop_time: float) -> Dict[str, object]:
    """Wall time of ``tethered-pointing run SSP --no-plot`` (CSV written), of ``tethered-pointing run --no-plot`` and of ``python -c pass``.

    The three alternate within each repetition (see
    :func:`~cosim_tools.bench_peers.paired_ratio`); ``tethered-pointing run --no-plot``
    runs only where :func:`checkout_build` allows, or says why not
    (``cosim_run_checkout``: ``{"skipped": why}``).
    """
    from .bench_peers import summary

    skipped = checkout_build(ssp_path)
    runs: Dict[str, list] = {"cosim_run_no_plot": [], "python_c_pass": []}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_run_") as out:
        commands = {"cosim_run_no_plot": _run_command(ssp_path, Path(out) / "ssp", stop_time),
                    "python_c_pass": ["-c", "pass"]}
        if skipped is None:
            commands["cosim_run_checkout"] = _run_command(None, Path(out) / "checkout", stop_time)
            runs["cosim_run_checkout"] = []
        for repetition in range(repetitions + 1):  # the first writes the bytecode and fills the caches
            for key, command in commands.items():
                started = time.perf_counter()
                subprocess.run([sys.executable, *command], check=True, stdout=subprocess.DEVNULL,
                               env=_environment(), preexec_fn=_pin(cpus), timeout=600)
                if repetition:
                    runs[key].append(time.perf_counter() - started)
        # named after the system and parameter set the run ran, beside its units file
        (csv,) = [path for path in (Path(out) / "ssp").glob("*.csv") if not path.name.endswith(".units.csv")]
        rows = sum(1 for _ in open(csv)) - 1
    results = {key: summary(values) for key, values in runs.items()}
    if skipped is not None:
        results["cosim_run_checkout"] = {"skipped": skipped}
    results["csv_rows"] = rows
    return results


def median_run(runs: Sequence[Dict[str, float]]) -> Dict[str, float]:
    """The run whose ``whole`` is the median (the lower of the two middle ones), its parts and :data:`INTERPRETER`.

    One run's parts, not each part's median: the medians of parts need not
    add up to the median of wholes; one run's add up to its whole exactly.
    """
    chosen = sorted(runs, key=lambda run: run["whole"])[(len(runs) - 1) // 2]
    parts = {label: seconds for label, seconds in chosen.items() if label != "whole"}
    return {**parts, INTERPRETER: chosen["whole"] - sum(parts.values())}


def startup_costs(ssp_path, repetitions: int, cpus: Sequence[int], stop_time: float) -> Dict[str, Dict[str, float]]:
    """Seconds of each part of one ``tethered-pointing run --no-plot`` process (see :func:`median_run`), by case.

    ``usual``: ``tethered-pointing run SSP --no-plot`` with warm caches, ``repetitions``
    times; ``first_run_on_the_machine``: the same with an empty cache, once
    (the next one is not a first); ``readme_command``: ``tethered-pointing run --no-plot``
    in this checkout, where :func:`checkout_build` allows, ``repetitions`` times.
    """
    cases = {"usual": (ssp_path, None, repetitions), "first_run_on_the_machine": (ssp_path, "empty_cache", 1)}
    if checkout_build(ssp_path) is None:
        cases["readme_command"] = (None, None, repetitions)
    costs = {}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_startup_") as folder:
        for label, (ssp, cache, count) in cases.items():
            runs = []
            for repetition in range(count):
                report, out = Path(folder) / f"{label}.json", Path(folder) / f"{label}-{repetition}"
                environment = _environment(None if cache is None else Path(folder) / f"{cache}-{repetition}")
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "cosim_tools.bench_startup", str(report),
                                *_run_command(ssp, out, stop_time)[2:]], check=True, stdout=subprocess.DEVNULL,
                               env=environment, preexec_fn=_pin(cpus), timeout=600)
                runs.append({**json.loads(report.read_text()), "whole": time.perf_counter() - started})
            costs[label] = median_run(runs)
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


def _child(report: str, *command: str) -> None:
    """The child: ``tethered-pointing run`` ``command`` with each part timed, the parts into ``report``.

    The imports of numpy, fmpy, the master and the metrics are timed first,
    one after the other; then the command runs as the command line runs it,
    and what its timed parts leave of it is the command line's own work and
    the rest of the run.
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

    if command[1].startswith("--"):  # no .ssp: the command imports the builder and checks the build first
        clock = time.perf_counter()
        import cosim_build

        spent["import the builder (cosim_build)"] = time.perf_counter() - clock
        _timed(cosim_build, "build_all", spent, lambda *a, **k: BUILD_CHECK)
    _timed(ssp, "load", spent, lambda *a: "extract the SSP, read the SSD")
    _timed(fmu_loader, "_check_archive", spent, lambda *a: "FMUs: validate, check binary and GUID")
    _timed(fmu_cache, "add", spent, lambda *a: "FMUs: extract and byte-compile into the cache")
    _timed(fmu_loader, "read_model_description", spent,
           lambda *a, validate=True: None if validate else "FMUs: read the cached modelDescriptions")
    _timed(compiled, "_compile", spent, lambda *a: "compile the stepping loop (once per machine)")
    _timed(Slave, "__init__", spent, lambda *a: "instantiate the FMUs (their Python packages imported)")
    _timed(system, "apply_parameters", spent, lambda *a: "apply the parameters")
    _timed(Slave, "initialize", spent, lambda slave, *a: ("initialize the controller (its LQR and Kalman design)"
                                                          if slave.name == "controller"
                                                          else "initialize the plant FMUs"))
    _timed(paper, "comparison", spent, lambda *a: "metrics and the comparison with the paper")
    stepping = "stepping, rows recorded and streamed to the CSV"
    run = simulation.Session.simulate  # tethered-pointing run's run: one session on the SSP it has read

    def simulate(*args, **kwargs):
        result = run(*args, **kwargs)
        spent[stepping] = spent.get(stepping, 0.0) + result.step_time
        return result

    simulation.Session.simulate = simulate
    sys.argv = ["tethered-pointing", *command]
    started = time.perf_counter()
    try:  # the command as ``python -m cosim_cli`` runs it (the tools sit below the command line: no import of it)
        runpy.run_module("cosim_cli", run_name="__main__", alter_sys=True)
        status = 0
    except SystemExit as exit:
        status = exit.code
    whole = time.perf_counter() - started
    if status:
        raise SystemExit(f"cosim {' '.join(command)}: exit status {status}")
    spent["the command line and the rest of the run (its imports, results, events, files)"] = whole - sum(
        seconds for label, seconds in spent.items() if not label.startswith("import"))
    Path(report).write_text(json.dumps(spent, indent=1))


if __name__ == "__main__":
    _child(*sys.argv[1:])
