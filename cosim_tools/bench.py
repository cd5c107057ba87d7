"""The benchmark: the master beside its peers and its floor, measured in one run.

Every figure is the median of several repetitions on this machine, with
their spread, and every comparison is a ratio of two figures measured in the
same run.  Nothing here is asserted by the test suite; ``tethered-pointing bench`` writes
``bench.json`` and ``bench.md`` for the README.
"""
from __future__ import annotations

import json
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from cosim import compiled
from cosim.simulation import simulate
from cosim_experiments.monolithic import simulate_monolithic
from cosim_metrics.pointing import ARCSEC, rms

from .bench_boundary import CALLS, bench_boundary
from .bench_peers import compare_peers, ecos_trajectory_check, pinned, summary
from .bench_report import markdown
from .bench_scaling import scaling
from .bench_startup import process_seconds, startup_costs

__all__ = ["machine", "run_benchmark"]

#: The campaign the benchmark times: package data, so that an installed package (no checkout) has it.
THROUGHPUT_CAMPAIGN = Path(__file__).resolve().parent / "throughput.toml"


def machine() -> Dict[str, object]:
    """What the figures were measured on, and how busy it was."""
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")), model)
    except OSError:
        pass
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30
    return {"cpu": model, "cores": os.cpu_count(), "memory_gib": round(memory, 1),
            "system": f"{platform.system()} {platform.release()}",
            "python": f"{platform.python_implementation()} {platform.python_version()}",
            "compiled_loop": compiled.unavailable_reason() or "yes",
            "load_average_at_start": os.getloadavg()}


def accuracy_of_the_default_step(ssp_path, stop_time: float = 500.0, step_size: float = 0.05,
                                 fine_step: float = 0.005) -> dict:
    """Difference of the co-simulation at ``step_size`` from the monolithic reference at ``fine_step``.

    Without sensor noise (the sensor draws one sample per step, so noise
    realizations at two steps differ), the difference is the coupling and
    sampling error of the step alone.
    """
    result = simulate(ssp_path, stop_time=stop_time, step_size=step_size, parameters={"sensor.noise_rms": 0})
    reference = simulate_monolithic(result.parameters, stop_time, fine_step)
    stride = round(step_size / fine_step)
    difference = result.data["vehicle.attitude"] - reference["vehicle.attitude"][::stride]
    return {"step_size": step_size, "reference_step": fine_step,
            "max_attitude_difference_arcsec": float(np.max(np.abs(difference)) / ARCSEC),
            "rms_attitude_difference_arcsec": rms(difference) / ARCSEC}


def csv_cost(ssp_path, repetitions: int, stop_time: float) -> Dict[str, object]:
    """Seconds a run spends streaming its CSV: the same run with and without it, alternating, in this process."""
    times = {"without": [], "with": []}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_csv_") as folder:
        for repetition in range(repetitions + 1):
            for key in times:
                started = time.perf_counter()
                simulate(ssp_path, stop_time=stop_time, output=Path(folder) / "run.csv" if key == "with" else None)
                if repetition:
                    times[key].append(time.perf_counter() - started)
    return {key: summary(values) for key, values in times.items()}


def bench_reproduce(ssp_path, jobs_options=(1, 2)) -> Dict[str, float]:
    """The whole ``tethered-pointing reproduce`` campaign with 1 and 2 worker processes (one repetition each)."""
    from cosim_experiments.reproduce import reproduce

    seconds = {}
    for jobs in jobs_options:
        started = time.perf_counter()
        reproduce(ssp_path, jobs=jobs, progress=False)
        seconds[str(jobs)] = time.perf_counter() - started
    return seconds


def bench_soak(ssp_path, hours: float) -> dict:
    """A closed loop of ``hours``: memory flat, no missed sample, the attitude bounded."""
    from .soak import soak

    report = soak(ssp_path, hours=hours, segments=max(1, round(hours)))
    segments = report.segments
    return {"hours": hours, "wall_time": report.wall_time,
            "rss_first_mb": segments[0].rss_bytes / 2**20, "rss_last_mb": segments[-1].rss_bytes / 2**20,
            "missed_samples": sum(abs(s.expected_samples - s.controller_samples) for s in segments),
            "attitude_max_arcsec": max(s.attitude_max for s in segments) / ARCSEC,
            "attitude_rms_arcsec_last": segments[-1].attitude_rms / ARCSEC}


