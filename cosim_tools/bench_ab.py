"""FMUs against FMUs: the same master steps two builds of the same system, A and B, interleaved in one process.

A change to the models or the runtime is measured here: the FMUs built from
a git revision (A, say ``main``) and the FMUs built from the working tree (B)
run the same ``.ssp`` system under the same master in one process, pinned to
one core, repetition by repetition in the order ABBA, BAAB, ... so that a
change of the machine's load falls on both alike.  Each repetition gives the
ratio B/A of the stepping loop alone (and of the whole run); the figure is the
median of those paired ratios (:func:`cosim_tools.bench_peers.paired_ratio`),
with their spread.  Both builds must give the same trajectories bit for bit:
every recorded column of every run is compared before a time is kept.

Run ``python -m cosim_tools.bench_ab --base main`` from a checkout (a few
minutes: the two builds, then 2 x ``repetitions`` runs of 500 s).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from cosim.errors import CosimError
from cosim.simulation import simulate

from .bench_peers import paired_ratio, pinned

__all__ = ["LABORATORY", "SYSTEMS", "ab_against_revision", "ab_stepping", "baseline_commit", "build_revision",
           "main"]

#: The systems an A/B runs, by the builder's file names: the laboratory, and the KITE orbit in inertial pointing.
LABORATORY = "tethered_pointing.ssp"
SYSTEMS = {LABORATORY: None, "kite_orbit.ssp": "inertial"}


def build_revision(checkout: Path, revision: str, out: Path) -> Path:
    """Build the FMUs and systems of ``revision`` of the git ``checkout`` into ``out``; return ``out/ssp``.

    The revision's files are exported (``git archive``) and its own builder runs on them in a child
    process, so nothing of the working tree enters the build.
    """
    archive = subprocess.run(["git", "-C", str(checkout), "archive", revision], check=True, capture_output=True).stdout
    source = Path(out) / "source"
    with tarfile.open(fileobj=BytesIO(archive)) as tar:  # git's own files: the data filter where Python has it
        tar.extractall(source, **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    environment = {**os.environ, "PYTHONPATH": str(source)}
    subprocess.run([sys.executable, "-c", "import sys, cosim_build.builder as b; b.build_all(sys.argv[1])",
                    str(Path(out) / "build")], check=True, env=environment, cwd=source)
    return Path(out) / "build" / "ssp"


def _timed(ssp_path: Path, parameter_set: Optional[str], stop_time: float):
    """(stepping [s], whole run [s], the run's CPU time [s], its recorded array's bytes)."""
    started = time.process_time()
    result = simulate(str(ssp_path), parameter_set=parameter_set, stop_time=stop_time, step_size=0.05)
    cpu = time.process_time() - started
    return result.step_time, result.wall_time, cpu, np.ascontiguousarray(result.data).tobytes()


def ab_stepping(a_folder: Path, b_folder: Path, repetitions: int = 15, stop_time: float = 500.0,
                cpu: Optional[int] = None) -> Dict[str, dict]:
    """B against A for each system of :data:`SYSTEMS` in both folders: the paired ratios of stepping and of the
    whole run.

    ``a_folder`` and ``b_folder`` hold the builder's ``.ssp`` files.  One untimed round first; then
    ``repetitions`` rounds, A first in the even ones and B first in the odd ones.

    Raises
    ------
    ValueError
        If a run of B does not record every column of A's bit for bit.
    """
    cpu = sorted(os.sched_getaffinity(0))[0] if cpu is None else cpu
    report: Dict[str, dict] = {}
    with pinned([cpu]):
        for name, parameter_set in SYSTEMS.items():
            paths = {"A": Path(a_folder) / name, "B": Path(b_folder) / name}
            if not (paths["A"].is_file() and paths["B"].is_file()):
                continue
            steps: Dict[str, list] = {"A": [], "B": []}
            wholes: Dict[str, list] = {"A": [], "B": []}
            cpus: Dict[str, list] = {"A": [], "B": []}
            for repetition in range(repetitions + 1):
                order = ("A", "B") if repetition % 2 == 0 else ("B", "A")
                data = {}
                for key in order:
                    step, whole, cpu_time, data[key] = _timed(paths[key], parameter_set, stop_time)
                    if repetition:  # the first round warms both up (their caches, the compiled loop)
                        steps[key].append(step)
                        wholes[key].append(whole)
                        cpus[key].append(cpu_time)
                if data["A"] != data["B"]:
                    raise ValueError(f"{name}: B's trajectory is not A's bit for bit")
            ratios = [b / a for a, b in zip(steps["A"], steps["B"])]
            report[name] = {
                "parameter_set": parameter_set, "repetitions": repetitions, "stop_time": stop_time, "cpu": cpu,
                "step_A_median": statistics.median(steps["A"]), "step_B_median": statistics.median(steps["B"]),
                "step_ratio": paired_ratio(steps["B"], steps["A"]),
                "step_ratio_quartiles": statistics.quantiles(ratios, n=4) if len(ratios) > 1 else ratios * 3,
                "step_ratio_range": [min(ratios), max(ratios)],
                "whole_ratio": paired_ratio(wholes["B"], wholes["A"]),
                # the CPU the process spent on a whole run: what a loaded machine's other processes change least
                "cpu_ratio": paired_ratio(cpus["B"], cpus["A"]),
                "step_runs": steps, "whole_runs": wholes, "cpu_runs": cpus}
    return report


def baseline_commit(revision: str) -> str:
    """The commit that git ``revision`` of this checkout names, for :func:`ab_against_revision`.

    Raises
    ------
    CosimError
        Outside a git checkout (an installed package has no revisions to build), or when ``revision``
        names no commit there.
    """
    import cosim_build.builder as builder

    if builder.CHECKOUT is None or not (builder.CHECKOUT / ".git").exists():
        raise CosimError(f"--baseline {revision}: an A/B builds the revision's FMUs from a git checkout; this "
                         "package is installed, not a checkout")
    found = subprocess.run(["git", "-C", str(builder.CHECKOUT), "rev-parse", "--verify", "--quiet",
                            f"{revision}^{{commit}}"], capture_output=True, text=True)
    if found.returncode != 0:
        raise CosimError(f"--baseline {revision}: not a commit of the checkout {builder.CHECKOUT}")
    return found.stdout.strip()


def ab_against_revision(ssp_path, revision: str, repetitions: int, stop_time: float,
                        cpu: Optional[int] = None) -> Dict[str, object]:
    """The FMUs beside ``ssp_path`` (B) against those of git ``revision`` of this checkout (A): :func:`ab_stepping`.

    Raises
    ------
    CosimError
        As :func:`baseline_commit`.
    """
    import cosim_build.builder as builder

    commit = baseline_commit(revision)
    with tempfile.TemporaryDirectory(prefix="cosim_bench_ab_") as scratch:
        a_folder = build_revision(builder.CHECKOUT, commit, Path(scratch))
        return {"revision": revision, "commit": commit,
                "systems": ab_stepping(a_folder, Path(ssp_path).parent, repetitions, stop_time, cpu)}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m cosim_tools.bench_ab", description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="main", help="the git revision of A (default: main)")
    parser.add_argument("--a", help="a folder of A's built .ssp files instead of building --base")
    parser.add_argument("--b", help="a folder of B's built .ssp files (default: build the working tree)")
    parser.add_argument("--repetitions", type=int, default=15)
    parser.add_argument("--stop-time", type=float, default=500.0)
    parser.add_argument("--json", help="also write the report here")
    arguments = parser.parse_args(argv)
    import cosim_build.builder as builder

    with tempfile.TemporaryDirectory(prefix="cosim_bench_ab_") as scratch:
        started = time.perf_counter()
        a_folder = Path(arguments.a) if arguments.a else build_revision(
            builder.CHECKOUT, baseline_commit(arguments.base), Path(scratch) / "a")
        b_folder = Path(arguments.b) if arguments.b else builder.build_all(Path(scratch) / "b")[1].parent
        report = ab_stepping(a_folder, b_folder, arguments.repetitions, arguments.stop_time)
    for name, row in report.items():
        low, high = row["step_ratio_range"]
        first, _, third = row["step_ratio_quartiles"]
        print(f"{name}: stepping B/A {row['step_ratio']:.3f} (quartiles {first:.3f}-{third:.3f}, range "
              f"{low:.3f}-{high:.3f}, {row['repetitions']} pairs; A {row['step_A_median']:.3f} s, "
              f"B {row['step_B_median']:.3f} s); whole run B/A {row['whole_ratio']:.3f}, its CPU time B/A "
              f"{row['cpu_ratio']:.3f}")
    print(f"({time.perf_counter() - started:.0f} s)")
    if arguments.json:
        Path(arguments.json).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