def run_benchmark(ssp_path, out: Path, repetitions: int = 9, quick: bool = False,
                  campaign: bool = True, soak_hours: float = 24.0, baseline: Optional[str] = None) -> dict:
    """Measure everything and write ``out/bench.json`` and ``out/bench.md``.

    Every row runs ``repetitions`` times but the slow peers'
    (:data:`~cosim_tools.bench_peers.SLOW`, at most 3) and the scaling's (at
    most 3), each saying how many it ran; ``quick`` shortens every run and
    repeats each once, leaves out the ``tethered-pointing reproduce`` campaign and soaks
    at most 0.05 h (for the test that the benchmark works);
    ``campaign`` times the whole paper reproduction; ``soak_hours`` = 0 skips the soak;
    ``baseline``, a git revision of this checkout, also times the stepping of the FMUs beside
    ``ssp_path`` against that revision's FMUs under the same master, interleaved
    (:func:`cosim_tools.bench_ab.ab_against_revision`, ``repetitions`` pairs and at least 15).
    The comparisons run on one core, the first this process may use.
    """
    from cosim_campaign.spec import load_campaign
    from dataclasses import replace

    from .bench_campaign import throughput

    if baseline is not None:  # refused before anything is measured, not after the other parts' minutes
        from .bench_ab import baseline_commit

        baseline_commit(baseline)
    if quick:  # a check that it works: every part once and short, under a minute on an idle machine
        repetitions, campaign, soak_hours = 1, False, min(soak_hours, 0.05)
    stop = 20.0 if quick else 500.0
    all_cpus = sorted(os.sched_getaffinity(0))
    cpu = all_cpus[0]
    results: Dict[str, object] = {"machine": machine(), "repetitions": repetitions, "step_size": 0.05,
                                  "stop_time": stop, "cpu": cpu}
    seconds: Dict[str, float] = {}

    def measure(part: str, function, *args, **kwargs):
        started = time.perf_counter()
        results[part] = function(*args, **kwargs)
        seconds[part] = time.perf_counter() - started

    measure("peers", compare_peers, ssp_path, repetitions, stop, 0.05, cpu, all_cpus)
    measure("ecos_check", ecos_trajectory_check, ssp_path, 20.0 if quick else 100.0)
    with pinned([cpu]):
        measure("csv", csv_cost, ssp_path, repetitions, stop)
    measure("process", process_seconds, ssp_path, repetitions, [cpu], stop)
    measure("startup", startup_costs, ssp_path, repetitions, [cpu], stop)
    plan = load_campaign(THROUGHPUT_CAMPAIGN)
    plan = replace(plan, runs=2) if quick else plan
    measure("throughput", throughput, plan, ssp_path, rounds=repetitions)
    measure("scaling", scaling, ssp_path, min(repetitions, 3), cpu,
            durations=(10.0, 20.0) if quick else (100.0, 500.0, 1000.0, 5000.0),
            loops=(1, 2) if quick else (1, 2, 4, 8), loop_stop_time=stop)
    measure("accuracy", accuracy_of_the_default_step, ssp_path, stop)
    measure("boundary", bench_boundary, 2000 if quick else CALLS)
    if baseline is not None:
        from .bench_ab import ab_against_revision

        measure("fmus_ab", ab_against_revision, ssp_path, baseline, repetitions if quick else max(repetitions, 15),
                stop, cpu)
    if campaign:
        measure("reproduce_seconds_by_jobs", bench_reproduce, ssp_path)
    if soak_hours > 0:
        measure("soak", bench_soak, ssp_path, soak_hours)
    results["benchmark_seconds_by_part"] = seconds
    results["machine"]["load_average_at_end"] = os.getloadavg()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2, default=float))
    (out / "bench.md").write_text(markdown(results))
    return results
